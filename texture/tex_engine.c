/* SPDX-License-Identifier: MIT */
/* tex_engine: the whole method of section 5.3 on motions.
 *
 * Data flow: every needed channel of the sketch and of each data take is pulled out as a
 * curve (the reference frame 0 of CMU files left out, Euler angles unwrapped, data
 * resampled to the sketch's frame time). The matching band of the matching channels is
 * cut into fragments at the turning points of the first matching channel; each sketch
 * fragment keeps its K closest data fragments; the P best paths through them are joined
 * channel by channel from the data's bands (2..B for synthesized channels, the texture
 * bands for textured ones, added to the sketch's low bands), and written back into a
 * copy of the sketch in the sketch file's angle convention. */
#define LOG_TAG "texture"
#include "texture/texture.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "common/log.h"
#include "common/xalloc.h"
#include "texture/tex_internal.h"

void tex_options_default(struct tex_options *o)
{
	*o = (struct tex_options){
		.n_bands = 8, .match_band = 4, .matches = 10, .paths = 1, .scale = false,
		.blend = 10, .texture_lo = 2, .texture_hi = 3, .max_stretch = 4.0,
		.deriv_weight = 1.0, .demean = false, .cost = TEX_COST_CONSECUTIVE,
		.rotations = TEX_ROT_VECTOR,
	};
	tex_plant_options_default(&o->plant);
}

static void channel_label(const struct mo_motion *m, int ch, char *buf, size_t len)
{
	int j = mo_channel_joint(m, ch);

	if (j < 0) {
		snprintf(buf, len, "channel %d", ch);
		return;
	}
	snprintf(buf, len, "%s.%s", m->joints[j].name,
		 mo_channel_name(m->joints[j].channels[ch - m->joints[j].first_channel]));
}

/* Samples of n frames at frame time dt_in after resampling to dt. */
static size_t resampled_len(size_t n, double dt_in, double dt)
{
	double ratio = dt_in / dt;

	if (fabs(ratio - 1.0) < 1e-6)
		return n;
	return (size_t)floor((double)(n - 1) * ratio + 1e-6) + 1;
}

/* The continuous curves of the joints a motion's needed channels belong to, made once
 * per joint and only for those joints. */
struct joint_cache {
	const struct mo_motion *m;
	size_t first, n;
	double **cols;         /* per joint: its channels' curves, n samples each */
	bool *want;            /* per channel: needed, or a rotation of a needed joint */
	bool *as_is;           /* per joint: skip the Euler continuity (rotation-vector
				* joints go through quaternions, which do not care) */
	bool *use;             /* per joint: has columns */
	double *block;         /* the storage of every column */
};

static void joint_cache_mark(struct joint_cache *jc, int ch)
{
	int j = mo_channel_joint(jc->m, ch);

	const struct mo_joint *jt = &jc->m->joints[j];

	jc->use[j] = true;
	jc->want[ch] = true;
	for (int i = 0; i < jt->n_channels; i++)   /* continuity needs the whole triple */
		jc->want[jt->first_channel + i] |= jt->channels[i] >= MO_XROT;
}

/* Gathers every marked joint's channels in one pass over the frames (a frame of a big
 * rig is a kilobyte: one pass per channel would read the take a hundred times). */
/* Memory for a take's columns in one block, on huge pages where the kernel grants them
 * on request (madvise): a 10 000-frame take has megabytes of columns, and each fresh
 * 4 KB page costs a fault, about 10 us on this VM (2 500 of them were a third of a run).
 * Freed with free(). */
static double *block_alloc(size_t bytes)
{
	const size_t huge = (size_t)2 << 20;
	size_t len = (bytes + huge - 1) / huge * huge;
	void *p;

	if (bytes < huge || posix_memalign(&p, huge, len))
		return xmalloc(bytes ? bytes : 1);
#ifdef MADV_HUGEPAGE
	madvise(p, len, MADV_HUGEPAGE);   /* a hint: without it, plain pages */
#endif
	return p;
}

static void joint_cache_fill(struct joint_cache *jc)
{
	const struct mo_motion *m = jc->m;
	size_t total = 0;

	for (int j = 0; j < m->n_joints; j++)
		if (jc->use[j])
			total += (size_t)m->joints[j].n_channels * jc->n;
	jc->block = block_alloc(total * sizeof(double));
	total = 0;
	for (int j = 0; j < m->n_joints; j++)
		if (jc->use[j]) {
			jc->cols[j] = jc->block + total;
			total += (size_t)m->joints[j].n_channels * jc->n;
		}
	int *src = xmalloc((size_t)m->n_channels * sizeof(*src)), n_pairs = 0;
	double **dst = xmalloc((size_t)m->n_channels * sizeof(*dst));

	/* The (file channel, column) pairs once, so the pass over the frames is a flat copy. */
	for (int j = 0; j < m->n_joints; j++)
		for (int i = 0; jc->cols[j] && i < m->joints[j].n_channels; i++)
			if (jc->want[m->joints[j].first_channel + i]) {
				src[n_pairs] = m->joints[j].first_channel + i;
				dst[n_pairs++] = jc->cols[j] + (size_t)i * jc->n;
			}
	for (size_t f = 0; f < jc->n; f++) {
		const double *row = mo_frame(m, jc->first + f);

		for (int p = 0; p < n_pairs; p++)
			dst[p][f] = row[src[p]];
	}
	free(src);
	free(dst);
	for (int j = 0; j < m->n_joints; j++)
		if (jc->cols[j] && !(jc->as_is && jc->as_is[j]))
			tex_continuous_columns(&m->joints[j], jc->cols[j], jc->n);
}

static const double *continuous_channel(struct joint_cache *jc, int ch)
{
	int j = mo_channel_joint(jc->m, ch);

	return jc->cols[j] + (size_t)(ch - jc->m->joints[j].first_channel) * jc->n;
}

/* Channel ch, continuous, resampled from the motion's frame time to dt: n_out samples,
 * borrowed from the cache or written to out. */
static const double *extract(struct joint_cache *jc, int ch, double dt, size_t n_out,
			     double *out)
{
	const double *raw = continuous_channel(jc, ch);
	double ratio = jc->m->frame_time / dt;
	size_t n = jc->n;

	if (n_out == n && fabs(ratio - 1.0) < 1e-6)
		return raw;
	for (size_t i = 0; i < n_out; i++) {
		double t = (double)i / ratio;
		size_t k = (size_t)t;

		if (k >= n - 1) {
			out[i] = raw[n - 1];
			continue;
		}
		t -= (double)k;
		out[i] = raw[k] + t * (raw[k + 1] - raw[k]);
	}
	return out;
}

/* The rotation channels of joint j in listed order, and their axes; 3 or returns false. */
static bool rot_triple(const struct mo_motion *m, int j, int ch[3], int axes[3])
{
	const struct mo_joint *jt = &m->joints[j];
	int k = 0;

	for (int i = 0; i < jt->n_channels; i++)
		if (jt->channels[i] >= MO_XROT) {
			if (k == 3)
				return false;
			axes[k] = jt->channels[i] - MO_XROT;
			ch[k++] = jt->first_channel + i;
		}
	return k == 3 && mo_rot_order_from_axes(axes[0], axes[1], axes[2]) >= 0;
}

/* Hamilton product out = a * b (out may not alias). Quaternions are (w, x, y, z). */
static void quat_mul(const double a[4], const double b[4], double out[4])
{
	out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
	out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
	out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
	out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
}

/* The rotation R_axes[0](a0) R_axes[1](a1) R_axes[2](a2) (radians) as a quaternion:
 * three half-angle sine/cosine pairs instead of three matrices. */
static void euler_to_quat(const int axes[3], const double a[3], double q[4])
{
	double t[4], e[3][4];

	for (int i = 0; i < 3; i++) {
		e[i][0] = cos(0.5 * a[i]);
		e[i][1] = e[i][2] = e[i][3] = 0;
		e[i][1 + axes[i]] = sin(0.5 * a[i]);
	}
	quat_mul(e[0], e[1], t);
	quat_mul(t, e[2], q);
}

/* Rotation vector (radians) of a unit quaternion, the short way round. */
static void quat_to_rotvec(const double q[4], double v[3])
{
	double s = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), sign = q[0] < 0 ? -1 : 1;
	double k = s > 1e-12 ? 2.0 * atan2(s, sign * q[0]) / s : 2.0;

	for (int i = 0; i < 3; i++)
		v[i] = sign * k * q[1 + i];
}

/* Replaces a joint's continuous Euler curves (degrees, in cols) by the rotation vector
 * of each frame about the joint's mean rotation (degrees, component x into the X
 * channel and so on), and writes that mean to ref (as a quaternion in ref[0..3]).
 * Rotation vectors do not wind up or flip near gimbal lock, where Euler curves of the
 * same motion can run through turns. qbuf: 4 * n doubles. */
static void to_rotation_vectors(const struct mo_motion *m, int j, double *cols, size_t n,
				double ref[9], double *qbuf)
{
	const double deg = M_PI / 180.0;
	int ch[3], axes[3], idx[3];
	double sum[4] = { 0 }, inv[4];

	rot_triple(m, j, ch, axes);
	for (int i = 0; i < 3; i++)
		idx[i] = ch[i] - m->joints[j].first_channel;
	/* The mean: quaternions on one hemisphere, summed and normalized. */
	for (size_t f = 0; f < n; f++) {
		double a[3], *q = qbuf + 4 * f, dot = 0;

		for (int i = 0; i < 3; i++)
			a[i] = cols[(size_t)idx[i] * n + f] * deg;
		euler_to_quat(axes, a, q);
		for (int i = 0; i < 4; i++)
			dot += q[i] * qbuf[i];
		for (int i = 0; i < 4; i++)
			sum[i] += dot < 0 ? -q[i] : q[i];
	}
	double len = sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2] + sum[3] * sum[3]);
	for (int i = 0; i < 4; i++)
		ref[i] = len > 0 ? sum[i] / len : (i == 0);
	inv[0] = ref[0], inv[1] = -ref[1], inv[2] = -ref[2], inv[3] = -ref[3];
	for (size_t f = 0; f < n; f++) {
		double rel[4], v[3];

		quat_mul(inv, qbuf + 4 * f, rel);
		quat_to_rotvec(rel, v);
		for (int i = 0; i < 3; i++)
			cols[(size_t)idx[i] * n + f] = v[axes[i]] / deg;
	}
}

void tex_curves_free(struct curves *c, int n_ch)
{
	if (c->out)
		for (int i = 0; i < n_ch; i++)
			if (!c->borrowed || !c->borrowed[i])
				free(c->out[i]);
	free(c->out);
	free(c->borrowed);
	free(c->store);
	free(c->block);
	free(c->mean);
	free(c->ref);
	free(c->match_raw);
	free(c->cols);
	free(c->match);
	free(c->b);
}

/* Prepares the curves of one motion. map (NULL for the sketch itself) gives the channel
 * of m for each sketch channel. For the sketch, textured channels hold the kept low
 * bands; for data, the bands the role takes. */
static int prepare(const struct tex_problem *pb, const struct tex_options *o,
		   const struct mo_motion *file, const int *map, const bool *vec_joint,
		   const char *what, struct curves *c)
{
	const struct mo_motion *sk = pb->sketch;
	bool is_sketch = map == NULL;
	double *buf, *scratch, *qbuf = NULL;
	const double *x;
	bool *reused;
	struct joint_cache jc = { .m = file };
	size_t n;

	c->first = tex_has_reference_frame(file) ? 1 : 0;
	if (file->n_frames < c->first + 8) {
		log_error("%s: %zu frames are too few to texture", what, file->n_frames);
		return -EINVAL;
	}
	if (c->first)
		log_info("%s: frame 0 is a reference pose; it is left out", what);
	jc.first = c->first;
	jc.n = file->n_frames - c->first;
	jc.cols = xcalloc((size_t)file->n_joints, sizeof(*jc.cols));
	jc.use = xcalloc((size_t)file->n_joints, sizeof(*jc.use));
	jc.want = xcalloc((size_t)file->n_channels, sizeof(*jc.want));
	n = resampled_len(jc.n, file->frame_time, sk->frame_time);
	c->n = n;
	c->n_bands = tex_band_count(n, o->n_bands);
	if (o->match_band >= c->n_bands) {
		log_error("%s: %zu frames give %d bands; the match band (%d) must be below the "
			  "last, which holds only the offset", what, n, c->n_bands, o->match_band);
		free(jc.cols);
		free(jc.want);
		free(jc.use);
		return -EINVAL;
	}
	for (int i = 0; i < pb->n_match; i++)
		joint_cache_mark(&jc, is_sketch ? pb->match[i] : map[pb->match[i]]);
	for (int ch = 0; ch < sk->n_channels; ch++)
		if (pb->role[ch] != TEX_UNTOUCHED)
			joint_cache_mark(&jc, is_sketch ? ch : map[ch]);
	jc.as_is = xcalloc((size_t)file->n_joints, sizeof(*jc.as_is));
	for (int j = 0; j < sk->n_joints; j++) {
		int ch[3], axes[3];

		if (vec_joint[j] && rot_triple(sk, j, ch, axes))
			jc.as_is[mo_channel_joint(file, is_sketch ? ch[0] : map[ch[0]])] = true;
	}
	joint_cache_fill(&jc);
	c->block = jc.block;
	free(jc.as_is);
	free(jc.use);
	c->ref = xcalloc((size_t)file->n_joints * 9, sizeof(*c->ref));
	for (int j = 0; j < sk->n_joints; j++) {
		int ch[3], axes[3], fj;

		if (!vec_joint[j] || !rot_triple(sk, j, ch, axes))
			continue;
		fj = mo_channel_joint(file, is_sketch ? ch[0] : map[ch[0]]);
		if (!qbuf)
			qbuf = xmalloc(4 * jc.n * sizeof(*qbuf));
		to_rotation_vectors(file, fj, jc.cols[fj], jc.n, c->ref + (size_t)fj * 9, qbuf);
	}
	free(qbuf);
	scratch = xmalloc(3 * n * sizeof(*scratch));
	buf = xmalloc(n * sizeof(*buf));
	c->match = xmalloc((size_t)pb->n_match * n * sizeof(*c->match));
	if (o->keep_analysis)
		c->match_raw = xmalloc((size_t)pb->n_match * n * sizeof(*c->match_raw));
	for (int i = 0; i < pb->n_match; i++) {
		int ch = is_sketch ? pb->match[i] : map[pb->match[i]];

		x = extract(&jc, ch, sk->frame_time, n, buf);
		tex_band_range(x, n, c->n_bands, o->match_band, o->match_band,
			       c->match + (size_t)i * n, scratch);
		if (c->match_raw)
			memcpy(c->match_raw + (size_t)i * n, x, n * sizeof(*x));
	}
	c->b = xmalloc(n * sizeof(*c->b));
	c->n_frags = tex_fragment_breaks(c->match, n, c->b);

	c->out = xcalloc((size_t)sk->n_channels, sizeof(*c->out));
	c->borrowed = xcalloc((size_t)sk->n_channels, sizeof(*c->borrowed));
	reused = xcalloc((size_t)file->n_channels, sizeof(*reused));
	c->mean = xcalloc((size_t)sk->n_channels, sizeof(*c->mean));
	for (int ch = 0; ch < sk->n_channels; ch++) {
		int lo, hi;

		if (pb->role[ch] == TEX_UNTOUCHED || (is_sketch && pb->role[ch] != TEX_TEXTURED))
			continue;   /* the sketch gives only the low bands of textured channels */
		x = extract(&jc, is_sketch ? ch : map[ch], sk->frame_time, n, buf);
		if (!is_sketch && x != buf && !reused[map[ch]]) {
			/* The data's bands go over its own column, which nothing reads again:
			 * fresh pages cost more than the copy (a 10 000-frame take has 5 MB of
			 * columns). The column's storage is c->block, freed with the curves. */
			memcpy(scratch + 2 * n, x, n * sizeof(*x));
			c->out[ch] = (double *)x;
			c->borrowed[ch] = true;
			reused[map[ch]] = true;
			x = scratch + 2 * n;
		} else {
			c->out[ch] = xmalloc(n * sizeof(double));
		}
		if (pb->role[ch] == TEX_SYNTHESIZED) {
			lo = 2, hi = c->n_bands;      /* band 1 only adds noise (5.3.1) */
		} else if (is_sketch) {
			lo = o->texture_hi + 1, hi = c->n_bands;   /* the bands kept */
		} else {
			lo = o->texture_lo, hi = o->texture_hi;
		}
		if (lo > c->n_bands)
			memset(c->out[ch], 0, n * sizeof(double));
		else
			tex_band_range(x, n, c->n_bands, lo, hi, c->out[ch], scratch);
		for (size_t i = 0; i < n; i++)
			c->mean[ch] += c->out[ch][i];
		c->mean[ch] /= (double)n;
	}
	free(scratch);
	free(buf);
	free(jc.want);
	c->n_joints = file->n_joints;
	if (is_sketch) {    /* kept: results go back onto the file's own branch and turn */
		c->cols = jc.cols;
		free(reused);
		return 0;
	}
	c->store = jc.cols;   /* the columns the bands were written over */
	free(reused);
	return 0;
}

/* Distance (5.3.2) between sketch fragment values a (n_match x len, with their
 * derivatives) and data fragment g of take d, the data resampled to len; stops early
 * above `bound`. Writes the scale s minimizing |M s - A| to *scale. */
static double distance(const struct tex_problem *pb, const struct tex_options *o,
		       const double *a, size_t len, const struct curves *d, size_t g,
		       double bound, double *tmp, double *scale)
{
	size_t s0 = d->b[g], dlen = d->b[g + 1] - d->b[g] + 1;
	double sum = 0, ma = 0, mm = 0;

	for (int i = 0; i < pb->n_match; i++) {
		const double *ai = a + (size_t)i * len;
		double off_a = 0, off_m = 0;

		tex_resample(d->match + (size_t)i * d->n + s0, dlen, tmp, len);
		if (o->demean) {
			for (size_t k = 0; k < len; k++)
				off_a += ai[k], off_m += tmp[k];
			off_a /= (double)len;
			off_m /= (double)len;
		}
		for (size_t k = 0; k < len; k++) {
			double av = ai[k] - off_a, mv = tmp[k] - off_m, e = av - mv;

			sum += e * e;
			ma += mv * av;
			mm += mv * mv;
			if (k + 1 < len) {
				double de = (ai[k + 1] - ai[k]) - (tmp[k + 1] - tmp[k]);

				sum += o->deriv_weight * de * de;
			}
		}
		if (sum > bound)
			return sum;
	}
	*scale = mm > 1e-12 ? ma / mm : 1.0;
	return sum;
}

/* The K closest data fragments of sketch fragment f, best first, into c[0..K). */
static void match_fragment(const struct tex_problem *pb, const struct tex_options *o,
			   const struct curves *sk, const struct curves *data, size_t f,
			   struct cand *c, double *a, double *tmp)
{
	size_t s0 = sk->b[f], len = sk->b[f + 1] - sk->b[f] + 1;
	int k = o->matches;

	for (int r = 0; r < k; r++)
		c[r] = (struct cand){ -1, -1, INFINITY, 1.0 };
	for (int i = 0; i < pb->n_match; i++)
		memcpy(a + (size_t)i * len, sk->match + (size_t)i * sk->n + s0,
		       len * sizeof(*a));
	/* Pass 0 keeps the thesis's limit on stretching; pass 1 drops it if nothing passed. */
	for (int pass = 0; pass < 2 && c[0].take < 0; pass++)
		for (int t = 0; t < pb->n_data; t++)
			for (size_t g = 0; g < data[t].n_frags; g++) {
				size_t dlen = data[t].b[g + 1] - data[t].b[g];
				double s = 1.0, dist;
				int r;

				if (!pass && (double)dlen > o->max_stretch * (double)(len - 1))
					continue;
				dist = distance(pb, o, a, len, &data[t], g, c[k - 1].dist, tmp, &s);
				if (!(dist < c[k - 1].dist))
					continue;
				for (r = k - 1; r > 0 && c[r - 1].dist > dist; r--)
					c[r] = c[r - 1];
				c[r] = (struct cand){ t, (int)g, dist, s };
			}
}

static bool consecutive(const struct cand *x, const struct cand *y)
{
	return x->take >= 0 && x->take == y->take && y->frag == x->frag + 1;
}

/* Turns a vector joint's joined curves back into Euler angles of the sketch's order:
 * R = ref * exp(v), ref the sketch's mean rotation for a textured joint (its low bands
 * are the sketch's own) and the first take's for a synthesized one, each frame's angles
 * the solution nearest the previous frame's, starting near the sketch file's. */
static void from_rotation_vectors(const struct tex_problem *pb, const struct curves *sk,
				  const struct curves *data, int j, double **out, size_t n)
{
	const struct mo_motion *s = pb->sketch;
	const double deg = M_PI / 180.0;
	int ch[3], axes[3];
	const double *ref;
	double prev[3];

	rot_triple(s, j, ch, axes);
	if (pb->role[ch[0]] == TEX_TEXTURED)
		ref = sk->ref + (size_t)j * 9;
	else
		ref = data[0].ref + (size_t)mo_channel_joint(pb->data[0], pb->map[0][ch[0]]) * 9;
	for (int i = 0; i < 3; i++)
		prev[i] = mo_frame(s, sk->first)[ch[i]] * deg;
	for (size_t f = 0; f < n; f++) {
		double v[3], e[4], q[4], a[3], ang, k;

		for (int i = 0; i < 3; i++)
			v[axes[i]] = out[ch[i]][f] * deg;
		ang = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
		k = ang > 1e-12 ? sin(0.5 * ang) / ang : 0.5;
		e[0] = cos(0.5 * ang), e[1] = k * v[0], e[2] = k * v[1], e[3] = k * v[2];
		quat_mul(ref, e, q);
		tex_quat_to_euler(axes, q, prev, a);
		for (int i = 0; i < 3; i++) {
			out[ch[i]][f] = a[i] / deg;
			prev[i] = a[i];
		}
	}
}

/* Puts the changed rotation channels of joint j (analysed on one continuous branch and
 * turn) back on the branch and turn the sketch file uses at each frame, so they combine
 * with its untouched channels into the intended rotation. For a triple the file's frame
 * is either the analysed angles or their equivalent (a + 180, 180 - b, c + 180), up to
 * whole turns; the output takes the same map. */
static void to_file_branch(const struct mo_motion *s, const struct curves *sk, int j,
			   double **out, size_t n)
{
	const struct mo_joint *jt = &s->joints[j];
	const double *cols = sk->cols[j];
	int rot[3], idx[3], n_rot = 0;
	bool any = false;

	if (!cols)
		return;
	for (int i = 0; i < jt->n_channels; i++)
		if (jt->channels[i] >= MO_XROT && n_rot < 3) {
			idx[n_rot] = i;
			rot[n_rot++] = jt->first_channel + i;
			any |= out[jt->first_channel + i] != NULL;
		}
	if (!any)
		return;
	for (size_t f = 0; f < n; f++) {
		const double *file = mo_frame(s, sk->first + f);
		double a[3], fl[3];
		bool flipped = false;

		for (int i = 0; i < n_rot; i++)
			a[i] = cols[(size_t)idx[i] * n + f];
		if (n_rot == 3) {
			double d_same = 0, d_flip = 0;

			fl[0] = a[0] + 180.0, fl[1] = 180.0 - a[1], fl[2] = a[2] + 180.0;
			for (int i = 0; i < 3; i++) {
				double e1 = file[rot[i]] - a[i], e2 = file[rot[i]] - fl[i];

				e1 -= 360.0 * round(e1 / 360.0);
				e2 -= 360.0 * round(e2 / 360.0);
				d_same += e1 * e1, d_flip += e2 * e2;
			}
			flipped = d_flip < d_same;
		}
		for (int i = 0; i < n_rot; i++) {
			double *o = out[rot[i]], v, ref;

			if (!o)
				continue;
			v = !flipped ? o[f] : i == 1 ? 180.0 - o[f] : o[f] + 180.0;
			ref = flipped ? fl[i] : a[i];
			o[f] = v + 360.0 * round((file[rot[i]] - ref) / 360.0);
		}
	}
}

/* Builds one result motion along path (ranks per sketch fragment). */
static struct mo_motion *assemble(const struct tex_problem *pb, const struct tex_options *o,
				  const struct curves *sk, const struct curves *data,
				  const bool *vec_joint, const struct cand *cands, const int *path,
				  struct tex_path_info *info)
{
	const struct mo_motion *s = pb->sketch;
	struct mo_motion *res = mo_motion_clone(s);
	size_t n = sk->n, m = sk->n_frags;
	double *frags = xmalloc((n + m) * sizeof(*frags));
	double **out = xcalloc((size_t)s->n_channels, sizeof(*out));
	bool *consec = xcalloc(m, sizeof(*consec));
	bool *in_run = xcalloc(m, sizeof(*in_run));
	size_t run_frames = 0;

	info->n_frags = (int)m;
	info->consecutive_joins = 0;
	for (size_t f = 0; f + 1 < m; f++) {
		consec[f] = consecutive(&cands[f * o->matches + path[f]],
					&cands[(f + 1) * o->matches + path[f + 1]]);
		if (consec[f]) {
			info->consecutive_joins++;
			in_run[f] = in_run[f + 1] = true;
		}
	}
	for (size_t f = 0; f < m; f++)
		if (in_run[f])
			run_frames += sk->b[f + 1] - sk->b[f] + (f == 0 || !in_run[f - 1]);
	info->consecutive_frac = (double)run_frames / (double)n;

	for (int ch = 0; ch < s->n_channels; ch++) {
		double *fr = frags, *joined;

		if (pb->role[ch] == TEX_UNTOUCHED)
			continue;
		joined = out[ch] = xmalloc(n * sizeof(double));
		for (size_t f = 0; f < m; f++) {
			const struct cand *c = &cands[f * o->matches + path[f]];
			const struct curves *d = &data[c->take];
			size_t len = sk->b[f + 1] - sk->b[f] + 1;
			size_t g0 = d->b[c->frag], glen = d->b[c->frag + 1] - g0 + 1;

			tex_resample(d->out[ch] + g0, glen, fr, len);
			if (o->scale)   /* about the channel's mean, so the offset band stays */
				for (size_t i = 0; i < len; i++)
					fr[i] = d->mean[ch] + c->scale * (fr[i] - d->mean[ch]);
			fr += len;
		}
		tex_join(frags, sk->b, m, consec, o->blend, joined);
		if (pb->role[ch] == TEX_TEXTURED)
			for (size_t i = 0; i < n; i++)
				joined[i] += sk->out[ch][i];
	}
	for (int j = 0; j < s->n_joints; j++)
		if (vec_joint[j])
			from_rotation_vectors(pb, sk, data, j, out, n);
	for (int j = 0; j < s->n_joints; j++)
		if (!vec_joint[j])
			to_file_branch(s, sk, j, out, n);
	for (int ch = 0; ch < s->n_channels; ch++) {
		double *joined = out[ch];

		if (!joined)
			continue;
		if (tex_channel_is_rotation(s, ch) && tex_channel_is_wrapped(s, ch)) {
			tex_wrap180(joined, n, 1);
		} else if (tex_channel_is_rotation(s, ch) && vec_joint[mo_channel_joint(s, ch)]) {
			/* A free-running file: stay on the sketch's own turn. */
			double k = round((mo_frame(s, sk->first)[ch] - joined[0]) / 360.0);

			for (size_t i = 0; i < n; i++)
				joined[i] += 360.0 * k;
		}
		for (size_t i = 0; i < n; i++)
			mo_frame(res, sk->first + i)[ch] = joined[i];
		free(joined);
	}
	free(out);
	free(frags);
	free(consec);
	free(in_run);
	return res;
}

/* Sketch joints analysed as rotation vectors: three rotations sharing one role, none
 * of them matching, paired in every take with the three rotations of one joint. */
static bool *vector_joints(const struct tex_problem *pb, const struct tex_options *o)
{
	const struct mo_motion *s = pb->sketch;
	bool *v = xcalloc((size_t)s->n_joints, sizeof(*v));

	if (o->rotations != TEX_ROT_VECTOR)
		return v;
	for (int j = 0; j < s->n_joints; j++) {
		int ch[3], axes[3];
		bool ok = rot_triple(s, j, ch, axes) && pb->role[ch[0]] != TEX_UNTOUCHED &&
			  pb->role[ch[1]] == pb->role[ch[0]] && pb->role[ch[2]] == pb->role[ch[0]];

		for (int i = 0; ok && i < pb->n_match; i++)
			ok = pb->match[i] != ch[0] && pb->match[i] != ch[1] && pb->match[i] != ch[2];
		for (int t = 0; ok && t < pb->n_data; t++) {
			const struct mo_motion *d = pb->data[t];
			int dj = mo_channel_joint(d, pb->map[t][ch[0]]), dch[3], dax[3];

			ok = rot_triple(d, dj, dch, dax);
			for (int i = 0; ok && i < 3; i++) {
				int dc = pb->map[t][ch[i]], k;

				for (k = 0; k < 3 && dch[k] != dc; k++)
					;
				ok = k < 3 && dax[k] == axes[i];   /* X with X: vectors share axes */
			}
		}
		v[j] = ok;
	}
	return v;
}

/* TEX_MATCH_BAND_AUTO: the band (2..B-1) where the sketch's first matching channel
 * has the most energy, its dominant rhythm. Its turning points then cut that rhythm
 * into halves (a walk into steps); a band above it cuts harmonics, whose rising halves
 * in different phases of the cycle look alike, so matches may come half a cycle off. */
static int auto_match_band(const struct tex_problem *pb, const struct tex_options *o)
{
	const struct mo_motion *s = pb->sketch;
	size_t first = tex_has_reference_frame(s) ? 1 : 0, n = s->n_frames - first;
	int j = mo_channel_joint(s, pb->match[0]), nb = tex_band_count(n, o->n_bands), best = 2;
	double *cols = xmalloc((size_t)MO_MAX_CHANNELS_PER_JOINT * n * sizeof(double));
	double *bands = xmalloc((size_t)nb * n * sizeof(double));
	double *scratch = xmalloc(2 * n * sizeof(double)), best_e = -1;

	tex_continuous_joint(s, j, first, cols);
	tex_pyramid(cols + (size_t)(pb->match[0] - s->joints[j].first_channel) * n, n, nb,
		    bands, scratch);
	for (int b = 2; b < nb; b++) {
		double e = 0;

		for (size_t i = 0; i < n; i++)
			e += bands[(size_t)(b - 1) * n + i] * bands[(size_t)(b - 1) * n + i];
		if (e > best_e)
			best_e = e, best = b;
	}
	free(cols), free(bands), free(scratch);
	return best;
}

static int check_problem(const struct tex_problem *pb, const struct tex_options *o)
{
	const struct mo_motion *s = pb->sketch;

	if (pb->n_match < 1 || pb->n_data < 1) {
		log_error("need at least one matching channel and one data take");
		return -EINVAL;
	}
	if (o->matches < 1 || o->paths < 1 || o->blend < 0 ||
	    (o->match_band < 1 && o->match_band != TEX_MATCH_BAND_AUTO) ||
	    o->texture_lo < 2 || o->texture_hi < o->texture_lo || o->n_bands < 2 ||
	    o->n_bands > TEX_MAX_BANDS || !(o->max_stretch > 0)) {
		log_error("bad options (K %d, P %d, blend %d, match band %d, texture bands %d-%d)",
			  o->matches, o->paths, o->blend, o->match_band, o->texture_lo,
			  o->texture_hi);
		return -EINVAL;
	}
	for (int t = 0; t < pb->n_data; t++)
		for (int ch = 0; ch < s->n_channels; ch++) {
			bool need = pb->role[ch] != TEX_UNTOUCHED;
			char label[160];

			for (int i = 0; i < pb->n_match; i++)
				need |= pb->match[i] == ch;
			if (need && (pb->map[t][ch] < 0 ||
				     pb->map[t][ch] >= pb->data[t]->n_channels)) {
				channel_label(s, ch, label, sizeof(label));
				log_error("data take %d has no channel for sketch channel %s",
					  t + 1, label);
				return -EINVAL;
			}
		}
	return 0;
}

int tex_run(const struct tex_problem *pb, const struct tex_options *o,
	    struct tex_result **out)
{
	const struct mo_motion *s = pb->sketch;
	struct curves sk = { 0 }, *data;
	struct tex_result *res = NULL;
	struct cand *cands = NULL;
	int *take = NULL, *frag = NULL, *paths = NULL;
	double *gap = NULL;
	bool *vec_joint = NULL;
	int err, k = o->matches, found, feet[32], n_feet = 0;
	size_t m;

	err = check_problem(pb, o);
	if (err)
		return err;
	struct tex_options resolved = *o;
	if (o->match_band == TEX_MATCH_BAND_AUTO) {
		resolved.match_band = auto_match_band(pb, o);
		log_info("match band %d: the sketch's first matching channel moves most there",
			 resolved.match_band);
	}
	o = &resolved;
	if (o->plant_feet) {   /* before the work, so a bad joint name costs nothing */
		char msg[200];

		n_feet = tex_find_feet(s, o->plant_feet, feet, 32, msg, sizeof(msg));
		if (n_feet < 0) {
			log_error("plant feet: %s", msg);
			return -EINVAL;
		}
	}
	data = xcalloc((size_t)pb->n_data, sizeof(*data));
	vec_joint = vector_joints(pb, o);
	err = prepare(pb, o, s, NULL, vec_joint, "sketch", &sk);
	for (int t = 0; !err && t < pb->n_data; t++) {
		char what[32];

		snprintf(what, sizeof(what), "data take %d", t + 1);
		err = prepare(pb, o, pb->data[t], pb->map[t], vec_joint, what, &data[t]);
	}
	if (err)
		goto done;
	if (sk.n_bands <= o->texture_hi)
		log_warn("sketch gives only %d bands: textured channels keep none of theirs",
			 sk.n_bands);

	m = sk.n_frags;
	cands = xmalloc(m * (size_t)k * sizeof(*cands));
	{
		size_t maxlen = 0;
		double *a, *tmp;

		for (size_t f = 0; f < m; f++)
			if (sk.b[f + 1] - sk.b[f] + 1 > maxlen)
				maxlen = sk.b[f + 1] - sk.b[f] + 1;
		a = xmalloc((size_t)pb->n_match * maxlen * sizeof(*a));
		tmp = xmalloc(maxlen * sizeof(*tmp));
		for (size_t f = 0; f < m; f++)
			match_fragment(pb, o, &sk, data, f, &cands[f * k], a, tmp);
		free(a);
		free(tmp);
	}

	take = xmalloc(m * (size_t)k * sizeof(*take));
	frag = xmalloc(m * (size_t)k * sizeof(*frag));
	for (size_t i = 0; i < m * (size_t)k; i++) {
		take[i] = cands[i].take;
		frag[i] = cands[i].frag;
	}
	if (o->cost == TEX_COST_DISTANCE) {
		gap = xcalloc(m * (size_t)k * k, sizeof(*gap));
		for (size_t f = 0; f + 1 < m; f++)
			for (int a = 0; a < k; a++)
				for (int b = 0; b < k; b++) {
					const struct cand *x = &cands[f * k + a];
					const struct cand *y = &cands[(f + 1) * k + b];
					double d2 = 0;

					if (x->take < 0 || y->take < 0)
						continue;
					for (int i = 0; i < pb->n_match; i++) {
						const struct curves *dx = &data[x->take], *dy = &data[y->take];
						double e = dx->match[(size_t)i * dx->n + dx->b[x->frag + 1]] -
							   dy->match[(size_t)i * dy->n + dy->b[y->frag]];
						d2 += e * e;
					}
					gap[(f * k + a) * k + b] = sqrt(d2);
				}
	}
	paths = xmalloc((size_t)o->paths * m * sizeof(*paths));
	found = tex_find_paths(&(struct tex_path_problem){ .n_frags = (int)m, .k = k,
			       .take = take, .frag = frag, .cost = o->cost, .end_gap = gap },
			       o->paths, paths);
	if (found < 1) {
		log_error("no path through the matches");
		err = -EINVAL;
		goto done;
	}
	res = xcalloc(1, sizeof(*res));
	res->n = found;
	res->motions = xcalloc((size_t)found, sizeof(*res->motions));
	res->info = xcalloc((size_t)found, sizeof(*res->info));
	for (int i = 0; i < found; i++)
		res->motions[i] = assemble(pb, o, &sk, data, vec_joint, cands,
					   paths + (size_t)i * m, &res->info[i]);
	if (o->plant_feet) {
		for (int i = 0; !err && i < found; i++) {
			res->info[i].planted_feet = n_feet;
			err = tex_plant_feet(s, res->motions[i], feet, n_feet, &o->plant,
					     &res->info[i].plant);
		}
		if (err)
			goto done;
	}
	if (o->keep_analysis) {    /* handed to the result, for tex_plot */
		res->kept = true;
		res->o = *o;
		res->n_data = pb->n_data;
		res->n_channels = s->n_channels;
		res->sk = sk;
		res->data = data;
		res->cands = cands;
		res->m = m;
		res->paths = paths;
		res->vec_joint = vec_joint;
		memset(&sk, 0, sizeof(sk));
		data = NULL, cands = NULL, paths = NULL, vec_joint = NULL;
	}
	*out = res;
	res = NULL;
done:
	tex_result_destroy(res);
	tex_curves_free(&sk, s->n_channels);
	for (int t = 0; data && t < pb->n_data; t++)
		tex_curves_free(&data[t], s->n_channels);
	free(data);
	free(cands);
	free(take);
	free(frag);
	free(gap);
	free(paths);
	free(vec_joint);
	return err;
}

void tex_result_destroy(struct tex_result *r)
{
	if (!r)
		return;
	for (int i = 0; i < r->n; i++)
		mo_motion_destroy(r->motions[i]);
	free(r->motions);
	free(r->info);
	if (r->kept) {
		tex_curves_free(&r->sk, r->n_channels);
		for (int t = 0; t < r->n_data; t++)
			tex_curves_free(&r->data[t], r->n_channels);
		free(r->data);
		free(r->cands);
		free(r->paths);
		free(r->vec_joint);
	}
	free(r);
}

int tex_result_count(const struct tex_result *r)
{
	return r->n;
}

const struct mo_motion *tex_result_motion(const struct tex_result *r, int i)
{
	return r->motions[i];
}

void tex_result_info(const struct tex_result *r, int i, struct tex_path_info *info)
{
	*info = r->info[i];
}
