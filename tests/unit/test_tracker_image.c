/* SPDX-License-Identifier: MIT */
/* tracker image side: gradients, smoothing, pyramids and warps against closed-form answers.
 *
 * Ramps and sinusoids have exact answers for these operators: a central difference of a
 * ramp is its slope, of sin(kx) it is sin(k) cos(kx); the binomial [1 4 6 4 1]/16 keeps
 * ramps and scales sin(kx) by cos^4(k/2); bilinear interpolation is exact on ramps. The
 * tolerances are float rounding of values up to a few hundred (about 1e-5 relative). */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

#define AT(img, x, y) ((img)->data[(size_t)(y) * (img)->stride + (x)])

typedef double field_fn(double x, double y);

static double ramp(double x, double y)
{
	return 3.0 * x - 2.0 * y + 100.0;
}

static const double kx = 0.3, ky = 0.45;
static double wave(double x, double y)
{
	return 60.0 * sin(kx * x) + 40.0 * cos(ky * y) + 128.0;
}

static void fill(struct trk_image *img, field_fn *f)
{
	for (unsigned y = 0; y < img->height; y++)
		for (unsigned x = 0; x < img->width; x++)
			AT(img, x, y) = (float)f(x, y);
}

static void test_layout(void)
{
	struct trk_image img;

	CHECK(trk_image_create(&img, 0, 10) == -EINVAL);
	CHECK(trk_image_create(&img, 10, 0) == -EINVAL);
	CHECK(trk_image_create(&img, 37, 5) == 0);
	CHECK((uintptr_t)img.data % TRK_ALIGN == 0);
	CHECK(img.stride >= 37 && img.stride * sizeof(float) % TRK_ALIGN == 0);
	for (unsigned y = 0; y < 5; y++)
		for (unsigned x = 0; x < 37; x++)
			CHECK(AT(&img, x, y) == 0);
	trk_image_destroy(&img);
	CHECK(img.data == NULL);
	trk_image_destroy(&img); /* a zeroed image is fine */
}

static void test_luma(void)
{
	uint8_t luma[3 * 8];
	struct trk_image img;

	for (int i = 0; i < 24; i++)
		luma[i] = (uint8_t)(i * 11);
	CHECK(trk_image_create(&img, 5, 3) == 0);
	trk_image_from_luma(&img, luma, 8); /* stride 8 > width 5: the gap must be skipped */
	for (unsigned y = 0; y < 3; y++)
		for (unsigned x = 0; x < 5; x++)
			CHECK(AT(&img, x, y) == luma[y * 8 + x]);
	trk_image_destroy(&img);
}

static void test_gradients(void)
{
	struct trk_image img, gx, gy;
	unsigned w = 41, h = 29;

	CHECK(trk_image_create(&img, w, h) == 0);
	CHECK(trk_image_create(&gx, w, h) == 0);
	CHECK(trk_image_create(&gy, w, h) == 0);

	/* A ramp: the slope everywhere, edges included (one-sided differences there). */
	fill(&img, ramp);
	trk_gradient(&img, &gx, &gy);
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			CHECK_NEAR(AT(&gx, x, y), 3.0, 1e-4);  /* float rounding of values near 200 */
			CHECK_NEAR(AT(&gy, x, y), -2.0, 1e-4);
		}

	/* A sinusoid in each direction: (f(x+1) - f(x-1)) / 2 = 60 sin(kx) cos(kx x), exactly. */
	fill(&img, wave);
	trk_gradient(&img, &gx, &gy);
	for (unsigned y = 1; y + 1 < h; y++)
		for (unsigned x = 1; x + 1 < w; x++) {
			CHECK_NEAR(AT(&gx, x, y), 60.0 * sin(kx) * cos(kx * x), 1e-4);
			CHECK_NEAR(AT(&gy, x, y), -40.0 * sin(ky) * sin(ky * y), 1e-4);
		}
	trk_image_destroy(&img);
	trk_image_destroy(&gx);
	trk_image_destroy(&gy);
}

static void test_smoothing(void)
{
	unsigned w = 64, h = 48;
	struct trk_image img, out;
	float *scratch = malloc((w + 4) * sizeof(float));

	CHECK(trk_image_create(&img, w, h) == 0);
	CHECK(trk_image_create(&out, w, h) == 0);

	/* A ramp stays the same ramp away from the replicated edges (the kernel is symmetric). */
	fill(&img, ramp);
	trk_smooth(&img, &out, scratch);
	for (unsigned y = 2; y + 2 < h; y++)
		for (unsigned x = 2; x + 2 < w; x++)
			CHECK_NEAR(AT(&out, x, y), ramp(x, y), 1e-4);

	/* The binomial's response at frequency k is cos^4(k/2) in each direction. */
	fill(&img, wave);
	trk_smooth(&img, &out, scratch);
	double gx = pow(cos(kx / 2), 4), gy = pow(cos(ky / 2), 4);
	for (unsigned y = 2; y + 2 < h; y++)
		for (unsigned x = 2; x + 2 < w; x++)
			CHECK_NEAR(AT(&out, x, y),
				   60.0 * gx * sin(kx * x) + 40.0 * gy * cos(ky * y) + 128.0, 1e-4);
	trk_image_destroy(&img);
	trk_image_destroy(&out);
	free(scratch);
}

static void test_pyramid(void)
{
	struct trk_pyramid *pyr;
	unsigned w = 640, h = 480;
	uint8_t *luma = malloc(w * h);

	CHECK(trk_pyramid_create(w, h, TRK_MAX_LEVELS + 1, &pyr) == -EINVAL);
	CHECK(trk_pyramid_create(0, h, 0, &pyr) == -EINVAL);

	/* Automatic depth: 640x480 halves to 80x60 (short side about 40-80). */
	CHECK(trk_pyramid_create(w, h, 0, &pyr) == 0);
	CHECK(trk_pyramid_levels(pyr) == 4);
	CHECK(trk_pyramid_level(pyr, 3)->width == 80 && trk_pyramid_level(pyr, 3)->height == 60);
	CHECK(trk_pyramid_level(pyr, 4) == NULL);

	/* A constant stays exactly constant on every level: weights sum to one, edges replicate. */
	memset(luma, 77, w * h);
	trk_pyramid_build(pyr, luma, w, 1);
	for (unsigned l = 0; l < 4; l++) {
		const struct trk_image *im = trk_pyramid_level(pyr, l);

		for (unsigned y = 0; y < im->height; y++)
			for (unsigned x = 0; x < im->width; x++)
				CHECK(AT(im, x, y) == 77.0f);
	}
	trk_pyramid_destroy(pyr);

	/* Odd sizes round up, and a 3-level minimum holds down to small images. */
	CHECK(trk_pyramid_create(41, 23, 0, &pyr) == 0);
	CHECK(trk_pyramid_levels(pyr) == 3);
	CHECK(trk_pyramid_level(pyr, 1)->width == 21 && trk_pyramid_level(pyr, 1)->height == 12);
	CHECK(trk_pyramid_level(pyr, 2)->width == 11 && trk_pyramid_level(pyr, 2)->height == 6);
	trk_pyramid_destroy(pyr);

	/* One step on float fields: level l+1 pixel i is the smoothed level l at 2i, so a
	 * ramp comes out as ramp(2i, 2j) and a sinusoid as cos^4(k/2) times its value there. */
	struct trk_image img, half;
	float *scratch = malloc((w + 4) * sizeof(float));

	CHECK(trk_image_create(&img, 64, 48) == 0);
	CHECK(trk_image_create(&half, 32, 24) == 0);
	fill(&img, ramp);
	trk_pyr_down(&img, &half, scratch);
	for (unsigned j = 1; j + 1 < 24; j++)
		for (unsigned i = 1; i + 1 < 32; i++)
			CHECK_NEAR(AT(&half, i, j), ramp(2.0 * i, 2.0 * j), 1e-4);
	fill(&img, wave);
	trk_pyr_down(&img, &half, scratch);
	double gx = pow(cos(kx / 2), 4), gy = pow(cos(ky / 2), 4);
	for (unsigned j = 1; j + 1 < 24; j++)
		for (unsigned i = 1; i + 1 < 32; i++)
			CHECK_NEAR(AT(&half, i, j),
				   60.0 * gx * sin(kx * 2 * i) + 40.0 * gy * cos(ky * 2 * j) + 128.0, 1e-4);
	trk_image_destroy(&img);
	trk_image_destroy(&half);
	free(scratch);
	free(luma);
}

static void test_warp(void)
{
	unsigned w = 50, h = 40;
	struct trk_image img, out;
	struct trk_affine_map id = { { 1, 0, 0, 0, 1, 0 } };

	CHECK(trk_image_create(&img, w, h) == 0);
	CHECK(trk_image_create(&out, w, h) == 0);

	/* Identity: an exact copy, nothing outside. */
	fill(&img, wave);
	CHECK(trk_warp_affine(&img, &id, &out, -1.0f) == 0);
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++)
			CHECK(AT(&out, x, y) == AT(&img, x, y));

	/* Integer translation: shifted samples, exact; the two columns and one row that map
	 * beyond the outer pixel centres get the outside value. */
	struct trk_affine_map shift = { { 1, 0, 2, 0, 1, -1 } };
	size_t n_out = trk_warp_affine(&img, &shift, &out, -1.0f);
	CHECK(n_out == 2 * h + w - 2);
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			if (x + 2 >= w || y == 0)
				CHECK(AT(&out, x, y) == -1.0f);
			else
				CHECK(AT(&out, x, y) == AT(&img, x + 2, y - 1));
		}

	/* A sub-pixel rotation-and-shear of a ramp: bilinear interpolation is exact on ramps. */
	fill(&img, ramp);
	struct trk_affine_map aff = { { 0.9, 0.2, 3.3, -0.15, 1.05, 2.7 } };
	trk_warp_affine(&img, &aff, &out, -1.0f);
	size_t checked = 0;
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			double sx = 0.9 * x + 0.2 * y + 3.3, sy = -0.15 * x + 1.05 * y + 2.7;

			double e = 1e-9; /* on the border itself rounding decides; skip those */

			if (sx < -e || sy < -e || sx > w - 1 + e || sy > h - 1 + e) {
				CHECK(AT(&out, x, y) == -1.0f);
				continue;
			}
			if (sx < e || sy < e || sx > w - 1 - e || sy > h - 1 - e)
				continue;
			CHECK_NEAR(AT(&out, x, y), ramp(sx, sy), 2e-4); /* float coordinates near 50 */
			checked++;
		}
	CHECK(checked > w * h / 2);

	/* Temporal difference, with the sign of eq 2.2: I(t) - I(t+1). */
	struct trk_image it;
	CHECK(trk_image_create(&it, w, h) == 0);
	trk_temporal_diff(&img, &out, &it);
	CHECK(AT(&it, 5, 5) == AT(&img, 5, 5) - AT(&out, 5, 5));
	trk_image_destroy(&it);
	trk_image_destroy(&img);
	trk_image_destroy(&out);
}

int main(void)
{
	test_layout();
	test_luma();
	test_gradients();
	test_smoothing();
	test_pyramid();
	test_warp();
	return 0;
}
