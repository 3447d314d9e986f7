/* SPDX-License-Identifier: MIT */
/* trk_bg_half: a background model at half size matches the tracker's own level 1 of the
 * scene (exact on a ramp, which binomial smoothing keeps), keeps the spread, lets frames be
 * added after it, divides exposure out when its source does, and refuses a wrong size or an
 * empty model. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "tests/check.h"

#define W 41 /* odd on purpose: the half size rounds up, as the pyramid's levels do */
#define H 29

static double ramp(int x, int y)
{
	return 40 + 2 * x + 3 * y;
}

int main(void)
{
	static uint8_t luma[W * H], half_luma[((W + 1) / 2) * ((H + 1) / 2)], mask[((W + 1) / 2) * ((H + 1) / 2)];
	struct frame f = { .luma = luma, .width = W, .height = H, .stride = W };
	struct trk_bg *bg, *half, *wrong;
	unsigned hw = (W + 1) / 2, hh = (H + 1) / 2, w, h;

	CHECK(trk_bg_create(W, H, &bg) == 0);
	CHECK(trk_bg_create(hw, hh, &half) == 0);
	CHECK(trk_bg_create(hw + 1, hh, &wrong) == 0);
	CHECK(trk_bg_half(bg, half) == -ENODATA); /* nothing added yet */
	/* the empty scene: the ramp +-2 grey levels over 4 frames (spread 2 at every pixel) */
	for (int i = 0; i < 4; i++) {
		for (int y = 0; y < H; y++)
			for (int x = 0; x < W; x++)
				luma[y * W + x] = (uint8_t)(ramp(x, y) + (i & 1 ? 2 : -2));
		CHECK(trk_bg_add(bg, &f) == 0);
	}
	CHECK(trk_bg_half(bg, wrong) == -EINVAL);
	CHECK(trk_bg_half(bg, half) == 0);
	trk_bg_size(half, &w, &h);
	CHECK(w == hw && h == hh && trk_bg_frames(half) == 4);

	/* The scene at half size as the tracker's pyramid gives it (level 1 of the mean frame):
	 * no pixel is foreground, even with the threshold at 0.5 grey levels (the 3 sigma of the
	 * halved spread must still be there: a spread lost would leave only the threshold). */
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++)
			luma[y * W + x] = (uint8_t)ramp(x, y);
	struct trk_pyramid *pyr;
	CHECK(trk_pyramid_create(W, H, 2, &pyr) == 0);
	trk_pyramid_build(pyr, luma, W, 0);
	const struct trk_image *l1 = trk_pyramid_level(pyr, 1);
	CHECK(l1->width == hw && l1->height == hh);
	for (unsigned y = 0; y < hh; y++)
		for (unsigned x = 0; x < hw; x++)
			half_luma[y * hw + x] = (uint8_t)lrintf(l1->data[y * l1->stride + x]);
	struct frame fh = { .luma = half_luma, .width = hw, .height = hh, .stride = hw };
	CHECK(trk_bg_foreground(half, &fh, 0.5, mask) == 0);
	/* a pixel 8 levels off (over 0.5 + 3 x 2) is foreground, one 5 levels off is not:
	 * the spread came through as 2 */
	half_luma[5 * hw + 5] += 8;
	half_luma[9 * hw + 12] += 5;
	CHECK(trk_bg_foreground(half, &fh, 0.5, mask) == 1);
	CHECK(mask[5 * hw + 5] == 1 && mask[9 * hw + 12] == 0);
	half_luma[5 * hw + 5] -= 8;
	half_luma[9 * hw + 12] -= 5;
	/* Interior pixels: the ramp's own value at twice the coordinates, exactly (binomial
	 * weights sum to 1 and keep a linear ramp; 2x+-2 stays inside away from the border). A
	 * frame of that ramp added to the half model keeps every pixel background. */
	for (unsigned y = 1; y + 1 < hh; y++)
		for (unsigned x = 1; x + 1 < hw; x++)
			CHECK_NEAR(l1->data[y * l1->stride + x], ramp(2 * (int)x, 2 * (int)y), 1e-3); /* float sums */
	CHECK(trk_bg_add(half, &fh) == 0);
	CHECK(trk_bg_frames(half) == 5);
	CHECK(trk_bg_foreground(half, &fh, 0.5, mask) == 0);

	/* a model that divides each frame's exposure out (trk_bg_set_gain, a take's background)
	 * keeps doing so at half size: the half scene 20 % brighter is still all background, at
	 * gain 1.2 (the median of 1/512 steps) */
	trk_bg_set_gain(bg, 1);
	CHECK(trk_bg_half(bg, half) == 0);
	for (size_t k = 0; k < sizeof(half_luma); k++)
		half_luma[k] = (uint8_t)lrint(1.2 * half_luma[k]);
	CHECK(trk_bg_foreground(half, &fh, 0.5, mask) == 0);
	CHECK_NEAR(trk_bg_last_gain(half), 1.2, 2.0 / 512); /* the histogram's step, and rounding */
	trk_bg_set_gain(bg, 0);

	/* a flat model halves to the same level */
	trk_bg_set_flat(bg, 90);
	CHECK(trk_bg_half(bg, half) == 0);
	memset(half_luma, 90, sizeof(half_luma));
	CHECK(trk_bg_foreground(half, &fh, 0.5, mask) == 0);
	half_luma[0] = 91; /* no spread: 1 level over 0.5 is foreground, at the corner too */
	CHECK(trk_bg_foreground(half, &fh, 0.5, mask) == 1);

	trk_pyramid_destroy(pyr);
	trk_bg_destroy(wrong);
	trk_bg_destroy(half);
	trk_bg_destroy(bg);
	return 0;
}
