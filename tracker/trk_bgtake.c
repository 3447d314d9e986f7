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
 *   still for a while is also still, but never as long as the wall behind her), MEDIAN the
 *   median with a cluster around it;
 * - the pixel's mean is the cluster's mean, its support the share of kept frames in the
 *   cluster (its confidence), its spread the cluster's standard deviation.
 *
 * A pixel the person covers in most frames has no cluster of its scene, only of her clothes
 * (often several): its support is low. The spread handed to trk_bg then grows as the support
 * falls (see spread_of), so that trk_bg_foreground's test there (|I - mean| > threshold +
 * 3 sigma) becomes weak instead of wrong: such a pixel is foreground only if it departs from
 * what it showed by a lot. */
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

int trk_bgtake_estimate(const struct trk_bgtake *bt, struct trk_bg *bg, float *mean, float *spread,
			float *support)
{
	const struct trk_bgtake_config *c = &bt->cfg;
	unsigned w = c->width, h = c->height, n = (unsigned)bt->kept;
	size_t plane = (size_t)w * h;
	uint8_t v[MAX_KEPT];
	unsigned hist[256];
	float *m_out = mean, *s_out = spread, *p_out = support;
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
	}
	rc = bg ? trk_bg_set_model(bg, m_out, s_out, bt->kept) : 0;
	if (m_out != mean)
		free(m_out);
	if (s_out != spread)
		free(s_out);
	return rc;
}
