/* SPDX-License-Identifier: MIT */
/* skel_chain: joint offsets from the tracker's own chain motions, with free offset channels.
 *
 * Design. The prior skeleton is rebuilt with three position channels (Xposition Yposition
 * Zposition) before the rotations of every joint to be solved; trk_body's position channels
 * replace the OFFSET, so their values are the offset the tracker may move. The tracker
 * (trk_track_*, the caller's settings: silhouette, coverage, camera) follows the frames from
 * values0 at frame 0. Per step j-1 -> j and solved joint k with parent p: R_rel = R_k(j)
 * R_k(j-1)^T (the joint's rotation relative to its parent, from the world transforms), d the
 * channel values minus the model's offset o'. If the step follows the child's true motion,
 * d_j - R_rel d_{j-1} = (I - R_rel) e with e = o - o' (all in p's frame). The camera sees the
 * two image-plane components of that (rows P = first two rows of cam.r R_p), so every pair
 * gives 2 rows of a 3-unknown least squares; the 3x3 normal matrix's directions under
 * min_conditioning of its largest eigenvalue are left at 0 (the prior): a hinge's axis, or
 * everything when the joint barely turns. Rows are iteratively reweighted (Cauchy, on the
 * median residual) against frames the tracker followed badly. Then offsets += e, the capsules
 * follow (skel_capsules_follow), and the frames are tracked again from frame 0: `passes` times.
 * The hinge axis is the rank-1 factorization (skel_factor_hinge) of the relative rotations'
 * rotation vectors, taken to world at frame 0.
 *
 * Memory: the tracker, bodies and rows are made once per pass; nothing per frame. */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/log.h"
#include "common/xalloc.h"
#include "skeleton_solve/skel_private.h"
#include "motion/rot.h"

#define TAG "skeleton_solve"

struct row {
	double a[6], y[2]; /* two rows: A (2x3, row-major), right side */
	double rv[3];      /* rotation vector of R_rel in the parent's frame */
	double r0[9];      /* the parent's world rotation at frame 0 (for the axis) */
};

struct chain_state {
	const struct mo_motion *skel;
	struct mo_motion *cur, *aug;
	int *chmap;        /* skel channel -> aug channel */
	int *pos;          /* per joint: first aug position channel, or -1 */
	int *solve;        /* per joint: being solved */
	struct row *rows;  /* nj * (n_frames - 1) */
	int *n_rows;       /* per joint */
};

static double norm3(const double v[3])
{
	return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* cur's hierarchy with position channels before the rotations of every joint in solve[];
 * chmap and pos say where the channels went. */
static struct mo_motion *build_aug(const struct mo_motion *cur, const int *solve, int *chmap, int *pos)
{
	struct mo_motion *m = mo_motion_create();

	for (int k = 0; k < cur->n_joints; k++) {
		const struct mo_joint *j = &cur->joints[k];
		uint8_t ch[MO_MAX_CHANNELS_PER_JOINT];
		int n = 0, add = solve[k] ? 3 : 0;

		for (int i = 0; i < add; i++)
			ch[n++] = (uint8_t)(MO_XPOS + i);
		for (int c = 0; c < j->n_channels; c++)
			ch[n++] = j->channels[c];
		int idx = mo_motion_add_joint(m, j->name, j->parent, j->offset, n ? ch : NULL, n, j->end_site);
		if (idx != k) {
			mo_motion_destroy(m);
			return NULL;
		}
		int first = m->joints[k].first_channel;
		pos[k] = add ? first : -1;
		for (int c = 0; c < j->n_channels; c++)
			chmap[j->first_channel + c] = first + add + c;
	}
	mo_motion_set_frames(m, 1);
	return m;
}

static void expand(const int *amap, int n_free, const double *rv, double *full)
{
	for (int k = 0; k < n_free; k++)
		full[amap[k]] = rv[k];
}

/* Adds pair (before, after) of aug channel values to every solved joint's rows. */
static void add_pair(struct chain_state *st, const struct trk_camera *cam, const double *before,
		     const double *after, struct mo_xform *wb, struct mo_xform *wa, const struct mo_xform *w0,
		     int t_max)
{
	const struct mo_motion *aug = st->aug;

	mo_fk(aug, before, wb);
	mo_fk(aug, after, wa);
	for (int k = 0; k < aug->n_joints; k++) {
		if (!st->solve[k])
			continue;
		int p = aug->joints[k].parent;
		double pt[9], lb[9], la[9], lbt[9], rel[9], cr[9];
		double db[3], da[3], y[3], m[9];

		mo_mat_transpose(wb[p].r, pt);
		mo_mat_mul(pt, wb[k].r, lb);
		mo_mat_transpose(wa[p].r, pt);
		mo_mat_mul(pt, wa[k].r, la);
		mo_mat_transpose(lb, lbt);
		mo_mat_mul(la, lbt, rel);
		for (int i = 0; i < 3; i++) {
			db[i] = before[st->pos[k] + i] - st->cur->joints[k].offset[i];
			da[i] = after[st->pos[k] + i] - st->cur->joints[k].offset[i];
		}
		mo_mat_vec(rel, db, y);
		for (int i = 0; i < 3; i++)
			y[i] = da[i] - y[i];
		for (int i = 0; i < 9; i++)
			m[i] = (i % 4 == 0) - rel[i];
		mo_mat_mul(cam->r, wa[p].r, cr);
		struct row *r = &st->rows[(size_t)k * (size_t)t_max + (size_t)st->n_rows[k]++];
		for (int a = 0; a < 2; a++) {
			for (int c = 0; c < 3; c++)
				r->a[a * 3 + c] = cr[a * 3] * m[c] + cr[a * 3 + 1] * m[3 + c] + cr[a * 3 + 2] * m[6 + c];
			r->y[a] = cr[a * 3] * y[0] + cr[a * 3 + 1] * y[1] + cr[a * 3 + 2] * y[2];
		}
		mo_mat_to_rotvec(rel, r->rv);
		memcpy(r->r0, w0[p].r, sizeof(r->r0));
	}
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/* The least squares of one joint's rows (iteratively reweighted): e, and the fit's figures. */
static void solve_joint(const struct row *rows, int n, double min_cond, double e[3], struct skel_chain_fit *fit,
			double *sigma)
{
	double *w = xcalloc((size_t)n + 1, sizeof(double)), *res = xcalloc((size_t)n + 1, sizeof(double));
	double lam[3] = { 0, 0, 0 }, v[9];

	for (int j = 0; j < n; j++)
		w[j] = 1;
	memset(e, 0, 3 * sizeof(double));
	fit->q_free = 3;
	for (int it = 0; it < 5; it++) {
		double nm[9] = { 0 }, b[3] = { 0 };

		for (int j = 0; j < n; j++)
			for (int a = 0; a < 2; a++) {
				const double *ra = rows[j].a + 3 * a;
				for (int c = 0; c < 3; c++) {
					b[c] += w[j] * ra[c] * rows[j].y[a];
					for (int d = 0; d < 3; d++)
						nm[c * 3 + d] += w[j] * ra[c] * ra[d];
				}
			}
		skel_eigen3(nm, lam, v);
		double lmax = fmax(lam[0], fmax(lam[1], lam[2]));
		memset(e, 0, 3 * sizeof(double));
		fit->q_free = 0;
		for (int i = 0; i < 3; i++) {
			if (!(lmax > 0) || lam[i] < min_cond * lmax) {
				fit->q_free++;
				continue;
			}
			double vb = v[i] * b[0] + v[3 + i] * b[1] + v[6 + i] * b[2];
			for (int c = 0; c < 3; c++)
				e[c] += vb / lam[i] * v[c * 3 + i];
		}
		for (int j = 0; j < n; j++) {
			double s = 0;
			for (int a = 0; a < 2; a++) {
				const double *ra = rows[j].a + 3 * a;
				double r = ra[0] * e[0] + ra[1] * e[1] + ra[2] * e[2] - rows[j].y[a];
				s += r * r;
			}
			res[j] = sqrt(s);
		}
		/* Cauchy weights on 2.5x the median residual (a pair the tracker followed badly
		 * gives rows far off the others) */
		double *tmp = xcalloc((size_t)n + 1, sizeof(double));
		memcpy(tmp, res, (size_t)n * sizeof(double));
		qsort(tmp, (size_t)n, sizeof(double), cmp_double);
		double c = 2.5 * 1.4826 * tmp[n / 2] + 1e-12;
		free(tmp);
		for (int j = 0; j < n; j++)
			w[j] = 1 / (1 + (res[j] / c) * (res[j] / c));
	}
	double ss = 0, sy = 0, lmax = fmax(lam[0], fmax(lam[1], lam[2])), lmin = fmin(lam[0], fmin(lam[1], lam[2]));
	double lmin_used = INFINITY;
	for (int j = 0; j < n; j++) {
		ss += res[j] * res[j];
		sy += rows[j].y[0] * rows[j].y[0] + rows[j].y[1] * rows[j].y[1];
	}
	for (int i = 0; i < 3; i++)
		if (lmax > 0 && lam[i] >= min_cond * lmax)
			lmin_used = fmin(lmin_used, lam[i]);
	fit->rms_residual = n ? sqrt(ss / (2.0 * n)) : 0;
	fit->rms_step = n ? sqrt(sy / (2.0 * n)) : 0;
	fit->conditioning = lmax > 0 ? fmax(lmin, 0) / lmax : 0;
	/* the standard error of e along its worst observed direction, as if the rows were
	 * independent (they are not quite: a tracker's errors run over frames) */
	*sigma = isfinite(lmin_used) ? fit->rms_residual / sqrt(lmin_used) : INFINITY;
	free(w);
	free(res);
}

/* The hinge axis of one joint's relative rotations (world at frame 0), rank-1 SVD. */
static void joint_axis(const struct row *rows, int n, struct skel_chain_fit *fit)
{
	double *a = xcalloc((size_t)5 * (size_t)n + 1, sizeof(double));
	struct skel_hinge h;

	for (int j = 0; j < n; j++) {
		double wv[3];
		mo_mat_vec(rows[j].r0, rows[j].rv, wv);
		for (int i = 0; i < 3; i++)
			a[i * n + j] = wv[i];
	}
	if (skel_factor_hinge(a, 5, n, NULL, NULL, &h, NULL) == 0) {
		memcpy(fit->axis, h.omega, sizeof(fit->axis));
		fit->axis_confidence = h.confidence;
	} else {
		memset(fit->axis, 0, sizeof(fit->axis));
		fit->axis_confidence = 0;
	}
	free(a);
}

/* Support pixels each joint's capsules show at frame 0 (the prior pose). */
static void count_pixels(const struct mo_motion *skel, const double *values0, const struct trk_camera *cam,
			 const struct trk_capsule *caps, int n_caps, unsigned w, unsigned h, size_t *px)
{
	struct mo_xform *world = xcalloc((size_t)skel->n_joints, sizeof(*world));
	uint8_t *lab = xcalloc((size_t)w * h, 1);
	float *depth = xcalloc((size_t)w * h, sizeof(float));

	mo_fk(skel, values0, world);
	trk_support_render(caps, n_caps, world, cam, w, h, lab, depth);
	memset(px, 0, (size_t)skel->n_joints * sizeof(size_t));
	for (size_t i = 0; i < (size_t)w * h; i++)
		if (lab[i] && lab[i] <= n_caps && lab[i] < 255)
			px[caps[lab[i] - 1].joint]++;
	free(world);
	free(lab);
	free(depth);
}

/* One pass: track all frames with free offsets on the solved joints, fill the rows. */
static int track_pass(struct chain_state *st, const struct skel_chain_config *cfg, const struct frame *const *frames,
		      int n_frames, const double *values0, const struct trk_camera *cam, const struct trk_capsule *caps,
		      int n_caps)
{
	const struct mo_motion *skel = st->skel;
	int nj = skel->n_joints, t_max = n_frames - 1, rc = -EINVAL;
	int *amap = NULL, n_free = 0;
	struct trk_body *body = NULL;
	struct trk_track *tt = NULL;
	struct trk_capsule *cc = xcalloc((size_t)n_caps, sizeof(*cc));
	struct mo_xform *wb = xcalloc((size_t)nj, sizeof(*wb)), *wa = xcalloc((size_t)nj, sizeof(*wa));
	struct mo_xform *w0 = xcalloc((size_t)nj, sizeof(*w0));
	double *full0, *before, *after, *rv, *dp, *lo = NULL, *hi = NULL;
	struct trk_camera c = *cam;

	mo_motion_destroy(st->aug);
	st->aug = build_aug(st->cur, st->solve, st->chmap, st->pos);
	if (!st->aug) {
		log_write(LOG_LEVEL_ERROR, TAG, "chain solve: cannot rebuild the skeleton");
		goto done0;
	}
	int na = st->aug->n_channels;
	full0 = xcalloc((size_t)na + 1, sizeof(double));
	before = xcalloc((size_t)na + 1, sizeof(double));
	after = xcalloc((size_t)na + 1, sizeof(double));
	rv = xcalloc((size_t)na + 1, sizeof(double));
	dp = xcalloc((size_t)na + 1, sizeof(double));
	amap = xcalloc((size_t)na + 1, sizeof(int));
	for (int ch = 0; ch < skel->n_channels; ch++)
		full0[st->chmap[ch]] = values0[ch];
	for (int k = 0; k < nj; k++)
		if (st->pos[k] >= 0)
			for (int i = 0; i < 3; i++)
				full0[st->pos[k] + i] = st->cur->joints[k].offset[i];
	memcpy(cc, caps, (size_t)n_caps * sizeof(*cc));
	if (skel_capsules_follow(skel, st->cur, cc, n_caps) < 0)
		goto done;
	if (cfg->joint_margin > 0)
		for (int i = 0; i < n_caps; i++) {
			/* the capsule's ends pulled in: around a joint the prior's labels are unsure
			 * (a bone 20 % off moves the border between parent and child there) */
			double ab[3], len;
			for (int a = 0; a < 3; a++)
				ab[a] = cc[i].b[a] - cc[i].a[a];
			len = norm3(ab);
			if (!(len > 0))
				continue;
			double m = fmin(0.4 * len, cfg->joint_margin * len + cc[i].radius);
			for (int a = 0; a < 3; a++) {
				cc[i].a[a] += ab[a] / len * m;
				cc[i].b[a] -= ab[a] / len * m;
			}
		}
	rc = trk_body_create_held(st->aug, cfg->hold, full0, &body, amap, &n_free);
	if (rc)
		goto done;
	for (int k = 0; k < n_free; k++) {
		int j = trk_body_dof_joint(body, k);
		dp[k] = !trk_body_dof_rotation(body, k) && st->pos[j] >= 0 ? (cfg->offset_prior > 0 ? cfg->offset_prior : 1) : 1;
	}
	struct trk_track_config tc = cfg->track;
	tc.dof_prior = dp;
	tc.anchor = NULL;
	tc.lo = tc.hi = NULL;
	if (cfg->limits) {
		lo = xcalloc((size_t)n_free + 1, sizeof(double));
		hi = xcalloc((size_t)n_free + 1, sizeof(double));
		trk_cmu_limits(st->aug, amap, n_free, lo, hi);
		tc.lo = lo;
		tc.hi = hi;
	}
	rc = trk_track_create(&tc, body, cc, n_caps, &tt);
	if (rc)
		goto done;
	if (cfg->bg && tc.silhouette > 0 && (rc = trk_track_set_background(tt, cfg->bg)))
		goto done;
	for (int k = 0; k < n_free; k++)
		rv[k] = full0[amap[k]];
	rc = trk_track_start(tt, frames[0], rv, &c);
	if (rc)
		goto done;
	memcpy(before, full0, (size_t)na * sizeof(double));
	memcpy(after, full0, (size_t)na * sizeof(double));
	mo_fk(st->aug, full0, w0);
	memset(st->n_rows, 0, (size_t)nj * sizeof(int));
	for (int j = 1; j < n_frames; j++) {
		struct trk_track_result res;

		if (cfg->reset && j > 1) {
			/* the offsets back to the model's: the step then starts at d = 0 */
			for (int k = 0; k < n_free; k++)
				if (!trk_body_dof_rotation(body, k) && st->pos[trk_body_dof_joint(body, k)] >= 0)
					rv[k] = full0[amap[k]];
			rc = trk_track_start(tt, frames[j - 1], rv, &c);
			if (rc)
				goto done;
		}
		expand(amap, n_free, rv, before);
		rc = trk_track_step(tt, frames[j], rv, &c, &res);
		if (rc)
			goto done;
		expand(amap, n_free, rv, after);
		/* a pair the tracker did not follow tells nothing about the offsets */
		if (res.lost || res.recovered || res.status == TRK_DEGENERATE || res.status == TRK_OUT_OF_VIEW)
			continue;
		/* rows from frame 0 (d_0 = 0): the turn grows with j, so the rotation centre is
		 * pinned far better than by one pair's few degrees; or consecutive pairs */
		add_pair(st, &c, cfg->consecutive ? before : full0, after, wb, wa, w0, t_max);
	}
	rc = 0;
done:
	free(full0);
	free(before);
	free(after);
	free(rv);
	free(dp);
	free(lo);
	free(hi);
done0:
	trk_track_destroy(tt);
	trk_body_destroy(body);
	free(amap);
	free(cc);
	free(wb);
	free(wa);
	free(w0);
	return rc;
}

/* cc := the prior's capsules caps moved with skeleton cur's offsets (skel_capsules_follow). */
static void capsules_at(const struct mo_motion *skel, const struct mo_motion *cur, const struct trk_capsule *caps,
			int n_caps, struct trk_capsule *cc)
{
	memcpy(cc, caps, (size_t)n_caps * sizeof(*cc));
	skel_capsules_follow(skel, cur, cc, n_caps);
}

/* What one tracking run sees: the caller's frames, camera, background and tracker settings, or
 * all of them at half resolution (the length search's coarse sweeps). */
struct view {
	const struct frame *const *frames;
	struct trk_camera cam;
	struct trk_bg *bg;
	struct trk_track_config track;
};

struct half_view {
	struct view v;
	struct frame *fr;
	const struct frame **fp;
	uint8_t *luma;
	struct trk_bg *bg;
};

static void half_view_destroy(struct half_view *h)
{
	trk_bg_destroy(h->bg);
	free(h->fr);
	free(h->fp);
	free(h->luma);
	memset(h, 0, sizeof(*h));
}

/* The frames as the tracker's own pyramid level 1 (binomial smoothing, pixel x at full-size
 * pixel 2x), so the camera halves exactly as the tracker's level_camera does; the background
 * likewise (trk_bg_half). One copy per solve: n_frames quarter-size images. */
static int half_view_create(const struct view *full, int n, struct half_view *h)
{
	unsigned fw = full->track.width, fh = full->track.height, w = (fw + 1) / 2, hh = (fh + 1) / 2;
	struct trk_pyramid *pyr = NULL;
	int rc;

	memset(h, 0, sizeof(*h));
	for (int j = 0; j < n; j++)
		if (full->frames[j]->width != fw || full->frames[j]->height != fh) {
			log_write(LOG_LEVEL_ERROR, TAG, "chain solve: frame %d is %ux%u, the tracker's %ux%u", j,
				  full->frames[j]->width, full->frames[j]->height, fw, fh);
			return -EINVAL;
		}
	if ((rc = trk_pyramid_create(fw, fh, 2, &pyr)))
		return rc;
	h->fr = xcalloc((size_t)n, sizeof(*h->fr));
	h->fp = xcalloc((size_t)n, sizeof(*h->fp));
	h->luma = xcalloc((size_t)n * w * hh, 1);
	for (int j = 0; j < n; j++) {
		const struct frame *f = full->frames[j];
		uint8_t *dst = h->luma + (size_t)j * w * hh;

		trk_pyramid_build(pyr, f->luma, f->stride, 0);
		const struct trk_image *im = trk_pyramid_level(pyr, 1);
		for (unsigned y = 0; y < hh; y++)
			for (unsigned x = 0; x < w; x++) {
				long v = lrintf(im->data[y * im->stride + x]);
				dst[(size_t)y * w + x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : v);
			}
		h->fr[j] = *f;
		h->fr[j].luma = dst;
		h->fr[j].cb = h->fr[j].cr = NULL;
		h->fr[j].chroma_stride = 0;
		h->fr[j].width = w;
		h->fr[j].height = hh;
		h->fr[j].stride = w;
		h->fp[j] = &h->fr[j];
	}
	trk_pyramid_destroy(pyr);
	h->v.frames = h->fp;
	h->v.cam = full->cam;
	h->v.cam.scale *= 0.5;
	h->v.cam.focal *= 0.5;
	h->v.cam.cx *= 0.5;
	h->v.cam.cy *= 0.5;
	h->v.track = full->track;
	h->v.track.width = w;
	h->v.track.height = hh;
	h->v.track.levels = full->track.levels > 1 ? full->track.levels - 1 : 0;
	if (full->bg) {
		if ((rc = trk_bg_create(w, hh, &h->bg)) || (rc = trk_bg_half(full->bg, h->bg))) {
			half_view_destroy(h);
			return rc;
		}
	}
	h->v.bg = h->bg;
	return 0;
}

/* How well the plain tracker (no offset channels) follows view v's frames on skeleton m with
 * capsules caps: the mean intersection over union with the foreground (silhouette on), else
 * minus the mean rms residual; higher is better. vals (may be NULL) gets every frame's channel
 * values, n_frames rows of m->n_channels. */
static int track_fit(const struct skel_chain_config *cfg, const struct view *v, int n_frames,
		     const struct mo_motion *m, const double *values0, const struct trk_capsule *caps, int n_caps,
		     double *fit, double *record, const double *bound, double *vals)
{
	int *map = xcalloc((size_t)m->n_channels + 1, sizeof(int)), n_free = 0, rc;
	struct trk_body *body = NULL;
	struct trk_track *tt = NULL;
	double *rv = xcalloc((size_t)m->n_channels + 1, sizeof(double)), *lo = NULL, *hi = NULL, sum = 0;
	struct trk_track_config tc = v->track;
	struct trk_camera c = v->cam;
	int sil = v->bg && tc.silhouette > 0;

	tc.dof_prior = tc.anchor = tc.lo = tc.hi = NULL;
	rc = trk_body_create_held(m, cfg->hold, values0, &body, map, &n_free);
	if (rc)
		goto done;
	if (cfg->limits) {
		lo = xcalloc((size_t)n_free + 1, sizeof(double));
		hi = xcalloc((size_t)n_free + 1, sizeof(double));
		trk_cmu_limits(m, map, n_free, lo, hi);
		tc.lo = lo;
		tc.hi = hi;
	}
	for (int k = 0; k < n_free; k++)
		rv[k] = values0[map[k]];
	if (vals)
		for (int j = 0; j < n_frames; j++)
			memcpy(vals + (size_t)j * (size_t)m->n_channels, values0, (size_t)m->n_channels * sizeof(double));
	if ((rc = trk_track_create(&tc, body, caps, n_caps, &tt)) || (sil && (rc = trk_track_set_background(tt, v->bg))) ||
	    (rc = trk_track_start(tt, v->frames[0], rv, &c)))
		goto done;
	for (int j = 1; j < n_frames; j++) {
		struct trk_track_result res;
		if ((rc = trk_track_step(tt, v->frames[j], rv, &c, &res)))
			goto done;
		for (int k = 0; vals && k < n_free; k++)
			vals[(size_t)j * (size_t)m->n_channels + (size_t)map[k]] = rv[k];
		sum += sil ? res.iou : -res.rms_residual;
		if (record)
			record[j] = sum;
		/* a try already behind the best by more than abort_margin a frame will not catch up
		 * (the fit falls as a track drifts): stop it, it loses */
		if (bound && j >= 5 && sum < bound[j] - cfg->abort_margin * j) {
			*fit = -INFINITY;
			goto done;
		}
	}
	*fit = sum / (n_frames - 1);
done:
	trk_track_destroy(tt);
	trk_body_destroy(body);
	free(map);
	free(rv);
	free(lo);
	free(hi);
	return rc;
}

/* Whether the length search scales joint k's bone: the chosen joints' bones, and the End Sites
 * below them (a shin to the foot's end, a forearm to the hand's). */
static int searched(const struct mo_motion *skel, const int *want, int k)
{
	const struct mo_joint *j = &skel->joints[k];
	return (want[k] || (j->end_site && j->parent >= 0 && want[j->parent])) && norm3(j->offset) > 0;
}

/* The lengths by search: every chosen bone scaled by 1 +- step in turn, kept where the plain
 * tracker then follows the frames better (track_fit), step halved each sweep; the first
 * sweeps on the half-size view (a quarter of the pixels, a fifth of the time per try), the
 * last at full size. On the CMU renders 4 sweeps with 3 coarse beat 3 at full size on 4 of 6
 * clips for 35-40 % less CPU (docs/skeleton_solve.md). */
static int search_lengths(const struct skel_chain_config *cfg, const struct view *full, int n_frames,
			  const struct mo_motion *skel, const double *values0, const struct trk_capsule *caps,
			  int n_caps, const int *want, struct chain_state *st, struct skel_chain_fit *fits,
			  struct skel_chain_summary *sum, double *best_vals)
{
	struct trk_capsule *cc = xcalloc((size_t)n_caps, sizeof(*cc));
	double best, step = cfg->search_step > 0 ? cfg->search_step : 0.1;
	unsigned sweeps = cfg->search_sweeps ? cfg->search_sweeps : 4;
	unsigned coarse = cfg->search_full_size ? 0 : !cfg->search_coarse ? sweeps - 1 :
			  cfg->search_coarse < sweeps ? cfg->search_coarse : sweeps;
	struct half_view half = { 0 };
	const struct view *v = full;
	int rc;

	capsules_at(skel, st->cur, caps, n_caps, cc);
	double *best_rec = xcalloc((size_t)n_frames, sizeof(double)), *rec = xcalloc((size_t)n_frames, sizeof(double));
	/* every frame's values of the best full-size run, for the bend axes (one run fewer) */
	size_t n_vals = (size_t)n_frames * (size_t)skel->n_channels;
	double *try_vals = xcalloc(n_vals + 1, sizeof(double));
	const double *bound = cfg->abort_margin > 0 ? best_rec : NULL;
	rc = track_fit(cfg, full, n_frames, st->cur, values0, cc, n_caps, &best, best_rec, NULL, best_vals);
	if (!sum->verified)
		sum->fit_prior = best;
	if (!rc && coarse) {
		rc = half_view_create(full, n_frames, &half);
		v = &half.v;
		if (!rc)
			rc = track_fit(cfg, v, n_frames, st->cur, values0, cc, n_caps, &best, best_rec, NULL, NULL);
	}
	for (unsigned sweep = 0; !rc && sweep < sweeps; sweep++, step *= 0.5) {
		if (sweep == coarse && v != full) {
			/* on to the full view: the best so far scored again there */
			v = full;
			capsules_at(skel, st->cur, caps, n_caps, cc);
			if ((rc = track_fit(cfg, v, n_frames, st->cur, values0, cc, n_caps, &best, best_rec, NULL, best_vals)))
				break;
		}
		for (int k = 0; !rc && k < skel->n_joints; k++) {
			double o[3], f;
			int moved = 0;
			if (!searched(skel, want, k))
				continue;
			memcpy(o, st->cur->joints[k].offset, sizeof(o));
			for (int sgn = -1; sgn <= 1 && !moved && !rc; sgn += 2)
				for (int rep = 0; rep < 3 && !rc; rep++) {
					/* keep going while it improves: a 20 % error is two steps of 0.1 */
					for (int i = 0; i < 3; i++)
						st->cur->joints[k].offset[i] = o[i] * (1 + sgn * step);
					capsules_at(skel, st->cur, caps, n_caps, cc);
					rc = track_fit(cfg, v, n_frames, st->cur, values0, cc, n_caps, &f, rec, bound,
						       v == full ? try_vals : NULL);
					sum->evaluations++;
					sum->evaluations_coarse += v != full;
					if (rc || !(f > best))
						break;
					best = f;
					memcpy(best_rec, rec, (size_t)n_frames * sizeof(double));
					if (v == full)
						memcpy(best_vals, try_vals, n_vals * sizeof(double));
					moved = 1;
					memcpy(o, st->cur->joints[k].offset, sizeof(o));
					fits[k].status = SKEL_SOLVED;
				}
			memcpy(st->cur->joints[k].offset, o, sizeof(o));
		}
	}
	if (!rc && v != full) {
		/* every sweep was coarse: the answer's fit on the caller's view */
		capsules_at(skel, st->cur, caps, n_caps, cc);
		rc = track_fit(cfg, full, n_frames, st->cur, values0, cc, n_caps, &best, NULL, NULL, best_vals);
	}
	sum->fit_solved = best;
	half_view_destroy(&half);
	free(try_vals);
	free(cc);
	free(best_rec);
	free(rec);
	return rc;
}

/* The bend axis of every joint with one child bone, from one tracking run on the answer
 * (skeleton m, capsules caps): the child bone's direction relative to the parent, in world at
 * frame 0, e_j = R_p0 R_pj^T R_kj o_c, sweeps a circle about a hinge's axis, so the axis is the
 * normal of the plane the e_j span (the least eigenvector of their scatter). Unlike the rank-1
 * fit of the relative rotations it is blind to the limb's twist about itself, which the image
 * barely sees and which dominates the tracked rotations (docs/skeleton_solve.md). */
static int bend_axes(const struct skel_chain_config *cfg, const struct view *v, int n_frames,
		     const struct mo_motion *m, const double *values0, const struct trk_capsule *caps, int n_caps,
		     const double *tracked, struct skel_chain_fit *fits)
{
	int nj = m->n_joints, nc = m->n_channels, rc = 0;
	double *vals = xcalloc((size_t)n_frames * (size_t)nc + 1, sizeof(double)), fit;
	struct mo_xform *w0 = xcalloc((size_t)nj, sizeof(*w0)), *wj = xcalloc((size_t)nj, sizeof(*wj));
	int *child = xcalloc((size_t)nj, sizeof(int));
	double *e = xcalloc((size_t)nj * (size_t)n_frames * 3 + 1, sizeof(double));

	if (tracked)
		memcpy(vals, tracked, (size_t)n_frames * (size_t)nc * sizeof(double));
	else if ((rc = track_fit(cfg, v, n_frames, m, values0, caps, n_caps, &fit, NULL, NULL, vals)))
		goto done;
	/* the one child whose bone the joint turns; none for a joint with two (a pelvis) */
	for (int k = 0; k < nj; k++)
		child[k] = -1;
	for (int c = 0; c < nj; c++) {
		int p = m->joints[c].parent;
		if (p >= 0 && norm3(m->joints[c].offset) > 0)
			child[p] = child[p] == -1 ? c : -2;
	}
	mo_fk(m, vals, w0);
	for (int j = 0; j < n_frames; j++) {
		mo_fk(m, vals + (size_t)j * (size_t)nc, wj);
		for (int k = 0; k < nj; k++) {
			int p = m->joints[k].parent, c = child[k];
			double rel[9], tmp[9], d[3];
			if (p < 0 || c < 0)
				continue;
			mo_mat_transpose(wj[p].r, tmp);
			mo_mat_mul(w0[p].r, tmp, rel);
			mo_mat_mul(rel, wj[k].r, tmp);
			mo_mat_vec(tmp, m->joints[c].offset, d);
			double len = norm3(d);
			for (int i = 0; i < 3; i++)
				e[((size_t)k * (size_t)n_frames + (size_t)j) * 3 + (size_t)i] = d[i] / len;
		}
	}
	for (int k = 0; k < nj; k++) {
		const double *ek = e + (size_t)k * (size_t)n_frames * 3;
		double mean[3] = { 0 }, sc[9] = { 0 }, lam[3], vec[9];
		if (m->joints[k].parent < 0 || child[k] < 0)
			continue;
		for (int j = 0; j < n_frames; j++)
			for (int i = 0; i < 3; i++)
				mean[i] += ek[3 * j + i] / n_frames;
		for (int j = 0; j < n_frames; j++)
			for (int a = 0; a < 3; a++)
				for (int b = 0; b < 3; b++)
					sc[3 * a + b] += (ek[3 * j + a] - mean[a]) * (ek[3 * j + b] - mean[b]) / n_frames;
		skel_eigen3(sc, lam, vec); /* vec's columns are the vectors (skel_private.h) */
		int lo = 0, mid = 1, hi = 2;
		for (int i = 0; i < 3; i++) {
			if (lam[i] < lam[lo])
				lo = i;
			if (lam[i] > lam[hi])
				hi = i;
		}
		mid = 3 - lo - hi;
		if (lo == hi)
			continue;
		/* how far the child bone turned from its frame-0 direction at most */
		double far = 0;
		for (int j = 1; j < n_frames; j++) {
			double c = ek[3 * j] * ek[0] + ek[3 * j + 1] * ek[1] + ek[3 * j + 2] * ek[2];
			far = fmax(far, acos(fmax(-1, fmin(1, c))));
		}
		fits[k].bend_deg = far * 180 / M_PI;
		fits[k].bend_confidence = lam[mid] > 0 ? 1 - fmax(lam[lo], 0) / lam[mid] : 0;
		for (int i = 0; i < 3; i++)
			fits[k].bend_axis[i] = vec[3 * i + lo];
	}
done:
	free(vals);
	free(w0);
	free(wj);
	free(child);
	free(e);
	return rc;
}

int skel_chain_solve(const struct skel_chain_config *cfg, const struct frame *const *frames, int n_frames,
		     const struct mo_motion *skel, const double *values0, const struct trk_camera *cam,
		     const struct trk_capsule *caps, int n_caps, struct skel_chain_fit *fits,
		     struct skel_chain_summary *sum, struct mo_motion **out)
{
	struct chain_state st = { .skel = skel };
	struct skel_chain_summary dummy;
	int rc = 0, nj, n_solved = 0;

	if (out)
		*out = NULL;
	if (!cfg || !frames || !skel || !values0 || !cam || !caps || n_caps < 1 || !fits || n_frames < 3 ||
	    !cfg->track.width || !cfg->track.height) {
		log_write(LOG_LEVEL_ERROR, TAG, "chain solve: bad input (%d frames; at least 3)", n_frames);
		return -EINVAL;
	}
	nj = skel->n_joints;
	if (!sum)
		sum = &dummy;
	memset(sum, 0, sizeof(*sum));
	unsigned passes = cfg->passes ? cfg->passes : 4;
	size_t min_px = cfg->min_pixels ? cfg->min_pixels : 150;
	double min_rot = cfg->min_rotation_deg > 0 ? cfg->min_rotation_deg : 8;
	double min_cond = cfg->min_conditioning > 0 ? cfg->min_conditioning : 0.05;
	double max_move = cfg->max_move > 0 ? cfg->max_move : 0.5;
	double max_split = cfg->max_split > 0 ? cfg->max_split : 0.1;
	int t_max = n_frames - 1;
	size_t *px = xcalloc((size_t)nj, sizeof(size_t));
	int *free_rot = xcalloc((size_t)nj, sizeof(int)), *map = xcalloc((size_t)skel->n_channels + 1, sizeof(int));
	int *ever = xcalloc((size_t)nj, sizeof(int)), *want = xcalloc((size_t)nj, sizeof(int));
	int *depth = xcalloc((size_t)nj, sizeof(int));
	double *tracked = NULL; /* the search's best run on the answer, for the bend axes */
	struct trk_body *tb = NULL;
	int n_free = 0;
	double size = 0;
	const struct view full = { .frames = frames, .cam = *cam, .bg = cfg->bg, .track = cfg->track };

	/* which joints turn at all under the caller's holds */
	rc = trk_body_create_held(skel, cfg->hold, values0, &tb, map, &n_free);
	if (rc)
		goto done;
	for (int k = 0; k < n_free; k++)
		if (trk_body_dof_rotation(tb, k))
			free_rot[trk_body_dof_joint(tb, k)] = 1;
	count_pixels(skel, values0, cam, caps, n_caps, cfg->track.width, cfg->track.height, px);
	for (int k = 0; k < nj; k++)
		size += norm3(skel->joints[k].offset);
	st.cur = mo_motion_clone(skel);
	st.chmap = xcalloc((size_t)skel->n_channels + 1, sizeof(int));
	st.pos = xcalloc((size_t)nj, sizeof(int));
	st.solve = xcalloc((size_t)nj, sizeof(int));
	st.n_rows = xcalloc((size_t)nj, sizeof(int));
	st.rows = xcalloc((size_t)nj * (size_t)t_max, sizeof(*st.rows));
	for (int k = 0; k < nj; k++) {
		const struct mo_joint *j = &skel->joints[k];
		int has_pos = 0;

		for (int c = 0; c < j->n_channels; c++)
			has_pos |= j->channels[c] <= MO_ZPOS;
		memset(&fits[k], 0, sizeof(fits[k]));
		fits[k].joint = k;
		fits[k].status = SKEL_NO_MOTION;
		fits[k].pixels = px[k];
		memcpy(fits[k].offset, j->offset, sizeof(fits[k].offset));
		memcpy(fits[k].prior_offset, j->offset, sizeof(fits[k].offset));
		want[k] = j->parent >= 0 && !j->end_site && free_rot[k] && !has_pos && px[k] >= min_px &&
			  (!cfg->solve || cfg->solve[k]);
		depth[k] = j->parent >= 0 ? depth[j->parent] + 1 : 0;
	}
	for (unsigned pass = 0; pass < passes && cfg->method != SKEL_CHAIN_SEARCH; pass++) {
		int any = 0;

		/* With every offset free at once each segment is a free rigid body again (its
		 * joint's 3 turns and 3 shifts), and the chain no longer ties it to its parent: so
		 * alternately the joints of odd and of even depth, a parent never with its child. */
		for (int k = 0; k < nj; k++) {
			st.solve[k] = want[k] && (cfg->all_at_once || (depth[k] & 1) == (int)(pass & 1));
			any |= st.solve[k];
		}
		if (!any)
			break;
		rc = track_pass(&st, cfg, frames, n_frames, values0, cam, caps, n_caps);
		if (rc)
			goto done;
		for (int k = 0; k < nj; k++) {
			struct skel_chain_fit *f = &fits[k];
			double e[3], sigma, rot = 0, bone = norm3(skel->joints[k].offset);
			int n = st.n_rows[k];
			const struct row *rows = st.rows + (size_t)k * (size_t)t_max;

			if (!st.solve[k])
				continue;
			for (int j = 0; j < n; j++)
				rot = fmax(rot, norm3(rows[j].rv));
			f->pairs = n;
			f->rotation_deg = rot * 180 / M_PI;
			if (n < 2) {
				f->status = SKEL_TOO_FEW_FRAMES;
				continue;
			}
			if (f->rotation_deg < min_rot) {
				f->status = SKEL_NO_MOTION;
				continue;
			}
			solve_joint(rows, n, min_cond, e, f, &sigma);
			joint_axis(rows, n, f);
			f->last_e = norm3(e);
			/* the two halves of the take solved apart must agree: rows that do not pin e
			 * (too little turn for the tracker's noise in d) give halves far apart */
			{
				struct skel_chain_fit h1 = *f, h2 = *f;
				double e1[3], e2[3], s1, s2, de[3];
				int m = n / 2;
				f->split = INFINITY;
				if (m >= 3 && n - m >= 3) {
					solve_joint(rows, m, min_cond, e1, &h1, &s1);
					solve_joint(rows + m, n - m, min_cond, e2, &h2, &s2);
					if (h1.q_free == f->q_free && h2.q_free == f->q_free) {
						for (int i = 0; i < 3; i++)
							de[i] = e1[i] - e2[i];
						f->split = norm3(de);
					}
				}
			}
			if (f->q_free == 3) {
				f->status = SKEL_NO_MOTION;
				continue;
			}
			/* a move no bone error could make, or one the rows pin no better than
			 * 5 % of the bone: the prior is kept */
			double dist = 0;
			for (int i = 0; i < 3; i++)
				dist += (st.cur->joints[k].offset[i] + e[i] - skel->joints[k].offset[i]) *
					(st.cur->joints[k].offset[i] + e[i] - skel->joints[k].offset[i]);
			if (sqrt(dist) > max_move * bone + 0.02 * size || !(sigma < 0.05 * bone + 1e-3 * size) ||
			    !(f->split < max_split * bone + 1e-3 * size)) {
				f->status = SKEL_IMPLAUSIBLE;
				continue;
			}
			f->status = SKEL_SOLVED;
			ever[k] = 1;
			for (int i = 0; i < 3; i++)
				st.cur->joints[k].offset[i] += e[i];
		}
	}
	for (int k = 0; k < nj; k++) {
		if (ever[k] && fits[k].status != SKEL_SOLVED)
			fits[k].status = SKEL_SOLVED; /* solved on an earlier pass: its offset stands */
		n_solved += fits[k].status == SKEL_SOLVED;
	}
	if (n_solved && !cfg->no_verify && cfg->method != SKEL_CHAIN_SEARCH) {
		/* The whole answer must let the plain tracker follow the frames at least as well
		 * as the prior does; the rows' own checks pass solutions that do not (measured on
		 * the CMU dance: mean IoU 0.92 with the prior, 0.90 solved, 0.98 with the truth). */
		struct trk_capsule *cc = xcalloc((size_t)n_caps, sizeof(*cc));
		capsules_at(skel, st.cur, caps, n_caps, cc);
		rc = track_fit(cfg, &full, n_frames, skel, values0, caps, n_caps, &sum->fit_prior, NULL, NULL, NULL);
		if (!rc)
			rc = track_fit(cfg, &full, n_frames, st.cur, values0, cc, n_caps, &sum->fit_solved, NULL, NULL, NULL);
		free(cc);
		if (rc)
			goto done;
		sum->verified = 1;
		if (sum->fit_solved < sum->fit_prior) {
			sum->reverted = n_solved;
			for (int k = 0; k < nj; k++)
				if (fits[k].status == SKEL_SOLVED) {
					fits[k].status = SKEL_IMPLAUSIBLE;
					memcpy(st.cur->joints[k].offset, skel->joints[k].offset, sizeof(double) * 3);
				}
			n_solved = 0;
		}
	}
	if (cfg->method != SKEL_CHAIN_RELATION) {
		tracked = xcalloc((size_t)n_frames * (size_t)skel->n_channels + 1, sizeof(double));
		rc = search_lengths(cfg, &full, n_frames, skel, values0, caps, n_caps, want, &st, fits, sum, tracked);
		if (rc)
			goto done;
		n_solved = 0;
		for (int k = 0; k < nj; k++)
			n_solved += fits[k].status == SKEL_SOLVED;
	}
	{
		/* the bend axes from the search's best run on the answer (what the tracker will
		 * use), or one more run on it */
		struct trk_capsule *cc = xcalloc((size_t)n_caps, sizeof(*cc));
		capsules_at(skel, st.cur, caps, n_caps, cc);
		rc = bend_axes(cfg, &full, n_frames, st.cur, values0, cc, n_caps, tracked, fits);
		free(cc);
		if (rc)
			goto done;
	}
	for (int k = 0; k < nj; k++)
		memcpy(fits[k].offset, st.cur->joints[k].offset, sizeof(fits[k].offset));
	sum->n_solved = n_solved;
	if (out) {
		*out = mo_motion_clone(skel);
		for (int k = 0; k < nj; k++)
			memcpy((*out)->joints[k].offset, st.cur->joints[k].offset, sizeof(fits[k].offset));
	}
	rc = n_solved ? 0 : -ENODATA;
done:
	trk_body_destroy(tb);
	mo_motion_destroy(st.cur);
	mo_motion_destroy(st.aug);
	free(st.chmap);
	free(st.pos);
	free(st.solve);
	free(st.n_rows);
	free(st.rows);
	free(px);
	free(free_rot);
	free(map);
	free(ever);
	free(want);
	free(depth);
	free(tracked);
	return rc;
}
