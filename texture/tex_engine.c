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

#include "common/log.h"
#include "common/xalloc.h"

struct curves {                /* one motion's analysed channels */
	size_t first;              /* first frame analysed (1 after a reference frame) */
	size_t n;                  /* samples after resampling */
	int n_bands;
	double *match;             /* n_match * n: matching band */
	size_t n_frags;
	size_t *b;                 /* n_frags + 1 breaks */
	double **out;              /* per sketch channel with a role: the bands it gives */
	double *mean;              /* per sketch channel: mean of out (for scaling) */
};

struct cand {
	int take, frag;
	double dist, scale;
};

struct tex_result {
	int n;
	struct mo_motion **motions;
	struct tex_path_info *info;
};

void tex_options_default(struct tex_options *o)
{
	*o = (struct tex_options){
		.n_bands = 8, .match_band = 4, .matches = 10, .paths = 1, .scale = false,
		.blend = 10, .texture_lo = 2, .texture_hi = 3, .max_stretch = 4.0,
		.deriv_weight = 1.0, .demean = false, .cost = TEX_COST_CONSECUTIVE,
	};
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
};

static void joint_cache_mark(struct joint_cache *jc, int ch)
{
	int j = mo_channel_joint(jc->m, ch);

	const struct mo_joint *jt = &jc->m->joints[j];

	if (!jc->cols[j])
		jc->cols[j] = xmalloc((size_t)jt->n_channels * jc->n * sizeof(double));
	jc->want[ch] = true;
	for (int i = 0; i < jt->n_channels; i++)   /* continuity needs the whole triple */
		jc->want[jt->first_channel + i] |= jt->channels[i] >= MO_XROT;
}

/* Gathers every marked joint's channels in one pass over the frames (a frame of a big
 * rig is a kilobyte: one pass per channel would read the take a hundred times). */
static void joint_cache_fill(struct joint_cache *jc)
{
	const struct mo_motion *m = jc->m;

	for (size_t f = 0; f < jc->n; f++) {
		const double *row = mo_frame(m, jc->first + f);

		for (int j = 0; j < m->n_joints; j++)
			for (int i = 0; jc->cols[j] && i < m->joints[j].n_channels; i++)
				if (jc->want[m->joints[j].first_channel + i])
					jc->cols[j][(size_t)i * jc->n + f] =
						row[m->joints[j].first_channel + i];
	}
	for (int j = 0; j < m->n_joints; j++)
		if (jc->cols[j])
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

static void curves_free(struct curves *c, int n_ch)
{
	if (c->out)
		for (int i = 0; i < n_ch; i++)
			free(c->out[i]);
	free(c->out);
	free(c->mean);
	free(c->match);
	free(c->b);
}

/* Prepares the curves of one motion. map (NULL for the sketch itself) gives the channel
 * of m for each sketch channel. For the sketch, textured channels hold the kept low
 * bands; for data, the bands the role takes. */
static int prepare(const struct tex_problem *pb, const struct tex_options *o,
		   const struct mo_motion *file, const int *map, const char *what,
		   struct curves *c)
{
	const struct mo_motion *sk = pb->sketch;
	bool is_sketch = map == NULL;
	double *buf, *scratch;
	const double *x;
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
	jc.want = xcalloc((size_t)file->n_channels, sizeof(*jc.want));
	n = resampled_len(jc.n, file->frame_time, sk->frame_time);
	c->n = n;
	c->n_bands = tex_band_count(n, o->n_bands);
	if (o->match_band >= c->n_bands) {
		log_error("%s: %zu frames give %d bands; the match band (%d) must be below the "
			  "last, which holds only the offset", what, n, c->n_bands, o->match_band);
		free(jc.cols);
		free(jc.want);
		return -EINVAL;
	}
	for (int i = 0; i < pb->n_match; i++)
		joint_cache_mark(&jc, is_sketch ? pb->match[i] : map[pb->match[i]]);
	for (int ch = 0; ch < sk->n_channels; ch++)
		if (pb->role[ch] != TEX_UNTOUCHED)
			joint_cache_mark(&jc, is_sketch ? ch : map[ch]);
	joint_cache_fill(&jc);
	scratch = xmalloc(2 * n * sizeof(*scratch));
	buf = xmalloc(n * sizeof(*buf));
	c->match = xmalloc((size_t)pb->n_match * n * sizeof(*c->match));
	for (int i = 0; i < pb->n_match; i++) {
		int ch = is_sketch ? pb->match[i] : map[pb->match[i]];

		x = extract(&jc, ch, sk->frame_time, n, buf);
		tex_band_range(x, n, c->n_bands, o->match_band, o->match_band,
			       c->match + (size_t)i * n, scratch);
	}
	c->b = xmalloc(n * sizeof(*c->b));
	c->n_frags = tex_fragment_breaks(c->match, n, c->b);

	c->out = xcalloc((size_t)sk->n_channels, sizeof(*c->out));
	c->mean = xcalloc((size_t)sk->n_channels, sizeof(*c->mean));
	for (int ch = 0; ch < sk->n_channels; ch++) {
		int lo, hi;

		if (pb->role[ch] == TEX_UNTOUCHED || (is_sketch && pb->role[ch] != TEX_TEXTURED))
			continue;   /* the sketch gives only the low bands of textured channels */
		x = extract(&jc, is_sketch ? ch : map[ch], sk->frame_time, n, buf);
		c->out[ch] = xmalloc(n * sizeof(double));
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
	for (int j = 0; j < file->n_joints; j++)
		free(jc.cols[j]);
	free(jc.cols);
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

/* Builds one result motion along path (ranks per sketch fragment). */
static struct mo_motion *assemble(const struct tex_problem *pb, const struct tex_options *o,
				  const struct curves *sk, const struct curves *data,
				  const struct cand *cands, const int *path,
				  struct tex_path_info *info)
{
	const struct mo_motion *s = pb->sketch;
	struct mo_motion *res = mo_motion_clone(s);
	size_t n = sk->n, m = sk->n_frags;
	double *frags = xmalloc((n + m) * sizeof(*frags));
	double *joined = xmalloc(n * sizeof(*joined));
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
		double *fr = frags;

		if (pb->role[ch] == TEX_UNTOUCHED)
			continue;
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
		if (tex_channel_is_rotation(s, ch) && tex_channel_is_wrapped(s, ch))
			tex_wrap180(joined, n, 1);
		for (size_t i = 0; i < n; i++)
			mo_frame(res, sk->first + i)[ch] = joined[i];
	}
	free(frags);
	free(joined);
	free(consec);
	free(in_run);
	return res;
}

static int check_problem(const struct tex_problem *pb, const struct tex_options *o)
{
	const struct mo_motion *s = pb->sketch;

	if (pb->n_match < 1 || pb->n_data < 1) {
		log_error("need at least one matching channel and one data take");
		return -EINVAL;
	}
	if (o->matches < 1 || o->paths < 1 || o->blend < 0 || o->match_band < 1 ||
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
	int err, k = o->matches, found;
	size_t m;

	err = check_problem(pb, o);
	if (err)
		return err;
	data = xcalloc((size_t)pb->n_data, sizeof(*data));
	err = prepare(pb, o, s, NULL, "sketch", &sk);
	for (int t = 0; !err && t < pb->n_data; t++) {
		char what[32];

		snprintf(what, sizeof(what), "data take %d", t + 1);
		err = prepare(pb, o, pb->data[t], pb->map[t], what, &data[t]);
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
		res->motions[i] = assemble(pb, o, &sk, data, cands, paths + (size_t)i * m,
					   &res->info[i]);
	*out = res;
done:
	curves_free(&sk, s->n_channels);
	for (int t = 0; t < pb->n_data; t++)
		curves_free(&data[t], s->n_channels);
	free(data);
	free(cands);
	free(take);
	free(frag);
	free(gap);
	free(paths);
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
