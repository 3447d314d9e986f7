/* SPDX-License-Identifier: MIT */
/* trk_affine: the 6-parameter gradient tracker of thesis eq 2.3-2.8, coarse to fine.
 *
 * Design. Eq 2.8 solves B phi = z with B_i = [x Ix, y Ix, Ix, x Iy, y Iy, Iy] (eq 2.5). The
 * thesis iterates: warp I(t+1) by the current estimate, solve again, combine. Here the
 * gradients are those of frame t (inverse compositional, Baker & Matthews 2004): each
 * iteration solves for the update that would carry the template onto the warped frame, and
 * the estimate is composed with its inverse. The fixed point is the one of the thesis'
 * iteration, but B^T B depends only on frame t, so it is formed once per template and an
 * iteration costs one bilinear warp plus 5 multiply-adds per pixel.
 *
 * B^T B needs 21 sums of x^a y^b P with P one of Ix Ix, Ix Iy, Iy Iy and a + b <= 2. Within a
 * row y is constant, so each row accumulates the 9 sums of x^a P (a = 0..2) in float, and
 * rows are combined in double with y^b. B^T z works the same way with 4 row sums. x and y
 * are measured from the centre of the region's bounding box, which keeps B^T B well
 * conditioned. Pixels whose warped position leaves frame t+1 must drop out of both sides:
 * a row maps to a segment, so its inside part is one span found by clipping, and the moments
 * of the pixels outside it are subtracted from B^T B for that iteration.
 *
 * Gauss-Newton can overshoot where the scene is not affine: an update that raises the cost
 * is undone and solved again with Levenberg-Marquardt damping. An optional robust mode
 * (Tukey weights, re-formed every iteration) stops occluders and non-rigid parts pulling.
 *
 * The support map zeroes the gradients outside the region (so those pixels contribute
 * nothing) and is kept as a 0/1 weight for the residual. Level l+1 of the map samples
 * level l at even pixels, like the image pyramid. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"
#include "tracker/trk_private.h"

/* At coarse levels the estimate only has to be good enough to start the next level. */
#define COARSE_STEP_LEVEL_PX 0.05
/* Warped positions closer than this to the border of frame t+1 count as outside. */
#define INSIDE_EPS 1e-6

struct level_data {
	struct trk_image gx, gy;  /* template gradients, zero outside the support map */
	struct trk_image weight;  /* support map as 0/1 */
	float *xc;                /* x - cx for every column */
	unsigned *row_count;      /* support pixels per row */
	unsigned bx0, by0, bx1, by1; /* bounding box of the support (inclusive) */
	double cx, cy;            /* its centre */
	size_t count;             /* support pixels */
	double mom[3][3][3];      /* [a][b][P]: sum of x^a y^b P over the support */
};

struct trk_affine {
	struct trk_affine_config cfg;
	struct trk_pyramid *tpl, *img;
	unsigned n_levels;
	struct level_data lv[TRK_MAX_LEVELS];
	float *row;               /* one warped row */
	int have_template;
};

const char *trk_status_name(enum trk_status status)
{
	switch (status) {
	case TRK_CONVERGED: return "converged";
	case TRK_MAX_ITERATIONS: return "max-iterations";
	case TRK_DEGENERATE: return "degenerate";
	case TRK_OUT_OF_VIEW: return "out-of-view";
	}
	return "unknown";
}

int trk_affine_create(const struct trk_affine_config *cfg, struct trk_affine **out)
{
	struct trk_affine *t = xcalloc(1, sizeof(*t));
	int err;

	*out = NULL;
	t->cfg = *cfg;
	if (t->cfg.max_iterations == 0)
		t->cfg.max_iterations = 30;
	if (!(t->cfg.min_step_px > 0))
		t->cfg.min_step_px = 0.001;
	err = trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &t->tpl);
	if (err == 0)
		err = trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &t->img);
	if (err < 0) {
		trk_affine_destroy(t);
		return err; /* logged by trk_pyramid_create */
	}
	t->n_levels = trk_pyramid_levels(t->tpl);
	for (unsigned l = 0; l < t->n_levels; l++) {
		const struct trk_image *im = trk_pyramid_level(t->tpl, l);
		struct level_data *d = &t->lv[l];

		trk_image_create(&d->gx, im->width, im->height);
		trk_image_create(&d->gy, im->width, im->height);
		trk_image_create(&d->weight, im->width, im->height);
		d->xc = trk_alloc_aligned(im->stride * sizeof(float));
		d->row_count = xcalloc(im->height, sizeof(*d->row_count));
	}
	t->row = trk_alloc_aligned((cfg->width + 16) * sizeof(float));
	*out = t;
	return 0;
}

void trk_affine_destroy(struct trk_affine *t)
{
	if (!t)
		return;
	for (unsigned l = 0; l < t->n_levels; l++) {
		trk_image_destroy(&t->lv[l].gx);
		trk_image_destroy(&t->lv[l].gy);
		trk_image_destroy(&t->lv[l].weight);
		free(t->lv[l].xc);
		free(t->lv[l].row_count);
	}
	trk_pyramid_destroy(t->tpl);
	trk_pyramid_destroy(t->img);
	free(t->row);
	free(t);
}

static int check_frame(const struct trk_affine *t, const struct frame *f, const char *what)
{
	if (!f || !f->luma || f->width != t->cfg.width || f->height != t->cfg.height ||
	    f->stride < f->width) {
		log_error("affine: %s is %ux%u, the tracker was made for %ux%u", what, f ? f->width : 0,
			  f ? f->height : 0, t->cfg.width, t->cfg.height);
		return -EINVAL;
	}
	return 0;
}

/* The support map of level l: the caller's mask at level 0, then every other pixel. */
/* Adds one row's sums sum[a][P] = sum over the row of x^a P, times y^b (yb), into the
 * moments mom[a][b][P] with a + b <= 2. */
static inline void fold_row_moments(const float sum[3][3], const double yb[3], double mom[3][3][3])
{
	for (int a = 0; a < 3; a++)
		for (int b = 0; a + b < 3; b++)
			for (int p = 0; p < 3; p++)
				mom[a][b][p] += yb[b] * sum[a][p];
}

static void build_weight(struct trk_affine *t, unsigned l, const uint8_t *mask, size_t mask_stride)
{
	struct trk_image *w = &t->lv[l].weight;

	for (unsigned y = 0; y < w->height; y++) {
		float *restrict d = w->data + y * w->stride;

		if (l > 0) {
			const struct trk_image *up = &t->lv[l - 1].weight;
			const float *restrict s = up->data + 2 * y * up->stride;

			for (unsigned x = 0; x < w->width; x++)
				d[x] = s[2 * x];
		} else if (mask) {
			const uint8_t *restrict s = mask + y * mask_stride;

			for (unsigned x = 0; x < w->width; x++)
				d[x] = s[x] ? 1.0f : 0.0f;
		} else {
			for (unsigned x = 0; x < w->width; x++)
				d[x] = 1.0f;
		}
	}
}

/* Adds sign * the moments x^a y^b P of row y, columns [xa, xb), to mom. */
TRK_HOT static void add_row_moments(const struct level_data *d, unsigned y, unsigned xa, unsigned xb,
			    double sign, double mom[3][3][3])
{
	const float *restrict gx = d->gx.data + y * d->gx.stride;
	const float *restrict gy = d->gy.data + y * d->gy.stride;
	const float *restrict xc = d->xc;
	float s00 = 0, s01 = 0, s02 = 0, s10 = 0, s11 = 0, s12 = 0, s20 = 0, s21 = 0, s22 = 0;
	double yc = y - d->cy, yb[3] = { sign, sign * yc, sign * yc * yc };

	for (unsigned x = xa; x < xb; x++) {
		float pxx = gx[x] * gx[x], pxy = gx[x] * gy[x], pyy = gy[x] * gy[x];
		float x1 = xc[x], x2 = xc[x] * xc[x];

		s00 += pxx;
		s01 += pxy;
		s02 += pyy;
		s10 += x1 * pxx;
		s11 += x1 * pxy;
		s12 += x1 * pyy;
		s20 += x2 * pxx;
		s21 += x2 * pxy;
		s22 += x2 * pyy;
	}
	const float sum[3][3] = { { s00, s01, s02 }, { s10, s11, s12 }, { s20, s21, s22 } };

	fold_row_moments(sum, yb, mom);
}

/* Masked gradients, bounding box, centre, per-row counts and the moments of B^T B. */
static void prepare_level(struct trk_affine *t, unsigned l)
{
	struct level_data *d = &t->lv[l];
	const struct trk_image *im = trk_pyramid_level(t->tpl, l);
	unsigned w = im->width, h = im->height;

	trk_gradient(im, &d->gx, &d->gy);
	d->count = 0;
	d->bx0 = w;
	d->by0 = h;
	d->bx1 = d->by1 = 0;
	for (unsigned y = 0; y < h; y++) {
		const float *wt = d->weight.data + y * d->weight.stride;
		float *restrict gx = d->gx.data + y * d->gx.stride;
		float *restrict gy = d->gy.data + y * d->gy.stride;
		unsigned n = 0;

		for (unsigned x = 0; x < w; x++) {
			gx[x] *= wt[x];
			gy[x] *= wt[x];
			if (wt[x] != 0) {
				n++;
				d->bx0 = x < d->bx0 ? x : d->bx0;
				d->bx1 = x > d->bx1 ? x : d->bx1;
			}
		}
		d->row_count[y] = n;
		if (n) {
			d->by0 = y < d->by0 ? y : d->by0;
			d->by1 = y;
		}
		d->count += n;
	}
	memset(d->mom, 0, sizeof(d->mom));
	if (d->count == 0)
		return;
	d->cx = 0.5 * (d->bx0 + d->bx1);
	d->cy = 0.5 * (d->by0 + d->by1);
	for (unsigned x = 0; x < w; x++)
		d->xc[x] = (float)(x - d->cx);
	for (unsigned y = d->by0; y <= d->by1; y++)
		if (d->row_count[y])
			add_row_moments(d, y, d->bx0, d->bx1 + 1, 1.0, d->mom);
}

int trk_affine_set_template(struct trk_affine *t, const struct frame *f0, const uint8_t *mask,
			    size_t mask_stride)
{
	int err = check_frame(t, f0, "frame t");

	if (err < 0)
		return err;
	t->have_template = 0;
	trk_pyramid_build(t->tpl, f0->luma, f0->stride, !t->cfg.no_smoothing);
	for (unsigned l = 0; l < t->n_levels; l++) {
		build_weight(t, l, mask, mask_stride);
		prepare_level(t, l);
	}
	if (t->lv[0].count == 0)
		return -ENODATA;
	t->have_template = 1;
	return 0;
}

/* Column k of B is (gradient g_k) * (factor f_k): g = Ix for k < 3, Iy after; f = x, y, 1. */
static const int col_g[6] = { 0, 0, 0, 1, 1, 1 };
static const int col_a[6] = { 1, 0, 0, 1, 0, 0 }; /* power of x */
static const int col_b[6] = { 0, 1, 0, 0, 1, 0 }; /* power of y */

static void assemble_normal(const double mom[3][3][3], double h[6][6])
{
	for (int i = 0; i < 6; i++)
		for (int j = 0; j < 6; j++) {
			int p = col_g[i] + col_g[j]; /* 0: IxIx, 1: IxIy, 2: IyIy */

			h[i][j] = mom[col_a[i] + col_a[j]][col_b[i] + col_b[j]][p];
		}
}

/* Solves h x = r by Cholesky with Jacobi scaling. Returns 0, or -1 if h is not (numerically)
 * positive definite: too little structure to fix every parameter. */
static int solve6(double h[6][6], const double r[6], double x[6])
{
	double s[6], l[6][6] = { { 0 } }, y[6];

	for (int i = 0; i < 6; i++) {
		if (!(h[i][i] > 0))
			return -1;
		s[i] = 1 / sqrt(h[i][i]);
	}
	for (int i = 0; i < 6; i++)
		for (int j = 0; j <= i; j++) {
			double v = h[i][j] * s[i] * s[j];

			for (int k = 0; k < j; k++)
				v -= l[i][k] * l[j][k];
			if (i == j) {
				if (!(v > 1e-9))
					return -1;
				l[i][i] = sqrt(v);
			} else {
				l[i][j] = v / l[j][j];
			}
		}
	for (int i = 0; i < 6; i++) {
		double v = r[i] * s[i];

		for (int k = 0; k < i; k++)
			v -= l[i][k] * y[k];
		y[i] = v / l[i][i];
	}
	for (int i = 5; i >= 0; i--) {
		double v = y[i];

		for (int k = i + 1; k < 6; k++)
			v -= l[k][i] * x[k];
		x[i] = v / l[i][i];
	}
	for (int i = 0; i < 6; i++)
		x[i] *= s[i];
	return 0;
}

/* 2x3 affine maps as [a b c; d e f]. */
static void map_compose(const double p[6], const double q[6], double out[6]) /* p after q */
{
	double r[6] = {
		p[0] * q[0] + p[1] * q[3], p[0] * q[1] + p[1] * q[4], p[0] * q[2] + p[1] * q[5] + p[2],
		p[3] * q[0] + p[4] * q[3], p[3] * q[1] + p[4] * q[4], p[3] * q[2] + p[4] * q[5] + p[5],
	};
	memcpy(out, r, sizeof(r));
}

static int map_invert(const double p[6], double out[6])
{
	double det = p[0] * p[4] - p[1] * p[3];

	if (!(fabs(det) > 1e-12))
		return -1;
	double r[6] = { p[4] / det, -p[1] / det, 0, -p[3] / det, p[0] / det, 0 };

	r[2] = -(r[0] * p[2] + r[1] * p[5]);
	r[5] = -(r[3] * p[2] + r[4] * p[5]);
	memcpy(out, r, sizeof(r));
	return 0;
}

static double max_corner_move(const double a[6], const double b[6], double x0, double y0, double x1,
			      double y1)
{
	double xs[2] = { x0, x1 }, ys[2] = { y0, y1 }, worst = 0;

	for (int i = 0; i < 2; i++)
		for (int j = 0; j < 2; j++) {
			double x = xs[i], y = ys[j];
			double dx = (a[0] - b[0]) * x + (a[1] - b[1]) * y + (a[2] - b[2]);
			double dy = (a[3] - b[3]) * x + (a[4] - b[4]) * y + (a[5] - b[5]);
			double dist = sqrt(dx * dx + dy * dy);

			worst = dist > worst ? dist : worst;
		}
	return worst;
}

void trk_affine_phi_to_map(const double phi[6], struct trk_affine_map *map)
{
	double m[6] = { 1 + phi[0], phi[1], phi[4], phi[2], 1 + phi[3], phi[5] };

	memcpy(map->m, m, sizeof(m));
}

double trk_affine_corner_distance(const double phi_a[6], const double phi_b[6], double x0, double y0,
				  double x1, double y1)
{
	struct trk_affine_map a, b;

	trk_affine_phi_to_map(phi_a, &a);
	trk_affine_phi_to_map(phi_b, &b);
	return max_corner_move(a.m, b.m, x0, y0, x1, y1);
}

struct iter_sums {
	double rhs[6];
	double mom_out[3][3][3]; /* minus the moments of the support pixels outside frame t+1 */
	double sq;               /* sum of squared residuals */
	double cost;             /* sum of the robust cost (Tukey), or of squares / 2 */
	size_t inside;           /* support pixels inside frame t+1 */
	double mom_w[3][3][3];   /* robust mode: the weighted moments of the pixels inside */
};

/* Adds a span's float sums to the iteration's (its row at yc from the centre): B^T z of eq
 * 2.8 from the sums of Ix z, x Ix z, Iy z and x Iy z, the squared residuals, the cost and the
 * pixels inside. */
static inline void add_span_sums(struct iter_sums *acc, double yc, float s0, float s1, float s2, float s3,
				 float sq, double cost, float cnt)
{
	acc->rhs[0] += s1;
	acc->rhs[1] += yc * s0;
	acc->rhs[2] += s0;
	acc->rhs[3] += s3;
	acc->rhs[4] += yc * s2;
	acc->rhs[5] += s2;
	acc->sq += sq;
	acc->cost += cost;
	acc->inside += (size_t)cnt;
}

/* Robust mode (Tukey's biweight, cut-off k gray levels): row y, columns [xa, xb), all
 * inside. Its IRLS weight (1 - (z/k)^2)^2, zero beyond k, scales each pixel's row of B on both
 * sides of eq 2.8, so B^T B is summed here, per iteration, instead of once per template. The
 * cost, for the step control, is k^2/6 (1 - (1 - (z/k)^2)^3), and k^2/6 beyond k. */
TRK_HOT static void add_row_span_robust(const struct level_data *d, unsigned y, unsigned xa,
					unsigned xb, const float *restrict warped,
					const float *restrict tpl, float k, struct iter_sums *acc)
{
	const float *restrict gx = d->gx.data + y * d->gx.stride + xa;
	const float *restrict gy = d->gy.data + y * d->gy.stride + xa;
	const float *restrict wt = d->weight.data + y * d->weight.stride + xa;
	const float *restrict xc = d->xc + xa;
	const float *restrict t = tpl + xa;
	float s0 = 0, s1 = 0, s2 = 0, s3 = 0, sq = 0, cost = 0, cnt = 0;
	float m00 = 0, m01 = 0, m02 = 0, m10 = 0, m11 = 0, m12 = 0, m20 = 0, m21 = 0, m22 = 0;
	unsigned n = xb - xa;
	double yc = y - d->cy, yb[3] = { 1, yc, yc * yc };
	float k2 = k * k, ik2 = 1.0f / k2;

	for (unsigned i = 0; i < n; i++) {
		float z = (warped[i] - t[i]) * wt[i], z2 = z * z, u = 1.0f - z2 * ik2;
		float w = u > 0 ? u * u : 0.0f;
		float wz = w * z, wgx = w * gx[i], wgy = w * gy[i], x1 = xc[i], x2 = x1 * x1;
		float pxx = wgx * gx[i], pxy = wgx * gy[i], pyy = wgy * gy[i];

		s0 += gx[i] * wz;
		s1 += x1 * gx[i] * wz;
		s2 += gy[i] * wz;
		s3 += x1 * gy[i] * wz;
		sq += z * z;
		cost += u > 0 ? k2 * (1.0f - u * u * u) * (1.0f / 6) : k2 * (1.0f / 6);
		cnt += wt[i];
		m00 += pxx;
		m01 += pxy;
		m02 += pyy;
		m10 += x1 * pxx;
		m11 += x1 * pxy;
		m12 += x1 * pyy;
		m20 += x2 * pxx;
		m21 += x2 * pxy;
		m22 += x2 * pyy;
	}
	const float sum[3][3] = { { m00, m01, m02 }, { m10, m11, m12 }, { m20, m21, m22 } };

	fold_row_moments(sum, yb, acc->mom_w);
	add_span_sums(acc, yc, s0, s1, s2, s3, sq, cost, cnt);
}

/* Adds the contributions of row y, columns [xa, xb), whose warped pixels (warped[0] is
 * column xa) all fall inside frame t+1. */
TRK_HOT static void add_row_span(const struct level_data *d, unsigned y, unsigned xa, unsigned xb,
			 const float *restrict warped, const float *restrict tpl, struct iter_sums *acc)
{
	const float *restrict gx = d->gx.data + y * d->gx.stride + xa;
	const float *restrict gy = d->gy.data + y * d->gy.stride + xa;
	const float *restrict wt = d->weight.data + y * d->weight.stride + xa;
	const float *restrict xc = d->xc + xa;
	const float *restrict t = tpl + xa;
	float s0 = 0, s1 = 0, s2 = 0, s3 = 0, sq = 0, cnt = 0;
	unsigned n = xb - xa;
	double yc = y - d->cy;

	for (unsigned i = 0; i < n; i++) {
		/* z = I(W(x), t+1) - I(x, t) = -It: what the template must move to match. */
		float z = (warped[i] - t[i]) * wt[i];

		s0 += gx[i] * z;
		s1 += xc[i] * gx[i] * z;
		s2 += gy[i] * z;
		s3 += xc[i] * gy[i] * z;
		sq += z * z;
		cnt += wt[i];
	}
	add_span_sums(acc, yc, s0, s1, s2, s3, sq, 0.5 * sq, cnt);
}

/* The samples i = 0..n-1 of s + i ds that lie in [lo, hi]: *i0 <= i < *i1 (maybe empty). */
static void clip_axis(double s, double ds, double lo, double hi, long n, long *i0, long *i1)
{
	if (ds == 0) {
		if (!(s >= lo && s <= hi))
			*i1 = *i0;
		return;
	}
	double a = (lo - s) / ds, b = (hi - s) / ds;

	if (a > b) {
		double tmp = a;

		a = b;
		b = tmp;
	}
	/* Clamp before converting: far-off coordinates must not overflow a long. */
	a = a < -1 ? -1 : a > (double)n + 1 ? (double)n + 1 : a;
	b = b < -1 ? -1 : b > (double)n + 1 ? (double)n + 1 : b;
	long first = (long)ceil(a), last = (long)floor(b) + 1;

	*i0 = first > *i0 ? first : *i0;
	*i0 = *i0 > n ? n : *i0; /* the whole row past the border: an empty span at its end */
	*i1 = last < *i1 ? last : *i1;
	if (*i1 < *i0)
		*i1 = *i0;
}

/* One level: iterate warp, solve, compose until the update is below tol (level pixels).
 * m is the 2x3 map at this level, updated in place. Returns the status at this level. */
static enum trk_status track_level(struct trk_affine *t, unsigned l, double m[6], double tol,
				   struct trk_affine_result *res)
{
	const struct level_data *d = &t->lv[l];
	const struct trk_image *tpl = trk_pyramid_level(t->tpl, l);
	const struct trk_image *img = trk_pyramid_level(t->img, l);
	unsigned n = d->bx1 - d->bx0 + 1;
	enum trk_status status = TRK_MAX_ITERATIONS;
	double scale = (double)(1u << l);

	if (d->count < 6)
		return TRK_DEGENERATE;
	double best[6], best_cost = INFINITY, best_h[6][6], best_rhs[6], lambda = 0;
	int robust = t->cfg.robust_k > 0;
	float k = (float)t->cfg.robust_k;

	memcpy(best, m, sizeof(best));
	for (unsigned it = 0; it < t->cfg.max_iterations; it++) {
		struct iter_sums acc;
		double h[6][6], mom[3][3][3], dp[6], dm[6], inv[6];

		memset(&acc, 0, sizeof(acc));
		for (unsigned y = d->by0; y <= d->by1; y++) {
			const float *trow = tpl->data + y * tpl->stride;
			double sx = m[0] * d->bx0 + m[1] * y + m[2];
			double sy = m[3] * d->bx0 + m[4] * y + m[5];
			long i0 = 0, i1 = n;

			if (d->row_count[y] == 0)
				continue;
			/* The row maps to a segment; the part inside frame t+1 (by a hair, so the
			 * warp's own test agrees) is one span. Outside it, pixels drop out of
			 * B^T B: their moments are subtracted for this iteration. */
			clip_axis(sx, m[0], INSIDE_EPS, img->width - 1 - INSIDE_EPS, n, &i0, &i1);
			clip_axis(sy, m[3], INSIDE_EPS, img->height - 1 - INSIDE_EPS, n, &i0, &i1);
			if (i0 > 0 && !robust)
				add_row_moments(d, y, d->bx0, d->bx0 + (unsigned)i0, -1.0, acc.mom_out);
			if (i1 < (long)n && !robust)
				add_row_moments(d, y, d->bx0 + (unsigned)i1, d->bx1 + 1, -1.0, acc.mom_out);
			if (i1 <= i0)
				continue;
			trk_warp_row(img, sx + i0 * m[0], sy + i0 * m[3], m[0], m[3], (unsigned)(i1 - i0),
				     t->row, 0.0f);
			if (robust)
				add_row_span_robust(d, y, d->bx0 + (unsigned)i0, d->bx0 + (unsigned)i1,
						    t->row, trow, k, &acc);
			else
				add_row_span(d, y, d->bx0 + (unsigned)i0, d->bx0 + (unsigned)i1, t->row,
					     trow, &acc);
		}
		res->iterations++;
		if (l == 0)
			res->finest_iterations++;
		res->pixels = acc.inside;
		res->rms_residual = acc.inside ? sqrt(acc.sq / acc.inside) : 0;
		if (acc.inside * 4 < d->count)
			return TRK_OUT_OF_VIEW;
		/* Gauss-Newton can overshoot where the scene is not affine (a dancer before a
		 * plain wall). Levenberg-Marquardt: if the cost grew, go back to the best map
		 * and solve again from its normal equations with more damping; after a success,
		 * damp less. The slack keeps the float rounding of the cost (near the optimum it
		 * changes less than that) from looking like an overshoot. */
		double cost = acc.inside ? acc.cost / acc.inside : INFINITY, prev[6], step;
		int worse = cost > best_cost * (1 + 1e-4);

		memcpy(prev, m, sizeof(prev));
		if (worse) {
			lambda = lambda > 0 ? 10 * lambda : 1e-3;
			memcpy(m, best, sizeof(best));
		} else {
			if (cost < best_cost)
				best_cost = cost;
			memcpy(best, m, sizeof(best));
			for (int a = 0; a < 3; a++)
				for (int b = 0; b < 3; b++)
					for (int p = 0; p < 3; p++)
						mom[a][b][p] = robust ? acc.mom_w[a][b][p]
								      : d->mom[a][b][p] + acc.mom_out[a][b][p];
			assemble_normal(mom, best_h);
			memcpy(best_rhs, acc.rhs, sizeof(best_rhs));
			lambda = lambda > 1e-6 ? 0.1 * lambda : 0;
		}
		memcpy(h, best_h, sizeof(h));
		for (int i = 0; i < 6; i++)
			h[i][i] *= 1 + lambda;
		if (solve6(h, best_rhs, dp) < 0)
			return TRK_DEGENERATE;
		/* dp is about centred coordinates: x -> x + A (x - c) + d, as a map of pixels. */
		dm[0] = 1 + dp[0];
		dm[1] = dp[1];
		dm[2] = dp[2] - dp[0] * d->cx - dp[1] * d->cy;
		dm[3] = dp[3];
		dm[4] = 1 + dp[4];
		dm[5] = dp[5] - dp[3] * d->cx - dp[4] * d->cy;
		if (map_invert(dm, inv) < 0)
			return TRK_DEGENERATE;
		map_compose(m, inv, m);
		step = max_corner_move(m, prev, d->bx0, d->by0, d->bx1, d->by1);
		res->last_step_px = step * scale;
		if (!isfinite(step))
			return TRK_DEGENERATE;
		/* Converged when the update moves little. The step is measured from the best map,
		 * so a tiny step after growing damping means no nearby map does better: at this
		 * level's noise floor, that is the minimum. */
		step = max_corner_move(m, best, d->bx0, d->by0, d->bx1, d->by1);
		if (step < tol) {
			status = TRK_CONVERGED;
			break;
		}
	}
	return status;
}

int trk_affine_track(struct trk_affine *t, const struct frame *f1, double phi[6],
		     struct trk_affine_result *res)
{
	int err = check_frame(t, f1, "frame t+1");
	struct trk_affine_map map;
	double *m = map.m;

	memset(res, 0, sizeof(*res));
	res->status = TRK_DEGENERATE;
	if (err < 0)
		return err;
	if (!t->have_template)
		return -ENODATA;
	trk_pyramid_build(t->img, f1->luma, f1->stride, !t->cfg.no_smoothing);
	trk_affine_phi_to_map(phi, &map);
	double top = (double)(1u << (t->n_levels - 1));

	m[2] /= top;
	m[5] /= top;
	int l = (int)t->n_levels - 1;

	for (;; l--) {
		double tol = l == 0 ? t->cfg.min_step_px : COARSE_STEP_LEVEL_PX;

		res->status = track_level(t, (unsigned)l, m, tol, res);
		/* A coarse level can be degenerate (the region shrank to a few pixels) while the
		 * finer ones are not; leaving the view is final. */
		if (res->status == TRK_OUT_OF_VIEW || l == 0)
			break;
		m[2] *= 2;
		m[5] *= 2;
	}
	m[2] *= (double)(1u << l); /* back to full resolution if it stopped early */
	m[5] *= (double)(1u << l);
	phi[0] = m[0] - 1;
	phi[1] = m[1];
	phi[2] = m[3];
	phi[3] = m[4] - 1;
	phi[4] = m[2];
	phi[5] = m[5];
	return 0;
}

int trk_affine_pair(struct trk_affine *t, const struct frame *f0, const struct frame *f1,
		    const uint8_t *mask, size_t mask_stride, double phi[6], struct trk_affine_result *res)
{
	int err = trk_affine_set_template(t, f0, mask, mask_stride);

	if (err < 0) {
		memset(res, 0, sizeof(*res));
		res->status = TRK_DEGENERATE;
		return err;
	}
	return trk_affine_track(t, f1, phi, res);
}
