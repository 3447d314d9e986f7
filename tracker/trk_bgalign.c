/* SPDX-License-Identifier: MIT */
/* trk_bgalign: registers frames of a take whose camera shifts by a few pixels to a reference
 * image (the take's background, or its frames' median), so that a per-pixel background test
 * compares the same scene point in both.
 *
 * Design. The motion is a translation d and an exposure gain g: f(x + d) = g ref(x). On the
 * taiji clip the affine tracker (trk_affine, exposure divided out first) finds linear parts
 * of at most 0.002 between any frame and the first, under 0.3 px at the corners of a
 * 320x240 frame, while the shifts reach 3 px (docs/tracker.md, tenth part): two parameters
 * are enough, and the camera's automatic gain (up to 12 % on that clip) must be in the model
 * or the robust weights throw the whole scene out. Coarse to fine over Gaussian pyramids
 * (trk_pyramid): the reference's pyramid and gradients are made once (set_reference); each
 * frame builds its own and iterates Gauss-Newton with the reference's gradient (for a pure
 * translation the inverse-compositional update is exact: d <- d - delta), the gain refitted
 * by least squares at each iteration. Pixels whose residual is large (the person, whatever
 * moved) are down-weighted by Tukey's biweight, and the caller's exclusion mask (the previous
 * frame's foreground, dilated) and the reference's own weight (its support: pixels of a take
 * background that were never seen uncovered are a guess) take them out beforehand, so the
 * body does not pull the fit. Every buffer is made at create; estimate does not allocate. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"
#include "tracker/trk_private.h"

struct trk_bgalign {
	struct trk_bgalign_config cfg;
	struct trk_pyramid *ref, *img;
	unsigned n_levels;
	struct trk_image gx[TRK_MAX_LEVELS], gy[TRK_MAX_LEVELS];
	uint8_t *use[TRK_MAX_LEVELS]; /* the reference's weight at each level, 0/1 */
	uint8_t *excl[TRK_MAX_LEVELS];/* this frame's exclusion at each level */
	uint8_t *luma;                /* the reference as luma, for trk_pyramid_build */
	int have_ref;
	/* trk_bgalign_frame: the model in the reference's coordinates, warped into the frame's */
	float *mean, *sd, *wmean, *wsd;
	uint8_t *fg, *dil, *rowtmp;   /* last foreground, it dilated (the next exclusion), scratch */
	size_t frames;
	double d[2];                  /* the last frame's shift */
	int have_model, have_fg;
};

int trk_bgalign_create(const struct trk_bgalign_config *cfg, struct trk_bgalign **out)
{
	struct trk_bgalign *a;
	struct trk_bgalign_config c = *cfg;
	int err;

	*out = NULL;
	if (!(c.robust_k > 0))
		c.robust_k = 20;
	if (!c.max_iterations)
		c.max_iterations = 20;
	if (!(c.max_shift > 0))
		c.max_shift = 16;
	if (!c.width || !c.height || c.width > 16384 || c.height > 16384 || c.width < 16 || c.height < 16) {
		log_error("background alignment: %ux%u frames (16..16384 a side)", c.width, c.height);
		return -EINVAL;
	}
	a = xcalloc(1, sizeof(*a));
	a->cfg = c;
	err = trk_pyramid_create(c.width, c.height, c.levels, &a->ref);
	if (!err)
		err = trk_pyramid_create(c.width, c.height, c.levels, &a->img);
	if (err) {
		trk_bgalign_destroy(a);
		return err; /* logged */
	}
	a->n_levels = trk_pyramid_levels(a->ref);
	for (unsigned l = 0; l < a->n_levels; l++) {
		const struct trk_image *im = trk_pyramid_level(a->ref, l);
		size_t n = (size_t)im->width * im->height;

		trk_image_create(&a->gx[l], im->width, im->height);
		trk_image_create(&a->gy[l], im->width, im->height);
		a->use[l] = xcalloc(n, 1);
		a->excl[l] = xcalloc(n, 1);
	}
	size_t n = (size_t)c.width * c.height;

	a->luma = xcalloc(n, 1);
	a->mean = xcalloc(n, sizeof(float));
	a->sd = xcalloc(n, sizeof(float));
	a->wmean = xcalloc(n, sizeof(float));
	a->wsd = xcalloc(n, sizeof(float));
	a->fg = xcalloc(n, 1);
	a->dil = xcalloc(n, 1);
	a->rowtmp = xcalloc(n, 1);
	if (!c.exclude_px)
		a->cfg.exclude_px = c.width / 80 > 2 ? c.width / 80 : 2;
	*out = a;
	return 0;
}

void trk_bgalign_destroy(struct trk_bgalign *a)
{
	if (!a)
		return;
	for (unsigned l = 0; l < a->n_levels; l++) {
		trk_image_destroy(&a->gx[l]);
		trk_image_destroy(&a->gy[l]);
		free(a->use[l]);
		free(a->excl[l]);
	}
	trk_pyramid_destroy(a->ref);
	trk_pyramid_destroy(a->img);
	free(a->luma);
	free(a->mean);
	free(a->sd);
	free(a->wmean);
	free(a->wsd);
	free(a->fg);
	free(a->dil);
	free(a->rowtmp);
	free(a);
}

/* Level l+1 of a 0/1 map: 1 where any of the 2x2 pixels below is 1 (any = 1) or where all of
 * them are (any = 0), so an exclusion grows and a weight shrinks, never the other way. */
static void half_map(const uint8_t *src, unsigned sw, unsigned sh, uint8_t *dst, unsigned dw, unsigned dh, int any)
{
	for (unsigned y = 0; y < dh; y++)
		for (unsigned x = 0; x < dw; x++) {
			unsigned x1 = 2 * x + 1 < sw ? 2 * x + 1 : 2 * x, y1 = 2 * y + 1 < sh ? 2 * y + 1 : 2 * y;
			uint8_t a = src[(size_t)2 * y * sw + 2 * x], b = src[(size_t)2 * y * sw + x1];
			uint8_t c = src[(size_t)y1 * sw + 2 * x], d = src[(size_t)y1 * sw + x1];

			dst[(size_t)y * dw + x] = any ? (a | b | c | d) : (a & b & c & d);
		}
}

int trk_bgalign_set_reference(struct trk_bgalign *a, const float *ref, const float *weight, double min_weight)
{
	unsigned w = a->cfg.width, h = a->cfg.height;
	size_t n = (size_t)w * h, used = 0;

	for (size_t k = 0; k < n; k++) {
		float v = ref[k];

		a->luma[k] = (uint8_t)(v <= 0 ? 0 : v >= 255 ? 255 : lrintf(v));
		a->use[0][k] = !weight || weight[k] >= min_weight;
		used += a->use[0][k];
	}
	a->have_ref = 0;
	if (used < n / 16) {
		log_error("background alignment: %zu of %zu reference pixels usable", used, n);
		return -ENODATA;
	}
	trk_pyramid_build(a->ref, a->luma, w, 1);
	for (unsigned l = 0; l < a->n_levels; l++) {
		const struct trk_image *im = trk_pyramid_level(a->ref, l);

		trk_gradient(im, &a->gx[l], &a->gy[l]);
		if (l) {
			const struct trk_image *up = trk_pyramid_level(a->ref, l - 1);

			half_map(a->use[l - 1], up->width, up->height, a->use[l], im->width, im->height, 0);
		}
	}
	a->have_ref = 1;
	return 0;
}

struct sums {
	double hxx, hxy, hyy, bx, by; /* normal equations of the shift */
	double fr, rr;                /* for the gain: sum w f ref, sum w ref^2 */
	double sq, wsum;              /* squared residuals, weights */
	size_t pixels;
};

/* One iteration's sums at level l for the shift (dx, dy) and gain g (level pixels). */
TRK_HOT static void level_sums(const struct trk_bgalign *a, unsigned l, double dx, double dy, double g, float k,
			       struct sums *s)
{
	const struct trk_image *r = trk_pyramid_level(a->ref, l), *f = trk_pyramid_level(a->img, l);
	const struct trk_image *gxi = &a->gx[l], *gyi = &a->gy[l];
	unsigned w = r->width, h = r->height;
	long ix = (long)floor(dx), iy = (long)floor(dy);
	float fx = (float)(dx - ix), fy = (float)(dy - iy), ig = (float)(1 / g), ik2 = 1.0f / (k * k);
	float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
	/* x + ix and x + ix + 1 inside the frame: x in [x0, x1) */
	long x0 = ix < 0 ? -ix : 0, x1 = (long)w - 1 - ix;
	long y0 = iy < 0 ? -iy : 0, y1 = (long)h - 1 - iy;

	memset(s, 0, sizeof(*s));
	if (x1 > (long)w)
		x1 = w;
	if (y1 > (long)h)
		y1 = h;
	for (long y = y0; y < y1; y++) {
		const float *restrict rr = r->data + (size_t)y * r->stride;
		const float *restrict a0 = f->data + (size_t)(y + iy) * f->stride + ix;
		const float *restrict a1 = a0 + f->stride;
		const float *restrict gx = gxi->data + (size_t)y * gxi->stride;
		const float *restrict gy = gyi->data + (size_t)y * gyi->stride;
		const uint8_t *restrict use = a->use[l] + (size_t)y * w, *restrict ex = a->excl[l] + (size_t)y * w;
		float hxx = 0, hxy = 0, hyy = 0, bx = 0, by = 0, fr = 0, r2 = 0, sq = 0, ws = 0, cnt = 0;

		for (long x = x0; x < x1; x++) {
			float v = w00 * a0[x] + w10 * a0[x + 1] + w01 * a1[x] + w11 * a1[x + 1];
			float e = v * ig - rr[x], u = 1.0f - e * e * ik2;
			float wt = u > 0 && use[x] && !ex[x] ? u * u : 0.0f;

			hxx += wt * gx[x] * gx[x];
			hxy += wt * gx[x] * gy[x];
			hyy += wt * gy[x] * gy[x];
			bx += wt * gx[x] * e;
			by += wt * gy[x] * e;
			fr += wt * v * rr[x];
			r2 += wt * rr[x] * rr[x];
			sq += wt > 0 ? e * e : 0.0f;
			ws += wt;
			cnt += wt > 0;
		}
		s->hxx += hxx;
		s->hxy += hxy;
		s->hyy += hyy;
		s->bx += bx;
		s->by += by;
		s->fr += fr;
		s->rr += r2;
		s->sq += sq;
		s->wsum += ws;
		s->pixels += (size_t)cnt;
	}
}

int trk_bgalign_estimate(struct trk_bgalign *a, const struct frame *f, const uint8_t *exclude, double d[2],
			 struct trk_bgalign_result *res)
{
	unsigned w = a->cfg.width, h = a->cfg.height;
	double dx, dy, g = 1, top;
	float k = (float)a->cfg.robust_k;
	size_t usable = 0;

	memset(res, 0, sizeof(*res));
	res->gain = 1;
	res->dx = d[0];
	res->dy = d[1];
	res->status = TRK_DEGENERATE;
	if (f->width != w || f->height != h || f->stride < f->width) {
		log_error("background alignment: frame is %ux%u, made for %ux%u", f->width, f->height, w, h);
		return -EINVAL;
	}
	if (!a->have_ref) {
		log_error("background alignment: no reference");
		return -ENODATA;
	}
	for (size_t p = 0; p < (size_t)w * h; p++) {
		a->excl[0][p] = exclude && exclude[p];
		usable += a->use[0][p] && !a->excl[0][p];
	}
	for (unsigned l = 1; l < a->n_levels; l++) {
		const struct trk_image *up = trk_pyramid_level(a->ref, l - 1), *im = trk_pyramid_level(a->ref, l);

		half_map(a->excl[l - 1], up->width, up->height, a->excl[l], im->width, im->height, 1);
	}
	trk_pyramid_build(a->img, f->luma, f->stride, 1);
	top = (double)(1u << (a->n_levels - 1));
	dx = d[0] / top;
	dy = d[1] / top;
	for (int l = (int)a->n_levels - 1; l >= 0; l--) {
		double tol = l == 0 ? 0.02 : 0.05, lscale = (double)(1u << l);

		res->status = TRK_MAX_ITERATIONS;
		for (unsigned it = 0; it < a->cfg.max_iterations; it++) {
			struct sums s;
			double det, ddx, ddy;

			level_sums(a, (unsigned)l, dx, dy, g, k, &s);
			res->iterations++;
			det = s.hxx * s.hyy - s.hxy * s.hxy;
			if (s.pixels < 16 || !(s.rr > 0) || !(det > 1e-9 * (s.hxx + s.hyy) * (s.hxx + s.hyy))) {
				res->status = TRK_DEGENERATE;
				return 0;
			}
			ddx = (s.hyy * s.bx - s.hxy * s.by) / det;
			ddy = (s.hxx * s.by - s.hxy * s.bx) / det;
			dx -= ddx;
			dy -= ddy;
			g = s.fr / s.rr;
			res->rms_residual = sqrt(s.sq / (double)s.pixels);
			res->pixels = s.pixels;
			if (!isfinite(dx) || !isfinite(dy) || !(g > 0.25 && g < 4) ||
			    hypot(dx, dy) * lscale > a->cfg.max_shift) {
				res->status = TRK_OUT_OF_VIEW;
				return 0;
			}
			if (hypot(ddx, ddy) < tol) {
				res->status = TRK_CONVERGED;
				break;
			}
		}
		if (l > 0) {
			dx *= 2;
			dy *= 2;
		}
	}
	/* Under a quarter of the usable pixels kept by the weights: it fitted something else. */
	if (res->pixels * 4 < usable) {
		res->status = TRK_OUT_OF_VIEW;
		return 0;
	}
	d[0] = res->dx = dx;
	d[1] = res->dy = dy;
	res->gain = g;
	return 0;
}

/* One bilinear sample of a w x h float plane at (x, y), clamped to the outer pixel centres. */
static float sample(const float *p, unsigned w, unsigned h, double x, double y)
{
	x = x < 0 ? 0 : x > w - 1 ? w - 1 : x;
	y = y < 0 ? 0 : y > h - 1 ? h - 1 : y;
	unsigned x0 = (unsigned)x, y0 = (unsigned)y;
	unsigned x1 = x0 + 1 < w ? x0 + 1 : x0, y1 = y0 + 1 < h ? y0 + 1 : y0;
	float ax = (float)(x - x0), ay = (float)(y - y0);
	const float *r0 = p + (size_t)y0 * w, *r1 = p + (size_t)y1 * w;

	return (r0[x0] * (1 - ax) + r0[x1] * ax) * (1 - ay) + (r1[x0] * (1 - ax) + r1[x1] * ax) * ay;
}

void trk_bgalign_warp_model(const float *mean, const float *sd, unsigned w, unsigned h, double dx, double dy,
			    float *out_mean, float *out_sd)
{
	/* A translation: every pixel has the same bilinear weights; only the rows and columns
	 * whose 2x2 source leaves the image need the clamped sample. */
	long ix = (long)floor(-dx), iy = (long)floor(-dy);
	float fx = (float)(-dx - ix), fy = (float)(-dy - iy);
	float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
	long x0 = -ix > 0 ? -ix : 0, x1 = (long)w - 1 - ix, y0 = -iy > 0 ? -iy : 0, y1 = (long)h - 1 - iy;

	x1 = x1 < (long)w ? x1 : (long)w;
	y1 = y1 < (long)h ? y1 : (long)h;
	for (unsigned y = 0; y < h; y++) {
		float *om = out_mean + (size_t)y * w, *os = out_sd + (size_t)y * w;
		int row_in = (long)y >= y0 && (long)y < y1;

		for (unsigned x = 0; x < w; x++) {
			if (row_in && (long)x >= x0 && (long)x < x1) {
				size_t k = (size_t)((long)y + iy) * w + (size_t)((long)x + ix);

				om[x] = w00 * mean[k] + w10 * mean[k + 1] + w01 * mean[k + w] + w11 * mean[k + w + 1];
				os[x] = w00 * sd[k] + w10 * sd[k + 1] + w01 * sd[k + w] + w11 * sd[k + w + 1];
				continue;
			}
			double sx = x - dx, sy = y - dy;
			/* The scene the reference never showed (the strip the camera moved into): a
			 * spread of 85 is never foreground (3 sigma = the grey range). */
			int out = sx < -0.5 || sy < -0.5 || sx > w - 0.5 || sy > h - 0.5;

			om[x] = sample(mean, w, h, sx, sy);
			os[x] = out ? 85.0f : sample(sd, w, h, sx, sy);
		}
	}
}

void trk_bgalign_warp_luma(const uint8_t *src, size_t stride, unsigned w, unsigned h, double dx, double dy,
			   uint8_t *dst)
{
	long ix = (long)floor(dx), iy = (long)floor(dy);
	double fx = dx - ix, fy = dy - iy;

	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			long xa = (long)x + ix, ya = (long)y + iy, xb = xa + 1, yb = ya + 1;

			xa = xa < 0 ? 0 : xa >= (long)w ? (long)w - 1 : xa;
			xb = xb < 0 ? 0 : xb >= (long)w ? (long)w - 1 : xb;
			ya = ya < 0 ? 0 : ya >= (long)h ? (long)h - 1 : ya;
			yb = yb < 0 ? 0 : yb >= (long)h ? (long)h - 1 : yb;
			double v = (src[(size_t)ya * stride + xa] * (1 - fx) + src[(size_t)ya * stride + xb] * fx) * (1 - fy) +
				   (src[(size_t)yb * stride + xa] * (1 - fx) + src[(size_t)yb * stride + xb] * fx) * fy;

			dst[(size_t)y * w + x] = (uint8_t)lround(v > 255 ? 255 : v);
		}
}

int trk_bgalign_set_model(struct trk_bgalign *a, const float *mean, const float *sd, const float *support,
			  size_t frames)
{
	size_t n = (size_t)a->cfg.width * a->cfg.height;
	int rc;

	a->have_model = 0;
	if (!frames) {
		log_error("background alignment: a model from no frame");
		return -EINVAL;
	}
	/* Only the pixels the take showed uncovered in at least half its frames: the rest of a
	 * take background is a guess (the fill) or the person. */
	rc = trk_bgalign_set_reference(a, mean, support, 0.5);
	if (rc)
		return rc;
	memcpy(a->mean, mean, n * sizeof(float));
	memcpy(a->sd, sd, n * sizeof(float));
	a->frames = frames;
	a->have_model = 1;
	trk_bgalign_reset(a);
	return 0;
}

void trk_bgalign_reset(struct trk_bgalign *a)
{
	a->d[0] = a->d[1] = 0;
	a->have_fg = 0;
}

/* dst = src dilated by a (2r + 1) square: a sliding count along the rows, then the columns. */
static void dilate(const uint8_t *src, uint8_t *tmp, uint8_t *dst, unsigned w, unsigned h, unsigned r)
{
	for (unsigned y = 0; y < h; y++) {
		const uint8_t *s = src + (size_t)y * w;
		uint8_t *t = tmp + (size_t)y * w;
		unsigned cnt = 0;

		for (unsigned x = 0; x < r && x < w; x++)
			cnt += s[x] != 0;
		for (unsigned x = 0; x < w; x++) {
			if (x + r < w)
				cnt += s[x + r] != 0;
			if (x > r)
				cnt -= s[x - r - 1] != 0;
			t[x] = cnt > 0;
		}
	}
	for (unsigned x = 0; x < w; x++) {
		unsigned cnt = 0;

		for (unsigned y = 0; y < r && y < h; y++)
			cnt += tmp[(size_t)y * w + x];
		for (unsigned y = 0; y < h; y++) {
			if (y + r < h)
				cnt += tmp[(size_t)(y + r) * w + x];
			if (y > r)
				cnt -= tmp[(size_t)(y - r - 1) * w + x];
			dst[(size_t)y * w + x] = cnt > 0;
		}
	}
}

int trk_bgalign_frame(struct trk_bgalign *a, const struct frame *f, double threshold, struct trk_bg *bg,
		      struct trk_bgalign_result *res)
{
	unsigned w = a->cfg.width, h = a->cfg.height, bw, bh;
	int rc, nfg;

	memset(res, 0, sizeof(*res));
	if (!a->have_model) {
		log_error("background alignment: no model");
		return -ENODATA;
	}
	trk_bg_size(bg, &bw, &bh);
	if (bw != w || bh != h) {
		log_error("background alignment: background model is %ux%u, made for %ux%u", bw, bh, w, h);
		return -EINVAL;
	}
	/* From the last frame's shift, without the last frame's foreground (grown by exclude_px:
	 * the body moves between frames). The first frame has none: it is fitted with the robust
	 * weights alone, then again without the foreground that fit gives (the person pulled the
	 * first fit of the treadmill excerpt by 0.5 px). */
	for (int pass = a->have_fg ? 1 : 0; pass < 2; pass++) {
		rc = trk_bgalign_estimate(a, f, a->have_fg ? a->dil : NULL, a->d, res);
		if (rc)
			return rc;
		res->dx = a->d[0]; /* a failed fit keeps the last frame's shift */
		res->dy = a->d[1];
		/* Under NEGLIGIBLE_PX the model is used as it is: resampling by a fraction of a
		 * pixel blurs it (bilinear), and on a camera that did not move that costs more
		 * than the shift (the treadmill clip's thin wall cable lit up as foreground). */
		if (hypot(a->d[0], a->d[1]) < TRK_BGALIGN_NEGLIGIBLE_PX) {
			rc = trk_bg_set_model(bg, a->mean, a->sd, a->frames);
		} else {
			trk_bgalign_warp_model(a->mean, a->sd, w, h, a->d[0], a->d[1], a->wmean, a->wsd);
			rc = trk_bg_set_model(bg, a->wmean, a->wsd, a->frames);
		}
		if (rc)
			return rc;
		nfg = trk_bg_foreground(bg, f, threshold > 0 ? threshold : 10, a->fg);
		if (nfg < 0)
			return nfg;
		dilate(a->fg, a->rowtmp, a->dil, w, h, a->cfg.exclude_px);
		a->have_fg = 1;
	}
	return 0;
}

const uint8_t *trk_bgalign_foreground(const struct trk_bgalign *a)
{
	return a->have_fg ? a->fg : NULL;
}
