/* SPDX-License-Identifier: MIT */
/* trk_bgtake: the static background of a take estimated from the take's own frames, for video
 * that has no empty frames (a fixed camera, a person who moves).
 *
 * Design. trk_bgtake_add keeps a bounded, evenly spaced sample of the take's luma planes: every
 * `stride`-th frame, and when the store is full every other kept frame is dropped and the
 * stride doubles, so that a take of any length leaves between max/2 and max frames spread over
 * all of it (memory is max * width * height bytes, allocated at create; add never allocates).
 * trk_bgtake_estimate then looks at each pixel's kept values on their own:
 *
 * - a value cluster is the set of kept values within `tolerance` grey levels of a centre;
 * - MODE picks the cluster with the most values (the scene is what the pixel shows most
 *   often), RUN the one around the longest run of consecutive kept frames that stay within the
 *   tolerance of their running mean (the scene is what stays still longest; a person who stands
 *   still for a while is also still, but seldom as long as the wall behind her), MEDIAN the
 *   median with a cluster around it;
 * - the pixel's mean is the cluster's mean, its support the share of kept frames in the
 *   cluster (its confidence), its spread the cluster's standard deviation.
 *
 * A pixel the person covers in most frames has a small cluster of its scene, or none, beside
 * those of her clothes, and the per-pixel choice may take her clothes: its support is low.
 * Per pixel only (no_fill), the spread handed to trk_bg grows as the support falls (see
 * spread_of), so that trk_bg_foreground's test there (|I - mean| > threshold + 3 sigma)
 * becomes weak instead of wrong. With the fill (the default), such a pixel is decided by its
 * neighbourhood instead: the confident pixels' background, filled in across the rest, says
 * roughly what the scene shows there (a studio wall, a floor), and of the pixel's own clusters
 * the one nearest that is taken (see refill). On the squats clip that was the difference
 * between a mask that matched the body in no frame (IoU 0.2-0.4) and one that does in all
 * (docs/tracker.md, ninth part). A body part that never moves (feet planted for the whole
 * take) stays part of the background either way: nothing in the frames tells it apart.
 *
 * A camera that shifts by a few pixels (cfg.align, the taiji clip) breaks the per-pixel view
 * along every scene edge: the kept frames are then registered to their per-pixel median
 * (trk_bgalign) and resampled before anything else, and the estimate is in that view. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"

#define MAX_KEPT 1024 /* frames held at most (a per-pixel scratch of this many bytes) */

struct trk_bgtake {
	struct trk_bgtake_config cfg;
	uint8_t *planes;  /* cfg.max_frames planes of w * h bytes */
	size_t kept;      /* planes holding a frame */
	size_t seen;      /* frames offered to add */
	size_t stride;    /* a frame is kept when seen % stride == 0 */
	int normalised;   /* the kept frames' exposure was divided out (normalise_gain) */
	int aligned;      /* the kept frames were registered to the first (cfg.align, align_frames) */
	double shift[MAX_KEPT][2]; /* align_frames: each kept frame's shift against the first */
};

const char *trk_bgtake_method_name(enum trk_bgtake_method m)
{
	switch (m) {
	case TRK_BGTAKE_MODE: return "mode";
	case TRK_BGTAKE_RUN: return "run";
	case TRK_BGTAKE_MEDIAN: return "median";
	}
	return "?";
}

int trk_bgtake_create(const struct trk_bgtake_config *cfg, struct trk_bgtake **out)
{
	struct trk_bgtake *bt;
	struct trk_bgtake_config c = *cfg;

	if (!c.max_frames)
		c.max_frames = 64;
	if (!(c.tolerance > 0))
		c.tolerance = 6;
	if (!(c.min_support > 0))
		c.min_support = 0.2;
	if (!(c.full_support > 0))
		c.full_support = 0.5;
	if (!(c.confident > 0))
		c.confident = 0.8;
	if (!c.width || !c.height || c.width > 16384 || c.height > 16384 || c.max_frames < 2 ||
	    c.max_frames > MAX_KEPT || c.max_frames % 2 || c.tolerance > 128 || c.min_support >= 1 ||
	    c.full_support > 1 || c.min_support > c.full_support ||
	    (c.method != TRK_BGTAKE_MODE && c.method != TRK_BGTAKE_RUN && c.method != TRK_BGTAKE_MEDIAN)) {
		log_error("take background: %ux%u, %u frames (even, 2-%d), tolerance %g, support %g..%g, method %d",
			  c.width, c.height, c.max_frames, MAX_KEPT, c.tolerance, c.min_support, c.full_support,
			  (int)c.method);
		return -EINVAL;
	}
	bt = xcalloc(1, sizeof(*bt));
	bt->cfg = c;
	bt->planes = xcalloc((size_t)c.max_frames * c.width * c.height, 1);
	bt->stride = 1;
	*out = bt;
	return 0;
}

void trk_bgtake_destroy(struct trk_bgtake *bt)
{
	if (!bt)
		return;
	free(bt->planes);
	free(bt);
}

size_t trk_bgtake_frames(const struct trk_bgtake *bt)
{
	return bt->kept;
}

int trk_bgtake_add(struct trk_bgtake *bt, const struct frame *f)
{
	unsigned w = bt->cfg.width, h = bt->cfg.height;
	size_t plane = (size_t)w * h;

	if (f->width != w || f->height != h) {
		log_error("frame is %ux%u, the take background is %ux%u", f->width, f->height, w, h);
		return -EINVAL;
	}
	if (bt->seen++ % bt->stride)
		return 0;
	if (bt->kept == bt->cfg.max_frames) {
		/* Full: keep the even ones (frames 0, 2 stride, 4 stride, ...), then this frame, at
		 * index max/2 * 2 stride, is the next of the doubled stride. */
		for (size_t i = 1; i < bt->kept / 2; i++)
			memcpy(bt->planes + i * plane, bt->planes + 2 * i * plane, plane);
		bt->kept /= 2;
		bt->stride *= 2;
		if ((bt->seen - 1) % bt->stride)
			return 0;
	}
	for (unsigned y = 0; y < h; y++)
		memcpy(bt->planes + bt->kept * plane + (size_t)y * w, f->luma + (size_t)y * f->stride, w);
	bt->kept++;
	bt->normalised = 0;
	bt->aligned = 0;
	return 0;
}

/* The cluster of v (n values) within tol of centre c: mean, standard deviation, count. */
static unsigned cluster(const uint8_t *v, unsigned n, double c, double tol, double *mean, double *sd)
{
	double s = 0, s2 = 0;
	unsigned k = 0;

	for (unsigned i = 0; i < n; i++)
		if (fabs(v[i] - c) <= tol) {
			s += v[i];
			s2 += (double)v[i] * v[i];
			k++;
		}
	if (!k) {
		*mean = c;
		*sd = 0;
		return 0;
	}
	*mean = s / k;
	double var = s2 / k - *mean * *mean;

	*sd = sqrt(var > 0 ? var : 0);
	return k;
}

/* MODE: the centre of the densest window of width 2 tol over the value histogram (hist has
 * 256 bins; ties go to the darker window). */
static double mode_centre(const unsigned *hist, double tol)
{
	int r = (int)floor(tol), best_c = 0;
	unsigned best = 0, cur = 0;

	/* cur = sum of hist[c - r .. c + r], slid over c. */
	for (int i = 0; i <= r && i < 256; i++)
		cur += hist[i];
	for (int c = 0; c < 256; c++) {
		if (cur > best) {
			best = cur;
			best_c = c;
		}
		if (c + r + 1 < 256)
			cur += hist[c + r + 1];
		if (c - r >= 0)
			cur -= hist[c - r];
	}
	return best_c;
}

/* RUN: the running mean of the longest run of consecutive values each within tol of the mean
 * of the run before it (the earlier run on ties). */
static double run_centre(const uint8_t *v, unsigned n, double tol)
{
	double best_m = v[0], s = v[0];
	unsigned best = 1, len = 1;

	for (unsigned i = 1; i < n; i++) {
		if (fabs(v[i] - s / len) <= tol) {
			s += v[i];
			len++;
		} else {
			s = v[i];
			len = 1;
		}
		if (len > best) {
			best = len;
			best_m = s / len;
		}
	}
	return best_m;
}

/* Push-pull fill (Gortler et al. 1996): out = val where w = 1, elsewhere the weighted means of
 * coarser and coarser 2x2 blocks (bilinearly upsampled), blended in as each level's weight
 * falls short of 1. val and
 * w are w x h; scratch holds fill_scratch_floats(w, h) floats. */
static size_t fill_scratch_floats(unsigned w, unsigned h)
{
	size_t total = 0;

	while (w > 1 || h > 1) {
		w = (w + 1) / 2;
		h = (h + 1) / 2;
		total += 2 * (size_t)w * h;
	}
	return total + 2;
}

/* Level c (cw x ch) sampled bilinearly where pixel (x, y) of the level below (twice the size)
 * lies: at ((x + 0.5) / 2 - 0.5, (y + 0.5) / 2 - 0.5), clamped to the outer pixel centres.
 * Nearest sampling left the fill in 8-32 px blocks whose steps showed as foreground. */
static double upsample(const float *c, unsigned cw, unsigned ch, unsigned x, unsigned y)
{
	double fx = (x + 0.5) / 2 - 0.5, fy = (y + 0.5) / 2 - 0.5;

	fx = fx < 0 ? 0 : fx > cw - 1 ? cw - 1 : fx;
	fy = fy < 0 ? 0 : fy > ch - 1 ? ch - 1 : fy;
	unsigned x0 = (unsigned)fx, y0 = (unsigned)fy;
	unsigned x1 = x0 + 1 < cw ? x0 + 1 : x0, y1 = y0 + 1 < ch ? y0 + 1 : y0;
	double ax = fx - x0, ay = fy - y0;
	double top = c[(size_t)y0 * cw + x0] * (1 - ax) + c[(size_t)y0 * cw + x1] * ax;
	double bot = c[(size_t)y1 * cw + x0] * (1 - ax) + c[(size_t)y1 * cw + x1] * ax;

	return top * (1 - ay) + bot * ay;
}

static void push_pull(const float *val, const float *wt, unsigned w, unsigned h, float *scratch, float *out)
{
	/* Level l's weighted sum and weight (as means over its block), finest first. */
	const float *s_prev = NULL, *w_prev = NULL;
	float *lev_s[32], *lev_w[32];
	unsigned lw[32], lh[32], nl = 0, cw = w, ch = h;
	float *p = scratch;

	for (size_t k = 0; k < (size_t)w * h; k++)
		out[k] = val[k] * wt[k]; /* level 0's weighted sum, in out until the pull */
	s_prev = out;
	w_prev = wt;
	while ((cw > 1 || ch > 1) && nl < 32) {
		unsigned nw = (cw + 1) / 2, nh = (ch + 1) / 2;
		float *ns = p, *nwt = p + (size_t)nw * nh;

		p += 2 * (size_t)nw * nh;
		for (unsigned y = 0; y < nh; y++)
			for (unsigned x = 0; x < nw; x++) {
				double ss = 0, ww = 0;
				unsigned cnt = 0;

				for (unsigned dy = 0; dy < 2; dy++)
					for (unsigned dx = 0; dx < 2; dx++) {
						unsigned sx = 2 * x + dx, sy = 2 * y + dy;

						if (sx >= cw || sy >= ch)
							continue;
						ss += s_prev[(size_t)sy * cw + sx];
						ww += w_prev[(size_t)sy * cw + sx];
						cnt++;
					}
				ns[(size_t)y * nw + x] = (float)(ss / cnt);
				nwt[(size_t)y * nw + x] = (float)(ww / cnt);
			}
		lev_s[nl] = ns;
		lev_w[nl] = nwt;
		lw[nl] = nw;
		lh[nl] = nh;
		nl++;
		s_prev = ns;
		w_prev = nwt;
		cw = nw;
		ch = nh;
	}
	/* Pull, coarsest first: a level's value is its own mean where its weight is 1, the coarser
	 * level's (nearest) where it is 0, the blend in between; in place of the sums. */
	for (unsigned l = nl; l-- > 0;) {
		float *ls = lev_s[l], *lwt = lev_w[l];

		for (unsigned y = 0; y < lh[l]; y++)
			for (unsigned x = 0; x < lw[l]; x++) {
				size_t k = (size_t)y * lw[l] + x;
				double wk = lwt[k] > 1 ? 1 : lwt[k];

				if (l + 1 == nl) {
					/* The coarsest: the mean itself (mid-grey if nothing is known). */
					ls[k] = wk > 0 ? (float)(ls[k] / wk) : 128.0f;
					continue;
				}
				double c = upsample(lev_s[l + 1], lw[l + 1], lh[l + 1], x, y);

				/* ls holds W mean: the blend W mean + (1 - W) coarse. */
				ls[k] = (float)(ls[k] + (1 - wk) * c);
			}
	}
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			size_t k = (size_t)y * w + x;
			double c = nl ? upsample(lev_s[0], lw[0], lh[0], x, y) : 0;

			out[k] = (float)(out[k] + (1 - wt[k]) * c);
		}
}

static double median_centre(const unsigned *hist, unsigned n)
{
	unsigned acc = 0;

	for (int c = 0; c < 256; c++) {
		acc += hist[c];
		if (2 * acc >= n)
			return c;
	}
	return 255;
}

/* The spread handed to trk_bg: the cluster's own at full support, growing to 85 grey levels
 * (3 sigma = the whole grey range: never foreground) at min_support and below, linearly in
 * between. A pixel the take rarely showed uncovered is thereby foreground only where it
 * departs from its estimate by more than it would for a well-seen one. */
static float spread_of(double sd, double support, const struct trk_bgtake_config *c)
{
	double t;

	if (support >= c->full_support)
		return (float)sd;
	if (support <= c->min_support)
		return 85.0f;
	t = (c->full_support - support) / (c->full_support - c->min_support);
	return (float)(sd + t * (85.0 - sd));
}

/* The fill step (unless cfg.no_fill): the confident pixels' background (wt = 1) filled across the rest by
 * push-pull is what the scene probably shows there (a studio wall, a floor: smooth where the
 * person stood); each other pixel takes, of its clusters with at least FILL_MIN_SHARE of the
 * frames, the one nearest that fill, and keeps it with its own spread if it is within
 * 2 tolerance of it (the scene was seen there, if only briefly) or holds at least full_support
 * of the frames (the fill is a guess; a textured scene departs from it); a pixel with no such
 * cluster (never uncovered) gets the fill itself with spread FILL_SPREAD, a test weak enough
 * for a smooth guess and still strong against a dark body on a light wall. */
#define FILL_MIN_SHARE 0.15
#define FILL_SPREAD 10.0f
static void refill(const struct trk_bgtake *bt, float *mean, float *spread, const float *wt, float *support)
{
	const struct trk_bgtake_config *c = &bt->cfg;
	unsigned w = c->width, h = c->height, n = (unsigned)bt->kept;
	size_t plane = (size_t)w * h;
	float *scratch = xcalloc(fill_scratch_floats(w, h), sizeof(float));
	float *ref = xcalloc(plane, sizeof(float));
	unsigned hist[256], min_count = (unsigned)ceil(FILL_MIN_SHARE * n);
	uint8_t v[MAX_KEPT];
	int r = (int)floor(c->tolerance);

	if (min_count < 2)
		min_count = 2;
	push_pull(mean, wt, w, h, scratch, ref);
	for (size_t k = 0; k < plane; k++) {
		double best_d = HUGE_VAL, mu, sd;
		int best_c = -1;
		unsigned cnt = 0;

		if (wt[k] > 0)
			continue;
		for (unsigned i = 0; i < n; i++)
			v[i] = bt->planes[i * plane + k];
		memset(hist, 0, sizeof(hist));
		for (unsigned i = 0; i < n; i++)
			hist[v[i]]++;
		/* Windows of 2 tol + 1 levels with enough values: the nearest to the fill. */
		for (int i = 0; i <= r && i < 256; i++)
			cnt += hist[i];
		for (int cc = 0; cc < 256; cc++) {
			if (cnt >= min_count && fabs(cc - ref[k]) < best_d) {
				best_d = fabs(cc - ref[k]);
				best_c = cc;
			}
			if (cc + r + 1 < 256)
				cnt += hist[cc + r + 1];
			if (cc - r >= 0)
				cnt -= hist[cc - r];
		}
		unsigned got = 0;

		if (best_c >= 0) {
			/* The window nearest the fill may hold only the edge of a cluster: shift it
			 * to the cluster's mean (mean shift), a few steps are enough at this width. */
			double centre = best_c;

			for (int it = 0; it < 5; it++) {
				got = cluster(v, n, centre, c->tolerance, &mu, &sd);
				if (!got || fabs(mu - centre) < 0.05)
					break;
				centre = mu;
			}
		}
		/* Taken if it is near the fill, or if the pixel showed it in most frames (then no
		 * cluster is nearer the fill: the scene, which the fill only guessed). */
		if (got && (fabs(mu - ref[k]) <= 2 * c->tolerance || (double)got / n >= c->full_support)) {
			mean[k] = (float)mu;
			spread[k] = (float)sd;
			if (support)
				support[k] = (float)got / n;
		} else {
			mean[k] = ref[k];
			spread[k] = FILL_SPREAD;
			if (support)
				support[k] = 0;
		}
	}
	free(scratch);
	free(ref);
}

/* Exposure (unless cfg.no_gain): a camera's automatic gain moves the whole scene by several grey
 * levels between frames (the taiji clip: a wall from 86 to 101), which splits every pixel's
 * clusters. Each kept frame's gain against the per-pixel median of the kept frames is the
 * median ratio over a grid of pixels (the person covers under half of them), and the frame is
 * divided by it in place. GAIN_BINS steps of 1/512 over [0.25, 2.25), as trk_bg_foreground's. */
#define GAIN_BINS 1024
static void normalise_gain(struct trk_bgtake *bt)
{
	unsigned w = bt->cfg.width, h = bt->cfg.height, n = (unsigned)bt->kept;
	size_t plane = (size_t)w * h;
	unsigned gw = (w + 3) / 4, gh = (h + 3) / 4;
	float *ref = xcalloc((size_t)gw * gh, sizeof(float));
	unsigned hist[GAIN_BINS];

	for (unsigned gy = 0; gy < gh; gy++)
		for (unsigned gx = 0; gx < gw; gx++) {
			size_t k = (size_t)(4 * gy) * w + 4 * gx;
			unsigned vh[256] = { 0 };

			for (unsigned i = 0; i < n; i++)
				vh[bt->planes[i * plane + k]]++;
			ref[(size_t)gy * gw + gx] = (float)median_centre(vh, n);
		}
	for (unsigned i = 0; i < n; i++) {
		uint8_t *p = bt->planes + i * plane;
		unsigned total = 0, acc = 0;
		double g = 1;

		memset(hist, 0, sizeof(hist));
		for (unsigned gy = 0; gy < gh; gy++)
			for (unsigned gx = 0; gx < gw; gx++) {
				float m = ref[(size_t)gy * gw + gx];

				if (m <= 16)
					continue;
				double r = (p[(size_t)(4 * gy) * w + 4 * gx] / m - 0.25) * 512;

				if (r >= 0 && r < GAIN_BINS) {
					hist[(int)r]++;
					total++;
				}
			}
		for (int b = 0; total >= 16 && b < GAIN_BINS; b++) {
			acc += hist[b];
			if (2 * acc >= total) {
				g = 0.25 + (b + 0.5) / 512;
				break;
			}
		}
		if (fabs(g - 1) < 1e-3)
			continue;
		for (size_t k = 0; k < plane; k++) {
			double v = p[k] / g;

			p[k] = (uint8_t)(v > 255 ? 255 : lround(v));
		}
	}
	free(ref);
}

/* cfg.align: a camera that shifts by a few pixels (the taiji clip: up to 3 px at 320x240) puts
 * a scene edge on different pixels in different frames, and no per-pixel cluster holds it.
 * Each kept frame is registered (trk_bgalign: a shift and a gain) to the per-pixel median of
 * the kept frames, in which the person, who moves, is mostly gone and the scene sits at the
 * camera's median position. Registered to the first kept frame instead, the person in it
 * pulled every fit: on the treadmill clip (a fixed camera) by 0.2-0.4 px, which lit its thin
 * wall cable up as foreground. Nothing is known of the person yet, so the robust weights
 * alone keep her out. Each frame is then resampled in place into the median's view. Not into
 * the first frame's: resampling by a fraction of a pixel blurs (bilinear), and on that clip
 * the first 3 frames are another take, 0.25 px off, so all the others were blurred and its
 * wall cable lit up the same way. In the median's view most frames of a camera that seldom
 * moves need no resampling. From the previous kept frame's shift: the camera drifts. */
static int align_frames(struct trk_bgtake *bt)
{
	unsigned w = bt->cfg.width, h = bt->cfg.height, n = (unsigned)bt->kept;
	size_t plane = (size_t)w * h;
	struct trk_bgalign *a = NULL;
	float *ref;
	uint8_t *tmp;
	double d[2] = { 0, 0 };
	int rc;

	bt->shift[0][0] = bt->shift[0][1] = 0;
	if (n < 2)
		return 0; /* a single frame is its own median */
	rc = trk_bgalign_create(&(struct trk_bgalign_config){ .width = w, .height = h }, &a);
	if (rc)
		return rc;
	ref = xcalloc(plane, sizeof(float));
	tmp = xcalloc(plane, 1);
	for (size_t k = 0; k < plane; k++) {
		unsigned hist[256] = { 0 };

		for (unsigned i = 0; i < n; i++)
			hist[bt->planes[i * plane + k]]++;
		ref[k] = (float)median_centre(hist, n);
	}
	rc = trk_bgalign_set_reference(a, ref, NULL, 0);
	for (unsigned i = 0; i < n && !rc; i++) {
		struct frame f = { .width = w, .height = h, .stride = w, .luma = bt->planes + i * plane };
		struct trk_bgalign_result res;

		rc = trk_bgalign_estimate(a, &f, NULL, d, &res);
		bt->shift[i][0] = d[0];
		bt->shift[i][1] = d[1];
	}
	for (unsigned i = 0; i < n && !rc; i++) {
		uint8_t *p = bt->planes + i * plane;

		if (hypot(bt->shift[i][0], bt->shift[i][1]) < TRK_BGALIGN_NEGLIGIBLE_PX)
			continue; /* not blurred by a resampling for less than that */
		trk_bgalign_warp_luma(p, w, w, h, bt->shift[i][0], bt->shift[i][1], tmp);
		memcpy(p, tmp, plane);
	}
	free(ref);
	free(tmp);
	trk_bgalign_destroy(a);
	return rc;
}

int trk_bgtake_shift(const struct trk_bgtake *bt, size_t i, double d[2])
{
	if (!bt->aligned || i >= bt->kept)
		return -ENODATA;
	d[0] = bt->shift[i][0];
	d[1] = bt->shift[i][1];
	return 0;
}

int trk_bgtake_estimate(struct trk_bgtake *bt, struct trk_bg *bg, float *mean, float *spread,
			float *support)
{
	const struct trk_bgtake_config *c = &bt->cfg;
	unsigned w = c->width, h = c->height, n = (unsigned)bt->kept;
	size_t plane = (size_t)w * h;
	uint8_t v[MAX_KEPT];
	unsigned hist[256];
	float *m_out = mean, *s_out = spread, *p_out = support, *wt = NULL;
	int rc;

	if (bg) {
		unsigned bw, bh;

		trk_bg_size(bg, &bw, &bh);
		if (bw != w || bh != h) {
			log_error("background model is %ux%u, the take background %ux%u", bw, bh, w, h);
			return -EINVAL;
		}
	}
	if (!n) {
		log_error("take background: no frame added");
		return -ENODATA;
	}
	/* trk_bg takes whole planes: without caller buffers, ours for the call (not a per-frame
	 * path: once per take). */
	if (!m_out)
		m_out = xcalloc(plane, sizeof(float));
	if (!s_out)
		s_out = xcalloc(plane, sizeof(float));
	if (!c->no_fill)
		wt = xcalloc(plane, sizeof(float));
	if (c->align && !bt->aligned) {
		rc = align_frames(bt);
		if (rc) {
			if (m_out != mean)
				free(m_out);
			if (s_out != spread)
				free(s_out);
			free(wt);
			return rc;
		}
		bt->aligned = 1;
	}
	if (!c->no_gain && !bt->normalised) {
		normalise_gain(bt);
		bt->normalised = 1;
	}
	for (size_t k = 0; k < plane; k++) {
		double centre, mu, sd;
		unsigned cnt;

		for (unsigned i = 0; i < n; i++)
			v[i] = bt->planes[i * plane + k];
		if (c->method != TRK_BGTAKE_RUN) {
			memset(hist, 0, sizeof(hist));
			for (unsigned i = 0; i < n; i++)
				hist[v[i]]++;
		}
		switch (c->method) {
		case TRK_BGTAKE_RUN: centre = run_centre(v, n, c->tolerance); break;
		case TRK_BGTAKE_MEDIAN: centre = median_centre(hist, n); break;
		default: centre = mode_centre(hist, c->tolerance); break;
		}
		cnt = cluster(v, n, centre, c->tolerance, &mu, &sd);
		double share = (double)cnt / n;

		m_out[k] = (float)mu;
		s_out[k] = spread_of(sd, share, c);
		if (p_out)
			p_out[k] = (float)share;
		if (wt)
			wt[k] = share >= c->confident;
	}
	if (wt)
		refill(bt, m_out, s_out, wt, p_out);
	free(wt);
	rc = bg ? trk_bg_set_model(bg, m_out, s_out, bt->kept) : 0;
	if (bg && !rc)
		trk_bg_set_gain(bg, !c->no_gain);
	if (m_out != mean)
		free(m_out);
	if (s_out != spread)
		free(s_out);
	return rc;
}
