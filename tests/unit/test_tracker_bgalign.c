/* SPDX-License-Identifier: MIT */
/* test_tracker_bgalign: frames of a real scene (frame 0 of the treadmill clip) shifted by known
 * sub-pixel amounts, with an exposure gain and a textured blob that moves across them: the
 * shift and gain are recovered (trk_bgalign_estimate), the foreground against the background
 * moved onto each frame (trk_bgalign_frame) is the blob and hardly anything else, where the
 * unmoved background lights up the scene's edges, and the take's background estimated from
 * the frames registered first (trk_bgtake_config.align) is the scene (in the view of the
 * frames' median), where without it it is blurred. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"
#include "tests/check.h"

#define K 24   /* frames */
#define R 24   /* the blob's radius, px */

static unsigned W, H;
static uint8_t *scene;

static unsigned rnd(unsigned *s)
{
	*s = *s * 1103515245u + 12345u;
	return (*s >> 16) & 0x7fff;
}

/* Frame k's shift (px: the scene's point x is at x + d in the frame), up to 2.6 px, never a
 * whole number of pixels, and its gain. */
static void shift_of(unsigned k, double d[2], double *g)
{
	d[0] = k ? 2.5 * sin(0.7 * k) + 0.13 : 0;
	d[1] = k ? -2.0 * cos(0.45 * k) + 2.0 + 0.31 * (k % 3) - 0.6 : 0;
	*g = 1 + 0.06 * sin(0.3 * k);
}

static double scene_at(double x, double y)
{
	x = x < 0 ? 0 : x > W - 1 ? W - 1 : x;
	y = y < 0 ? 0 : y > H - 1 ? H - 1 : y;
	unsigned x0 = (unsigned)x, y0 = (unsigned)y, x1 = x0 + 1 < W ? x0 + 1 : x0, y1 = y0 + 1 < H ? y0 + 1 : y0;
	double ax = x - x0, ay = y - y0;

	return (scene[y0 * W + x0] * (1 - ax) + scene[y0 * W + x1] * ax) * (1 - ay) +
	       (scene[y1 * W + x0] * (1 - ax) + scene[y1 * W + x1] * ax) * ay;
}

/* The blob's centre in frame k: across the middle of the frame, and down a little. */
static void blob_at(unsigned k, double *cx, double *cy)
{
	*cx = 60 + (W - 120.0) * k / (K - 1);
	*cy = H / 2.0 + 20 * sin(0.5 * k);
}

/* Frame k: the scene at shift d, times the gain, noise in [-2, 2], and the blob (its own
 * texture, moving with it) where it is; truth gets the blob's pixels. */
static void make_frame(unsigned k, uint8_t *img, uint8_t *truth, unsigned *seed)
{
	double d[2], g, cx, cy;

	shift_of(k, d, &g);
	blob_at(k, &cx, &cy);
	for (unsigned y = 0; y < H; y++)
		for (unsigned x = 0; x < W; x++) {
			double v = g * scene_at(x - d[0], y - d[1]) + (double)(rnd(seed) % 5) - 2;
			double bx = x - cx, by = y - cy;
			int in = bx * bx + by * by <= R * R;

			if (in) {
				/* a texture fixed to the blob: a hash of its own coordinates */
				unsigned h = (unsigned)(lround(bx) + 64) * 2654435761u ^ (unsigned)(lround(by) + 64) * 40503u;

				v = 30 + (h >> 7) % 190;
			}
			img[y * W + x] = (uint8_t)(v < 0 ? 0 : v > 255 ? 255 : lround(v));
			if (truth)
				truth[y * W + x] = (uint8_t)in;
		}
}

static int load_scene(void)
{
	const char *path = test_data_path("video/treadmill_teenage-hooligan_320x240_gray_first12.y4m");
	char uri[4096];
	struct cap_source *src;
	const struct frame *f;
	FILE *probe = fopen(path, "rb");

	if (!probe)
		return -1;
	fclose(probe);
	snprintf(uri, sizeof(uri), "file:%s", path);
	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	CHECK(cap_next(src, -1, &f) == 0);
	W = f->width;
	H = f->height;
	scene = malloc((size_t)W * H);
	for (unsigned y = 0; y < H; y++)
		memcpy(scene + y * W, f->luma + y * f->stride, W);
	cap_release(src, f);
	cap_close(src);
	return 0;
}

/* Foreground pixels outside the blob grown by 2 px (the closing reaches 1 px out). */
static size_t stray(const uint8_t *mask, unsigned k)
{
	double cx, cy;
	size_t n = 0;

	blob_at(k, &cx, &cy);
	for (unsigned y = 0; y < H; y++)
		for (unsigned x = 0; x < W; x++) {
			double bx = x - cx, by = y - cy;

			n += mask[y * W + x] && bx * bx + by * by > (R + 2) * (R + 2);
		}
	return n;
}

static size_t found(const uint8_t *mask, const uint8_t *truth)
{
	size_t n = 0;

	for (size_t p = 0; p < (size_t)W * H; p++)
		n += mask[p] && truth[p];
	return n;
}

int main(void)
{
	if (load_scene())
		SKIP("no treadmill clip in the shared data");

	size_t n = (size_t)W * H;
	uint8_t *img = malloc(n), *truth = malloc(n), *excl = calloc(n, 1), *mask = malloc(n);
	float *ref = malloc(n * sizeof(float)), *sd = malloc(n * sizeof(float)), *one = malloc(n * sizeof(float));
	struct trk_bgalign *a;
	struct trk_bg *bg, *bg0;
	unsigned seed = 7;
	double worst = 0, worst_g = 0;

	for (size_t p = 0; p < n; p++) {
		ref[p] = scene[p];
		sd[p] = 1;
		one[p] = 1;
	}
	CHECK(trk_bgalign_create(&(struct trk_bgalign_config){ .width = W, .height = H }, &a) == 0);

	/* Errors: no reference, a wrong size, a reference with too few usable pixels. */
	{
		struct frame f = { .width = W, .height = H, .stride = W, .luma = scene };
		struct frame g = { .width = W / 2, .height = H, .stride = W, .luma = scene };
		struct trk_bgalign_result res;
		struct trk_bgalign *tiny;
		double d[2] = { 0, 0 };

		CHECK(trk_bgalign_estimate(a, &f, NULL, d, &res) == -ENODATA);
		CHECK(trk_bgalign_set_reference(a, ref, sd, 2.0) == -ENODATA); /* no weight reaches 2 */
		CHECK(trk_bgalign_set_reference(a, ref, NULL, 0) == 0);
		CHECK(trk_bgalign_estimate(a, &g, NULL, d, &res) == -EINVAL);
		CHECK(trk_bgalign_create(&(struct trk_bgalign_config){ .width = 8, .height = 8 }, &tiny) == -EINVAL);
		/* A frame with nothing to fit (flat): no shift can be told, and the guess is kept. */
		memset(img, 120, n);
		f.luma = img;
		d[0] = 1.25;
		d[1] = -0.5;
		CHECK(trk_bgalign_estimate(a, &f, NULL, d, &res) == 0);
		CHECK(res.status != TRK_CONVERGED && res.status != TRK_MAX_ITERATIONS);
		CHECK(d[0] == 1.25 && d[1] == -0.5);
	}

	/* The shift and the gain, with the robust weights alone and with the blob excluded. */
	for (int use_excl = 0; use_excl < 2; use_excl++) {
		double d[2] = { 0, 0 };

		worst = worst_g = 0;
		for (unsigned k = 0; k < K; k++) {
			struct frame f = { .width = W, .height = H, .stride = W, .luma = img };
			struct trk_bgalign_result res;
			double t[2], g, cx, cy;

			make_frame(k, img, truth, &seed);
			shift_of(k, t, &g);
			blob_at(k, &cx, &cy);
			for (unsigned y = 0; y < H; y++)
				for (unsigned x = 0; x < W; x++) {
					double bx = x - cx, by = y - cy;

					excl[y * W + x] = bx * bx + by * by <= (R + 4) * (R + 4);
				}
			CHECK(trk_bgalign_estimate(a, &f, use_excl ? excl : NULL, d, &res) == 0);
			CHECK(res.status == TRK_CONVERGED || res.status == TRK_MAX_ITERATIONS);
			worst = fmax(worst, fmax(fabs(d[0] - t[0]), fabs(d[1] - t[1])));
			worst_g = fmax(worst_g, fabs(res.gain - g));
		}
		printf("shift: %s, worst error %.3f px, gain %.4f\n", use_excl ? "blob excluded" : "robust only",
		       worst, worst_g);
		/* The frames are the scene resampled bilinearly, with noise: measured 0.004-0.005
		 * px. 0.05 px is what the foreground test can live with: at a 100-level edge
		 * (a step over one pixel) it moves the value by 5 grey levels, half the threshold. */
		CHECK(worst < 0.05);
		CHECK(worst_g < 0.005); /* measured 0.0008-0.0009; the gains span 0.94..1.06 */
	}

	/* The foreground: against the background moved onto each frame, the blob and hardly
	 * anything else; against the unmoved one, the scene's edges too. */
	CHECK(trk_bg_create(W, H, &bg) == 0);
	CHECK(trk_bg_create(W, H, &bg0) == 0);
	CHECK(trk_bg_set_model(bg0, ref, sd, 10) == 0);
	trk_bg_set_gain(bg0, 1);
	trk_bg_set_gain(bg, 1);
	CHECK(trk_bgalign_set_model(a, ref, sd, one, 10) == 0);
	{
		size_t stray_al = 0, stray_un = 0, found_al = 0, blob = 0, worst_al = 0;

		for (unsigned k = 0; k < K; k++) {
			struct frame f = { .width = W, .height = H, .stride = W, .luma = img };
			struct trk_bgalign_result res;
			double t[2], g;

			make_frame(k, img, truth, &seed);
			shift_of(k, t, &g);
			CHECK(trk_bgalign_frame(a, &f, 10, bg, &res) == 0);
			CHECK(fabs(res.dx - t[0]) < 0.05 && fabs(res.dy - t[1]) < 0.05);
			const uint8_t *m = trk_bgalign_foreground(a);

			CHECK(m != NULL);
			stray_al += stray(m, k);
			worst_al = stray(m, k) > worst_al ? stray(m, k) : worst_al;
			found_al += found(m, truth);
			/* the tracker's own test against bg, now moved, gives the same mask */
			CHECK(trk_bg_foreground(bg, &f, 10, mask) >= 0);
			CHECK(memcmp(mask, m, n) == 0);
			CHECK(trk_bg_foreground(bg0, &f, 10, mask) >= 0);
			stray_un += stray(mask, k);
			for (size_t p = 0; p < n; p++)
				blob += truth[p];
		}
		printf("foreground: aligned %zu stray px per frame (worst %zu), %.1f %% of the blob; unaligned %zu "
		       "stray px per frame\n", stray_al / K, worst_al, 100.0 * (double)found_al / (double)blob,
		       stray_un / K);
		/* Measured: aligned no stray pixel in any frame, unaligned 12 781 a frame (17 % of
		 * it: the scene's edges at shifts of up to 2.6 px). The bounds: a tenth of a
		 * percent of the frame in the worst frame, and over 2 % of it on average. */
		CHECK(worst_al < n / 1000);
		CHECK(stray_un / K > n / 50);
		CHECK(found_al > 0.95 * (double)blob); /* measured 99.7 %: a few blob texels match */
	}

	/* The take's background from the frames registered first is the scene (frame 0's view);
	 * without, its edges are smeared over the shifts. */
	for (int align = 0; align < 2; align++) {
		struct trk_bgtake *bt;
		float *mean = malloc(n * sizeof(float)), *support = malloc(n * sizeof(float));
		double err = 0, d[2];
		size_t cnt = 0, low = 0;

		CHECK(trk_bgtake_create(&(struct trk_bgtake_config){ .width = W, .height = H, .align = align }, &bt) == 0);
		for (unsigned k = 0; k < K; k++) {
			struct frame f = { .width = W, .height = H, .stride = W, .luma = img };

			make_frame(k, img, truth, &seed);
			CHECK(trk_bgtake_add(bt, &f) == 0);
		}
		CHECK(trk_bgtake_estimate(bt, NULL, mean, NULL, support) == 0);
		/* The estimate's view: the kept frames' median, which is frame 0's (the scene) moved
		 * by frame 0's shift d0 against it, so the estimate at x is the scene at x + d0. */
		double d0[2] = { 0, 0 };

		if (align)
			CHECK(trk_bgtake_shift(bt, 0, d0) == 0);
		/* 4 px in from the border, which the shifts move out of view. */
		for (unsigned y = 4; y < H - 4; y++)
			for (unsigned x = 4; x < W - 4; x++) {
				err += fabs(mean[y * W + x] - scene_at(x + d0[0], y + d0[1]));
				cnt++;
				low += support[y * W + x] < 0.5f;
			}
		err /= (double)cnt;
		printf("take background, %s: mean |error| %.2f grey levels, %.1f %% under half support\n",
		       align ? "aligned" : "not aligned", err, 100.0 * (double)low / (double)cnt);
		if (align) {
			double t[2], g;

			printf("take background: frame 0 at %.2f, %.2f px from the median's view\n", d0[0], d0[1]);
			double rel = 0;

			for (unsigned k = 0; k < K; k++) {
				CHECK(trk_bgtake_shift(bt, k, d) == 0);
				shift_of(k, t, &g);
				rel = fmax(rel, fmax(fabs(d[0] - d0[0] - t[0]), fabs(d[1] - d0[1] - t[1])));
			}
			printf("take background: kept frames' shifts relative to frame 0 within %.3f px\n", rel);
			/* The median of shifted frames is no shifted scene itself (each pixel's edge
			 * sits at its own median position), so the fits against it disagree a little:
			 * measured 0.06 px; the per-frame fits above, against the scene, 0.006. */
			CHECK(rel < 0.1);
			CHECK(trk_bgtake_shift(bt, K, d) == -ENODATA);
			CHECK(err < 2.0);             /* measured 0.78: noise, resampling twice, rounding */
			CHECK(low < cnt / 20);        /* measured 0.5 % */
		} else {
			CHECK(trk_bgtake_shift(bt, 0, d) == -ENODATA);
			CHECK(err > 3.0);             /* measured 6.67, 10.1 % under half support */
		}
		trk_bgtake_destroy(bt);
		free(mean);
		free(support);
	}

	trk_bg_destroy(bg);
	trk_bg_destroy(bg0);
	trk_bgalign_destroy(a);
	free(img);
	free(truth);
	free(excl);
	free(mask);
	free(ref);
	free(sd);
	free(one);
	free(scene);
	return 0;
}
