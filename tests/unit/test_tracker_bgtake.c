/* SPDX-License-Identifier: MIT */
/* test_tracker_bgtake: the background estimated from a take's own frames (trk_bgtake): a known
 * textured scene behind a textured box that sweeps across it (each pixel covered under half the
 * time) is recovered by every method, a jittering object's always-covered core comes out with
 * low support, the frame sample stays evenly spread when the store is full, errors are refused,
 * and on the first 12 frames of the real treadmill clip the foreground is one plausible body. */
#include "tracker/tracker.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"
#include "tests/check.h"

#define W 64
#define H 48
#define N 49 /* the box's positions 0..48: it sweeps x = 0..63 once */
#define BOX 16

/* A deterministic generator (LCG), so that the figures in the comments hold. */
static unsigned rnd(unsigned *s)
{
	*s = *s * 1103515245u + 12345u;
	return (*s >> 16) & 0x7fff;
}

static uint8_t scene(unsigned x, unsigned y)
{
	return (uint8_t)(40 + 2 * x + (x * 7 + y * 13) % 30);
}

/* Frame t: the scene with noise in [-2, 2]; rows 4..19 a 16 px box at x = t..t+15 whose
 * random texture moves with it; rows 28..43 a 24 px object at x = 20..43 jittered by -6..6 px
 * (columns 26..37 always covered), also textured. */
static void make_frame(unsigned t, const uint8_t *tex, unsigned *seed, uint8_t *img)
{
	int jit = (int)(t * 5 % 13) - 6; /* each of the 13 offsets in 3 or 4 of the 49 frames */

	for (unsigned y = 0; y < H; y++)
		for (unsigned x = 0; x < W; x++) {
			int v = scene(x, y) + (int)(rnd(seed) % 5) - 2;

			if (y >= 4 && y < 20 && x >= t && x < t + BOX)
				v = tex[(y - 4) * 64 + (x - t)];
			int ox = (int)x - 20 - jit;

			if (y >= 28 && y < 44 && ox >= 0 && ox < 24)
				v = tex[(y - 28 + 16) * 64 + ox];
			img[y * W + x] = (uint8_t)v;
		}
}

static int always_covered(unsigned x, unsigned y)
{
	return y >= 28 && y < 44 && x >= 26 && x <= 37;
}

/* Covered by the jittering object at some frame: its scene is seen in some frames only. */
static int jitter_band(unsigned x, unsigned y)
{
	return y >= 28 && y < 44 && x >= 14 && x <= 49;
}

static void synthetic(enum trk_bgtake_method method, int no_fill)
{
	uint8_t tex[64 * 32], img[W * H];
	unsigned seed = 7;
	struct trk_bgtake *bt;
	struct trk_bg *bg;
	float mean[W * H], spread[W * H], support[W * H];
	struct trk_bgtake_config cfg = { .width = W, .height = H, .method = method, .no_fill = no_fill };

	for (size_t i = 0; i < sizeof(tex); i++)
		tex[i] = (uint8_t)(rnd(&seed) % 256);
	CHECK(trk_bgtake_create(&cfg, &bt) == 0);
	CHECK(trk_bg_create(W, H, &bg) == 0);
	for (unsigned t = 0; t < N; t++) {
		make_frame(t, tex, &seed, img);
		struct frame f = { .luma = img, .width = W, .height = H, .stride = W };

		CHECK(trk_bgtake_add(bt, &f) == 0);
	}
	CHECK(trk_bgtake_frames(bt) == N);
	CHECK(trk_bgtake_estimate(bt, bg, mean, spread, support) == 0);
	CHECK(trk_bg_frames(bg) == N);

	double worst = 0, core_support = 0, core_max = 0;
	size_t core = 0;

	for (unsigned y = 0; y < H; y++)
		for (unsigned x = 0; x < W; x++) {
			size_t k = y * W + x;

			if (always_covered(x, y)) {
				core_support += support[k];
				core_max = support[k] > core_max ? support[k] : core_max;
				core++;
				/* Per pixel only, a pixel with no cluster of its scene gets a spread
				 * that makes its test weak (85 at support 0.2 and below). */
				if (no_fill && support[k] <= 0.2)
					CHECK(spread[k] == 85.0f);
				continue;
			}
			if (jitter_band(x, y))
				continue;
			double e = fabs(mean[k] - scene(x, y));

			worst = e > worst ? e : worst;
			/* The sweep covers a pixel in at most 16 of 49 frames: its scene's
			 * cluster has at least 33. */
			CHECK(support[k] >= 33.0 / N - 1e-6);
		}
	/* The cluster is the scene's >= 33 samples with uniform noise in [-2, 2] (sd 1.41: the
	 * mean's sd 0.25, 4 sd 1.0) plus at most a couple of the box's random texels that fall in
	 * the +-6 window (a texel shifts the mean by at most 8 / 33 = 0.25). Measured: 0.8-1.0. */
	printf("%s%s: scene recovered within %.2f grey levels; always-covered core: support mean %.3f, "
	       "max %.3f\n", trk_bgtake_method_name(method), no_fill ? " (no fill)" : "", worst,
	       core_support / core, core_max);
	CHECK(worst <= 1.5);
	/* The core never shows the scene, only 13 texels of a random texture, each in at most 4 of
	 * the 49 frames: a cluster of k texels within +-6 has a share of at most 4 k / 49, and the
	 * best window of a pixel typically holds 2-3 (measured: mean 0.05, max 0.25 with the fill;
	 * per pixel only mean 0.14-0.23, max 0.25-0.33). Checked: under 0.6, i.e. 7 of the 13 texels within 13 grey levels (odds
	 * about 3e-5 per pixel, 0.6 % over the 192 core pixels), and below every swept pixel's
	 * 0.67; the mean under 0.35. */
	CHECK(core_support / core < 0.35);
	CHECK(core_max < 0.6);

	/* The foreground of a frame with the box at x = 10: the box, not the scene. */
	make_frame(10, tex, &seed, img);
	struct frame f = { .luma = img, .width = W, .height = H, .stride = W };
	uint8_t mask[W * H];
	size_t in_box = 0, outside = 0;

	CHECK(trk_bg_foreground(bg, &f, 10, mask) > 0);
	for (unsigned y = 0; y < H; y++)
		for (unsigned x = 0; x < W; x++) {
			if (jitter_band(x, y) || y >= 28)
				continue;
			if (y >= 4 && y < 20 && x >= 10 && x < 26)
				in_box += mask[y * W + x];
			else
				outside += mask[y * W + x];
		}
	/* The box's texels within 10 + 3 sd of the scene are holes filled by trk_bg_foreground;
	 * the scene pixels have their noise (|2| against 10 + 3 x 1.4): none should show. */
	printf("  foreground: %zu of the box's 256 pixels, %zu scene pixels\n", in_box, outside);
	CHECK(in_box >= 230);
	CHECK(outside <= 4);
	trk_bg_destroy(bg);
	trk_bgtake_destroy(bt);
}

/* A camera's automatic exposure: frame t of the sweep scaled by 0.9, 0.95, 1, 1.05 or 1.1 (t mod
 * 5). With the gain divided out the estimate and a test frame at 1.12 show the box and nothing
 * else; per pixel without it, the scene's clusters spread over +-10 % (4-20 grey levels) and
 * the test frame lights up where the scene is bright. */
static void exposure(int no_gain)
{
	uint8_t tex[64 * 32], img[W * H];
	unsigned seed = 7;
	struct trk_bgtake *bt;
	struct trk_bg *bg;
	struct trk_bgtake_config cfg = { .width = W, .height = H, .no_gain = no_gain };
	uint8_t mask[W * H];
	size_t outside = 0;

	for (size_t i = 0; i < sizeof(tex); i++)
		tex[i] = (uint8_t)(rnd(&seed) % 256);
	CHECK(trk_bgtake_create(&cfg, &bt) == 0);
	CHECK(trk_bg_create(W, H, &bg) == 0);
	for (unsigned t = 0; t < N; t++) {
		double g = 0.9 + 0.05 * (t % 5);

		make_frame(t, tex, &seed, img);
		for (size_t k = 0; k < sizeof(img); k++)
			img[k] = (uint8_t)lround(img[k] * g);
		struct frame f = { .luma = img, .width = W, .height = H, .stride = W };

		CHECK(trk_bgtake_add(bt, &f) == 0);
	}
	CHECK(trk_bgtake_estimate(bt, bg, NULL, NULL, NULL) == 0);
	make_frame(10, tex, &seed, img);
	for (size_t k = 0; k < sizeof(img); k++)
		img[k] = (uint8_t)(img[k] * 1.12 > 255 ? 255 : lround(img[k] * 1.12));
	struct frame f = { .luma = img, .width = W, .height = H, .stride = W };

	CHECK(trk_bg_foreground(bg, &f, 10, mask) > 0);
	for (unsigned y = 0; y < 28; y++)
		for (unsigned x = 0; x < W; x++)
			if (!(y >= 4 && y < 20 && x >= 10 && x < 26))
				outside += mask[y * W + x];
	printf("exposure%s: %zu scene pixels foreground at gain 1.12, the frame's gain %.3f\n",
	       no_gain ? " (not divided out)" : "", outside, trk_bg_last_gain(bg));
	if (no_gain) {
		/* Measured 1 222 of the 1 536 scene pixels above row 28 (the spread absorbs the rest). */
		CHECK(outside > 50);
		CHECK(trk_bg_last_gain(bg) == 1);
	} else {
		/* The kept frames' median gain is 1: the test frame's is 1.12, to a histogram step
		 * (1/512) and the rounding of the grey levels (0.5 / 40 at the darkest). */
		CHECK_NEAR(trk_bg_last_gain(bg), 1.12, 0.015);
		CHECK(outside <= 4);
	}
	trk_bg_destroy(bg);
	trk_bgtake_destroy(bt);
}

/* A full store keeps every other frame and doubles its stride: with room for 8, frames 0..48
 * leave 0, 8, 16, 24, 32, 40, 48 (worked through by hand: compactions at frames 8, 16, 32).
 * Frame i is flat grey 5 i, so the median of what was kept names the frames. */
static void decimation(void)
{
	struct trk_bgtake_config cfg = { .width = 4, .height = 3, .max_frames = 8, .method = TRK_BGTAKE_MEDIAN,
					 .no_fill = 1 };
	struct trk_bgtake *bt;
	uint8_t img[12];
	float mean[12], support[12];

	CHECK(trk_bgtake_create(&cfg, &bt) == 0);
	for (unsigned i = 0; i < N; i++) {
		memset(img, (int)(5 * i), sizeof(img));
		struct frame f = { .luma = img, .width = 4, .height = 3, .stride = 4 };

		CHECK(trk_bgtake_add(bt, &f) == 0);
	}
	CHECK(trk_bgtake_frames(bt) == 7);
	CHECK(trk_bgtake_estimate(bt, NULL, mean, NULL, support) == 0);
	/* Kept values 0, 40, ..., 240: the median 120, alone in its +-6 window. */
	CHECK_NEAR(mean[5], 120, 1e-6);
	CHECK_NEAR(support[5], 1.0 / 7, 1e-6);
	trk_bgtake_destroy(bt);
}

static void errors(void)
{
	struct trk_bgtake *bt = NULL;
	struct trk_bg *bg;
	uint8_t img[16 * 8] = { 0 };
	struct frame f = { .luma = img, .width = 16, .height = 8, .stride = 16 };

	CHECK(trk_bgtake_create(&(struct trk_bgtake_config){ .width = 0, .height = 8 }, &bt) == -EINVAL);
	CHECK(trk_bgtake_create(&(struct trk_bgtake_config){ .width = 8, .height = 8, .max_frames = 7 }, &bt) ==
	      -EINVAL);
	CHECK(trk_bgtake_create(&(struct trk_bgtake_config){ .width = 8, .height = 8, .method = 9 }, &bt) == -EINVAL);
	CHECK(trk_bgtake_create(&(struct trk_bgtake_config){ .width = 8, .height = 8 }, &bt) == 0);
	CHECK(trk_bgtake_estimate(bt, NULL, NULL, NULL, NULL) == -ENODATA);
	CHECK(trk_bgtake_add(bt, &f) == -EINVAL);           /* 16x8 into 8x8 */
	f.width = 8;
	CHECK(trk_bgtake_add(bt, &f) == 0);
	CHECK(trk_bg_create(16, 8, &bg) == 0);
	CHECK(trk_bgtake_estimate(bt, bg, NULL, NULL, NULL) == -EINVAL); /* bg of another size */
	trk_bg_destroy(bg);
	trk_bgtake_destroy(bt);
	trk_bgtake_destroy(NULL);
}

/* The first 12 frames of the treadmill clip (a man walking on a treadmill in front of a white
 * wall, side view): the estimate, then the foreground of frame 6. */
static void real_clip(void)
{
	const char *path = test_data_path("video/treadmill_teenage-hooligan_320x240_gray_first12.y4m");
	char uri[4096];
	struct cap_source *src;
	const struct frame *f;
	struct trk_bgtake *bt = NULL;
	struct trk_bg *bg = NULL;
	uint8_t *mask = NULL;
	FILE *probe = fopen(path, "rb");
	unsigned i = 0;

	if (!probe) {
		printf("real clip: SKIP, no %s\n", path);
		return;
	}
	fclose(probe);
	snprintf(uri, sizeof(uri), "file:%s", path);
	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	while (cap_next(src, -1, &f) == 0) {
		if (!bt) {
			CHECK(trk_bgtake_create(&(struct trk_bgtake_config){ .width = f->width, .height = f->height },
						&bt) == 0);
			CHECK(trk_bg_create(f->width, f->height, &bg) == 0);
			mask = malloc((size_t)f->width * f->height);
		}
		CHECK(trk_bgtake_add(bt, f) == 0);
		cap_release(src, f);
		i++;
	}
	cap_close(src);
	CHECK(i == 12);
	CHECK(trk_bgtake_estimate(bt, bg, NULL, NULL, NULL) == 0);
	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	for (unsigned k = 0; k <= 6; k++) {
		CHECK(cap_next(src, -1, &f) == 0);
		if (k < 6)
			cap_release(src, f);
	}
	int nfg = trk_bg_foreground(bg, f, 10, mask);
	unsigned w = f->width, h = f->height;
	size_t inside = 0, rows = 0;

	/* The man stands within x = 107..232 (the box docs/tracker.md starts the tracker from);
	 * his shadow on the wall and a cable at x 40-50 lie outside. */
	for (unsigned y = 0; y < h; y++) {
		size_t in_row = 0;

		for (unsigned x = 0; x < w; x++)
			if (mask[y * w + x] && x >= 107 && x <= 232)
				in_row++;
		inside += in_row;
		rows += in_row > 0;
	}
	cap_release(src, f);
	cap_close(src);
	printf("real clip: frame 6 foreground %d pixels (%.1f %%), %.0f %% of them in the man's columns, "
	       "%zu of %u rows\n", nfg, 100.0 * nfg / (w * h), 100.0 * inside / (nfg > 0 ? nfg : 1), rows, h);
	/* Measured: 10.1 % of the frame, 97 % of it in his columns, 233 rows. He fills about 30 x
	 * 230 px (9 % of the frame) from head (y 10) to feet; although he walks in place and 12
	 * frames are only half a second, his limbs' swing uncovers enough of the wall. Checked:
	 * 3-25 % of the frame (a background that kept him, or one that failed, is far outside),
	 * 85 % in his columns, 180 rows (head to feet, not a fragment). */
	CHECK(nfg > 0.03 * w * h && nfg < 0.25 * w * h);
	CHECK(inside >= 0.85 * nfg);
	CHECK(rows >= 180);
	free(mask);
	trk_bg_destroy(bg);
	trk_bgtake_destroy(bt);
}

int main(void)
{
	synthetic(TRK_BGTAKE_RUN, 0);
	synthetic(TRK_BGTAKE_RUN, 1);
	synthetic(TRK_BGTAKE_MODE, 1);
	synthetic(TRK_BGTAKE_MEDIAN, 1);
	exposure(0);
	exposure(1);
	decimation();
	errors();
	real_clip();
	return 0;
}
