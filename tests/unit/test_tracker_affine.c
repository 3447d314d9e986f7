/* SPDX-License-Identifier: MIT */
/* trk_affine: known affine warps of real video frames recovered to 0.01 px; statuses and bad input.
 *
 * Frame t is a real frame of the treadmill clip (read through capture/); frame t+1 is the same
 * frame moved by a known affine map, resampled with bicubic interpolation (independent of the
 * tracker's bilinear warp) and rounded to 8 bits like a camera image. The error measure is
 * the mean distance, over the four corners of the tracked region, between where the true and
 * the recovered maps put them. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"
#include "tests/check.h"

#define CLIP "video/treadmill_teenage-hooligan_320x240_gray_first12.y4m"

struct image8 {
	uint8_t *px;
	unsigned w, h;
};

static struct frame as_frame(const struct image8 *im)
{
	struct frame f = { .luma = im->px, .width = im->w, .height = im->h, .stride = im->w };
	return f;
}

/* Frame n of the clip, or SKIP if the shared data is not there. */
static struct image8 load_frame(unsigned n)
{
	const char *path = test_data_path(CLIP);
	char uri[4096];
	struct cap_config cfg = { .uri = uri };
	struct cap_source *src;
	const struct frame *f = NULL;
	FILE *probe = fopen(path, "rb");

	if (!probe)
		SKIP("no %s", path);
	fclose(probe);
	snprintf(uri, sizeof(uri), "file:%s", path);
	CHECK(cap_open(&cfg, &src) == 0);
	for (unsigned i = 0; i <= n; i++) {
		if (f)
			cap_release(src, f);
		CHECK(cap_next(src, -1, &f) == 0);
	}
	struct image8 im = { malloc(f->width * f->height), f->width, f->height };
	for (unsigned y = 0; y < f->height; y++)
		memcpy(im.px + y * im.w, f->luma + y * f->stride, im.w);
	cap_release(src, f);
	cap_close(src);
	return im;
}

/* Keys' cubic convolution kernel (a = -0.5). */
static double cubic(double t)
{
	t = fabs(t);
	if (t < 1)
		return (1.5 * t - 2.5) * t * t + 1;
	if (t < 2)
		return ((-0.5 * t + 2.5) * t - 4) * t + 2;
	return 0;
}

static double sample_bicubic(const struct image8 *im, double x, double y)
{
	int ix = (int)floor(x), iy = (int)floor(y);
	double v = 0;

	for (int j = -1; j <= 2; j++)
		for (int i = -1; i <= 2; i++) {
			int sx = ix + i, sy = iy + j;

			sx = sx < 0 ? 0 : sx >= (int)im->w ? (int)im->w - 1 : sx;
			sy = sy < 0 ? 0 : sy >= (int)im->h ? (int)im->h - 1 : sy;
			v += im->px[sy * im->w + sx] * cubic(x - (ix + i)) * cubic(y - (iy + j));
		}
	return v;
}

/* out(y) = in(W^-1(y)): the scene of `in` moved by W, so in(x) = out(W(x)) (eq 2.1). */
static struct image8 warp_true(const struct image8 *in, const double phi[6])
{
	struct image8 out = { malloc(in->w * in->h), in->w, in->h };
	double a = 1 + phi[0], b = phi[1], c = phi[2], d = 1 + phi[3], det = a * d - b * c;

	for (unsigned y = 0; y < in->h; y++)
		for (unsigned x = 0; x < in->w; x++) {
			double u = x - phi[4], v = y - phi[5];
			double sx = (d * u - b * v) / det, sy = (-c * u + a * v) / det;
			double s = sample_bicubic(in, sx, sy);

			out.px[y * in->w + x] = (uint8_t)(s < 0 ? 0 : s > 255 ? 255 : lround(s));
		}
	return out;
}

static double mean_corner_error(const double a[6], const double b[6], double x0, double y0,
				double x1, double y1)
{
	double xs[2] = { x0, x1 }, ys[2] = { y0, y1 }, sum = 0;

	for (int i = 0; i < 2; i++)
		for (int j = 0; j < 2; j++) {
			double x = xs[i], y = ys[j];
			double dx = (a[0] - b[0]) * x + (a[1] - b[1]) * y + (a[4] - b[4]);
			double dy = (a[2] - b[2]) * x + (a[3] - b[3]) * y + (a[5] - b[5]);

			sum += sqrt(dx * dx + dy * dy);
		}
	return sum / 4;
}

/* Warps, tracks from identity, and returns the mean corner error over the region. */
static double recover(struct trk_affine *trk, const struct image8 *f0, const double truth[6],
		      const uint8_t *mask, const double box[4], struct trk_affine_result *res)
{
	struct image8 f1 = warp_true(f0, truth);
	struct frame a = as_frame(f0), b = as_frame(&f1);
	double phi[6] = { 0 };

	CHECK(trk_affine_pair(trk, &a, &b, mask, f0->w, phi, res) == 0);
	free(f1.px);
	double err = mean_corner_error(phi, truth, box[0], box[1], box[2], box[3]);
	fprintf(stderr, "truth %+.4f %+.4f %+.4f %+.4f %+.3f %+.3f: %s after %u iterations (%u at level 0), "
		"corner error %.5f px, rms It %.2f\n", truth[0], truth[1], truth[2], truth[3], truth[4],
		truth[5], trk_status_name(res->status), res->iterations, res->finest_iterations, err,
		res->rms_residual);
	return err;
}

static void test_known_warps(const struct image8 *f0)
{
	struct trk_affine_config cfg = { .width = f0->w, .height = f0->h };
	struct trk_affine *trk;
	struct trk_affine_result res;
	double box[4] = { 0, 0, f0->w - 1.0, f0->h - 1.0 };
	double rot = 2.0 * M_PI / 180, sc = 1.015;
	const double cases[][6] = {
		{ 0, 0, 0, 0, 0.37, -0.21 },                          /* sub-pixel shift */
		{ 0, 0, 0, 0, 4.6, -3.3 },                            /* a few pixels: needs the pyramid */
		{ sc * cos(rot) - 1, -sc * sin(rot), sc * sin(rot), sc * cos(rot) - 1, 2.5, -4.0 }, /* similarity */
		{ 0.012, 0.018, -0.009, -0.011, -1.7, 2.2 },          /* general affine with shear */
		{ 0, 0, 0, 0, 11.0, 7.5 },                            /* large: 13 px, 1.7 px at the top level */
	};

	/* Least squares, then the robust fit, which must not cost accuracy on clean pairs. */
	for (int robust = 0; robust < 2; robust++) {
		cfg.robust_k = robust ? 20 : 0;
		CHECK(trk_affine_create(&cfg, &trk) == 0);
		for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
			double err = recover(trk, f0, cases[i], NULL, box, &res);

			CHECK(res.status == TRK_CONVERGED);
			/* The goal in issue 5: 0.01 px on real frames. */
			CHECK(err < 0.01);
		}
		trk_affine_destroy(trk);
	}
}

/* A support map: only a box is tracked, and outside it frame t+1 is replaced by noise that
 * would pull a whole-frame fit elsewhere. */
static void test_mask(const struct image8 *f0)
{
	unsigned w = f0->w, h = f0->h, bx0 = 60, by0 = 40, bx1 = 260, by1 = 200;
	uint8_t *mask = calloc(w, h);
	struct trk_affine_config cfg = { .width = w, .height = h };
	struct trk_affine *trk;
	struct trk_affine_result res;
	const double truth[6] = { 0.01, -0.006, 0.004, -0.008, 2.3, -1.4 };
	struct image8 f1 = warp_true(f0, truth);
	unsigned long long rng = 12345;

	for (unsigned y = by0; y <= by1; y++)
		memset(mask + y * w + bx0, 1, bx1 - bx0 + 1);
	/* Outside where the box lands in frame t+1 (plus a margin), noise. */
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++)
			if (x + 8 < bx0 || x > bx1 + 8 || y + 8 < by0 || y > by1 + 8) {
				rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
				f1.px[y * w + x] = (uint8_t)(rng >> 56);
			}
	struct frame a = as_frame(f0), b = as_frame(&f1);
	double phi[6] = { 0 };

	CHECK(trk_affine_create(&cfg, &trk) == 0);
	CHECK(trk_affine_pair(trk, &a, &b, mask, w, phi, &res) == 0);
	double err = mean_corner_error(phi, truth, bx0, by0, bx1, by1);
	fprintf(stderr, "masked: %s, %u iterations, corner error %.5f px over the box\n",
		trk_status_name(res.status), res.iterations, err);
	CHECK(res.status == TRK_CONVERGED);
	CHECK(err < 0.01);
	CHECK(res.pixels == (size_t)(bx1 - bx0 + 1) * (by1 - by0 + 1));

	/* Without the mask the noise must hurt: the test above is only worth something if so. */
	double phi2[6] = { 0 };
	CHECK(trk_affine_pair(trk, &a, &b, NULL, 0, phi2, &res) == 0);
	double err2 = mean_corner_error(phi2, truth, bx0, by0, bx1, by1);
	fprintf(stderr, "unmasked on the same pair: corner error %.5f px\n", err2);
	CHECK(err2 > 10 * err);

	/* An empty support map is an error, not a silent identity. */
	memset(mask, 0, w * h);
	CHECK(trk_affine_set_template(trk, &a, mask, w) == -ENODATA);
	CHECK(trk_affine_track(trk, &b, phi, &res) == -ENODATA);
	trk_affine_destroy(trk);
	free(mask);
	free(f1.px);
}

/* An occluder in frame t+1 that no mask describes (a quarter of the frame, like a hand in
 * front of the tracked region): least squares is pulled off, robust
 * (Tukey) weights keep the fit on the rest. */
static void test_robust(const struct image8 *f0)
{
	unsigned w = f0->w, h = f0->h;
	const double truth[6] = { 0.008, 0.012, -0.01, 0.005, 3.1, -2.4 };
	struct image8 f1 = warp_true(f0, truth);
	struct trk_affine_config cfg = { .width = w, .height = h };
	struct trk_affine *ls, *rob;
	struct trk_affine_result res;
	/* The occluder has texture that fights the true motion: the negative of the scene. */
	for (unsigned y = h / 4; y < h / 4 + h / 2; y++)
		for (unsigned x = w / 3; x < w / 3 + w / 2; x++)
			f1.px[y * w + x] = (uint8_t)(255 - f1.px[y * w + x]);
	struct frame a = as_frame(f0), b = as_frame(&f1);
	double phi_ls[6] = { 0 }, phi_rob[6] = { 0 };

	CHECK(trk_affine_create(&cfg, &ls) == 0);
	cfg.robust_k = 20;
	CHECK(trk_affine_create(&cfg, &rob) == 0);
	CHECK(trk_affine_pair(ls, &a, &b, NULL, 0, phi_ls, &res) == 0);
	double err_ls = mean_corner_error(phi_ls, truth, 0, 0, w - 1, h - 1);
	CHECK(trk_affine_pair(rob, &a, &b, NULL, 0, phi_rob, &res) == 0);
	double err_rob = mean_corner_error(phi_rob, truth, 0, 0, w - 1, h - 1);
	fprintf(stderr, "occluded: least squares %.4f px, robust %.4f px (%s, %u iterations)\n", err_ls,
		err_rob, trk_status_name(res.status), res.iterations);
	CHECK(res.status == TRK_CONVERGED);
	/* The goal for clean pairs, with a quarter of the frame occluded. */
	CHECK(err_rob < 0.01);
	CHECK(err_ls > 5 * err_rob);
	trk_affine_destroy(ls);
	trk_affine_destroy(rob);
	free(f1.px);
}

static void test_statuses(const struct image8 *f0)
{
	unsigned w = f0->w, h = f0->h;
	struct trk_affine_config cfg = { .width = w, .height = h };
	struct trk_affine *trk;
	struct trk_affine_result res;
	struct frame a = as_frame(f0);
	double phi[6] = { 0 };

	CHECK(trk_affine_create(&cfg, &trk) == 0);

	/* The same frame twice: identity, converged at once. */
	CHECK(trk_affine_pair(trk, &a, &a, NULL, 0, phi, &res) == 0);
	CHECK(res.status == TRK_CONVERGED);
	CHECK(trk_affine_corner_distance(phi, (double[6]){ 0 }, 0, 0, w - 1, h - 1) < 1e-6);
	CHECK(res.rms_residual == 0);

	/* A flat frame carries no motion: degenerate, reported. */
	struct image8 flat = { malloc(w * h), w, h };
	memset(flat.px, 90, w * h);
	struct frame fl = as_frame(&flat);
	memset(phi, 0, sizeof(phi));
	CHECK(trk_affine_pair(trk, &fl, &fl, NULL, 0, phi, &res) == 0);
	CHECK(res.status == TRK_DEGENERATE);

	/* A start two frame widths away: nothing overlaps. */
	double far[6] = { 0, 0, 0, 0, 2.0 * w, 0 };
	CHECK(trk_affine_pair(trk, &a, &a, NULL, 0, far, &res) == 0);
	CHECK(res.status == TRK_OUT_OF_VIEW);
	trk_affine_destroy(trk);

	/* One iteration per level cannot settle a 4 px move: the status says so, and phi is
	 * still the (partial) estimate, closer than the start. */
	const double truth[6] = { 0, 0, 0, 0, 4.0, 1.0 };
	struct image8 f1 = warp_true(f0, truth);
	struct frame b = as_frame(&f1);
	cfg.max_iterations = 1;
	CHECK(trk_affine_create(&cfg, &trk) == 0);
	memset(phi, 0, sizeof(phi));
	CHECK(trk_affine_pair(trk, &a, &b, NULL, 0, phi, &res) == 0);
	CHECK(res.status == TRK_MAX_ITERATIONS);
	struct trk_pyramid *pyr;
	CHECK(trk_pyramid_create(w, h, 0, &pyr) == 0);
	CHECK(res.iterations == trk_pyramid_levels(pyr)); /* one per level */
	trk_pyramid_destroy(pyr);
	CHECK(mean_corner_error(phi, truth, 0, 0, w - 1, h - 1) < 1.0);

	/* Wrong sizes are errors. */
	struct frame small = a;
	small.width = w / 2;
	CHECK(trk_affine_pair(trk, &small, &b, NULL, 0, phi, &res) == -EINVAL);
	CHECK(trk_affine_track(trk, &small, phi, &res) == -EINVAL);
	trk_affine_destroy(trk);

	struct trk_affine_config bad = { .width = 0, .height = h };
	CHECK(trk_affine_create(&bad, &trk) == -EINVAL);
	free(flat.px);
	free(f1.px);
}

/* Real consecutive frames have no truth, but tracking t -> t+1 and t+1 -> t must give
 * inverse maps (up to what an affine model cannot explain). */
static void test_forward_backward(const struct image8 *f0, const struct image8 *f1)
{
	struct trk_affine_config cfg = { .width = f0->w, .height = f0->h };
	struct trk_affine *trk;
	struct trk_affine_result res;
	struct frame a = as_frame(f0), b = as_frame(f1);
	double fwd[6] = { 0 }, bwd[6] = { 0 };

	CHECK(trk_affine_create(&cfg, &trk) == 0);
	CHECK(trk_affine_pair(trk, &a, &b, NULL, 0, fwd, &res) == 0);
	CHECK(res.status == TRK_CONVERGED);
	CHECK(trk_affine_pair(trk, &b, &a, NULL, 0, bwd, &res) == 0);
	CHECK(res.status == TRK_CONVERGED);
	/* Compose: W_bwd(W_fwd(x)) should be x. */
	struct trk_affine_map mf, mb;
	trk_affine_phi_to_map(fwd, &mf);
	trk_affine_phi_to_map(bwd, &mb);
	double worst = 0;
	for (int c = 0; c < 4; c++) {
		double x = (c & 1) ? f0->w - 1.0 : 0, y = (c & 2) ? f0->h - 1.0 : 0;
		double x1 = mf.m[0] * x + mf.m[1] * y + mf.m[2], y1 = mf.m[3] * x + mf.m[4] * y + mf.m[5];
		double x2 = mb.m[0] * x1 + mb.m[1] * y1 + mb.m[2], y2 = mb.m[3] * x1 + mb.m[4] * y1 + mb.m[5];
		double d = hypot(x2 - x, y2 - y);

		worst = d > worst ? d : worst;
	}
	fprintf(stderr, "real pair: forward-backward corner mismatch %.4f px (fwd shift %.3f, %.3f)\n",
		worst, fwd[4], fwd[5]);
	/* Loose: the dancer moves non-affinely in front of a plain wall, so the two
	 * least-squares fits need not be exact inverses; a wrong fit is pixels off. */
	CHECK(worst < 1.0);
	trk_affine_destroy(trk);
}

int main(void)
{
	struct image8 f0 = load_frame(3), f1 = load_frame(4);

	test_known_warps(&f0);
	test_mask(&f0);
	test_robust(&f0);
	test_statuses(&f0);
	test_forward_backward(&f0, &f1);
	free(f0.px);
	free(f1.px);
	return 0;
}
