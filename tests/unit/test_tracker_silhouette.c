/* SPDX-License-Identifier: MIT */
/* trk_silhouette, trk_limits: the background model, foreground masks, the signed distance map
 * and nearest sites against brute force, and a body with held channels against the full one. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "motion/motion.h"
#include "tests/check.h"

#define W 41
#define H 29

static uint64_t rng = 88172645463325252ull;

static unsigned next_rand(void)
{
	rng ^= rng << 13;
	rng ^= rng >> 7;
	rng ^= rng << 17;
	return (unsigned)(rng >> 32);
}

/* The definition, by brute force: the exact squared distance between pixel centres to the
 * nearest pixel of the other class (-1: none), then the map's value as trk_signed_distance
 * documents it, in the same float steps (square root, cap at w + h, minus half a pixel,
 * negative inside), so the comparison can be exact. */
static float brute_sd(const uint8_t *mask, int x, int y)
{
	long best = -1;
	uint8_t me = mask[y * W + x];
	const float cap = (float)(W + H);

	for (int yy = 0; yy < H; yy++)
		for (int xx = 0; xx < W; xx++)
			if (mask[yy * W + xx] != me) {
				long d = (long)(xx - x) * (xx - x) + (long)(yy - y) * (yy - y);

				if (best < 0 || d < best)
					best = d;
			}
	float r = best < 0 ? cap : sqrtf((float)best), v = (r < cap ? r : cap) - 0.5f;

	return me ? -v : v;
}

/* Random blobs inside a random box (which may touch the border or not), so the transform's
 * work confined to the foreground's box is checked at every placement. */
static void random_blobs(uint8_t *mask, int n_blobs)
{
	int bx0 = (int)(next_rand() % W), by0 = (int)(next_rand() % H);
	int bx1 = bx0 + (int)(next_rand() % (unsigned)(W - bx0)), by1 = by0 + (int)(next_rand() % (unsigned)(H - by0));

	memset(mask, 0, W * H);
	for (int b = 0; b < n_blobs; b++) {
		int cx = bx0 + (int)(next_rand() % (unsigned)(bx1 - bx0 + 1)), cy = by0 + (int)(next_rand() % (unsigned)(by1 - by0 + 1));
		int r = (int)(next_rand() % 7);

		for (int y = by0; y <= by1; y++)
			for (int x = bx0; x <= bx1; x++)
				if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r)
					mask[y * W + x] = (uint8_t)(b != 2); /* blob 2 cuts a hole */
	}
}

static void test_signed_distance(struct trk_bg *bg)
{
	static uint8_t mask[W * H];
	struct trk_image sd;
	int bad = 0;

	CHECK(trk_image_create(&sd, W, H) == 0);
	/* Random masks: several disjoint regions, holes, pixels at the border; the last ones
	 * empty (every pixel at the cap) and full. */
	for (int trial = 0; trial < 202; trial++) {
		if (trial < 200)
			random_blobs(mask, 1 + trial % 6);
		else
			memset(mask, trial == 201, sizeof(mask));
		trk_signed_distance(bg, mask, &sd);
		/* Exact: squared distances are integers below 2^24, exact in float. */
		for (int y = 0; y < H; y++)
			for (int x = 0; x < W; x++)
				bad += memcmp(&sd.data[y * sd.stride + x], &(float){ brute_sd(mask, x, y) }, sizeof(float)) != 0;
	}
	fprintf(stderr, "signed distance: %d of %d pixels differ from brute force\n", bad, 202 * W * H);
	CHECK(bad == 0);
	/* On the outline the map is -0.5 inside and +0.5 outside, slope 1 across. */
	memset(mask, 0, sizeof(mask));
	for (int y = 5; y < 20; y++)
		for (int x = 10; x < 30; x++)
			mask[y * W + x] = 1;
	trk_signed_distance(bg, mask, &sd);
	CHECK_NEAR(sd.data[12 * sd.stride + 10], -0.5, 1e-6);
	CHECK_NEAR(sd.data[12 * sd.stride + 9], 0.5, 1e-6);
	CHECK_NEAR(sd.data[12 * sd.stride + 3], 6.5, 1e-6);
	CHECK_NEAR(sd.data[12 * sd.stride + 15], -5.5, 1e-6);
	trk_image_destroy(&sd);
}

static void test_foreground(struct trk_bg *bg)
{
	static uint8_t luma[W * H], mask[W * H];
	struct frame f = { .luma = luma, .width = W, .height = H, .stride = W };

	/* The empty scene: a ramp with +-2 grey levels of flicker over 4 frames. */
	for (int i = 0; i < 4; i++) {
		for (int k = 0; k < W * H; k++)
			luma[k] = (uint8_t)(60 + k % W + (i & 1 ? 2 : -2));
		CHECK(trk_bg_add(bg, &f) == 0);
	}
	CHECK(trk_bg_frames(bg) == 4);
	/* A body: a box 40 levels above the scene, a 3x3 hole that matches the scene exactly, and
	 * a pixel outside it 12 levels off (below threshold 10 + 3 sigma = 16). */
	for (int k = 0; k < W * H; k++)
		luma[k] = (uint8_t)(60 + k % W);
	for (int y = 8; y < 20; y++)
		for (int x = 12; x < 30; x++)
			luma[y * W + x] += 40;
	for (int y = 12; y < 15; y++)
		for (int x = 18; x < 21; x++)
			luma[y * W + x] -= 40;
	luma[3 * W + 3] += 12;
	int n = trk_bg_foreground(bg, &f, 10, mask);

	CHECK(n == 12 * 18); /* the box, hole filled, nothing else */
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++)
			CHECK(mask[y * W + x] == (x >= 12 && x < 30 && y >= 8 && y < 20));
	/* Flat background: every pixel that level, no spread. */
	trk_bg_set_flat(bg, 90);
	memset(luma, 90, sizeof(luma));
	CHECK(trk_bg_foreground(bg, &f, 10, mask) == 0);
	f.width = W - 1;
	CHECK(trk_bg_foreground(bg, &f, 10, mask) == -EINVAL);
	CHECK(trk_bg_add(bg, &f) == -EINVAL);
}

/* trk_nearest_site against brute force on random site sets (any nearest site will do on a
 * tie: the distance is what is checked), and with no site at all. */
static void test_nearest_site(struct trk_bg *bg)
{
	static uint8_t sites[W * H];
	static int32_t near[W * H];

	for (int trial = 0; trial < 4; trial++) {
		int per_mille = trial == 0 ? 2 : trial == 1 ? 20 : trial == 2 ? 200 : 900;

		for (int k = 0; k < W * H; k++)
			sites[k] = (uint8_t)(next_rand() % 1000 < (unsigned)per_mille);
		sites[(next_rand() % H) * W + next_rand() % W] = 1; /* at least one */
		CHECK(trk_nearest_site(bg, sites, near) == 0);
		for (int y = 0; y < H; y++)
			for (int x = 0; x < W; x++) {
				int best = 1 << 30, k = near[y * W + x];

				for (int q = 0; q < W * H; q++)
					if (sites[q])
						best = fmin(best, (q % W - x) * (q % W - x) + (q / W - y) * (q / W - y));
				CHECK(k >= 0 && k < W * H && sites[k]);
				/* Exact integer squared distances. */
				CHECK((k % W - x) * (k % W - x) + (k / W - y) * (k / W - y) == best);
			}
	}
	memset(sites, 0, sizeof(sites));
	CHECK(trk_nearest_site(bg, sites, near) == -ENODATA);
	for (int k = 0; k < W * H; k++)
		CHECK(near[k] == -1);
}

/* trk_nearest_site_in: the same sites as trk_nearest_site where asked, nothing written
 * elsewhere; sites and wanted pixels in random boxes (apart, overlapping, at the border). */
static void test_nearest_site_in(struct trk_bg *bg)
{
	static uint8_t sites[W * H], where[W * H];
	static int32_t full[W * H], near[W * H];
	int bad = 0, untouched = 0;

	for (int trial = 0; trial < 100; trial++) {
		random_blobs(sites, 1 + trial % 3);
		for (int k = 0; k < W * H; k++)
			sites[k] = (uint8_t)(sites[k] && next_rand() % 4 == 0); /* sparse, like outlines */
		sites[(next_rand() % H) * W + next_rand() % W] = 1; /* at least one */
		random_blobs(where, 1 + trial % 5);
		CHECK(trk_nearest_site(bg, sites, full) == 0);
		for (int k = 0; k < W * H; k++)
			near[k] = -7;
		CHECK(trk_nearest_site_in(bg, sites, where, near) == 0);
		for (int k = 0; k < W * H; k++) {
			bad += where[k] ? near[k] != full[k] : near[k] != -7;
			untouched += !where[k];
		}
	}
	fprintf(stderr, "nearest site at chosen pixels: %d differences (%d pixels not chosen)\n", bad, untouched);
	CHECK(bad == 0);
	CHECK(untouched > 0);
	/* No site: -1 at the chosen pixels only. */
	memset(sites, 0, sizeof(sites));
	for (int k = 0; k < W * H; k++)
		near[k] = -7;
	CHECK(trk_nearest_site_in(bg, sites, where, near) == -ENODATA);
	for (int k = 0; k < W * H; k++)
		CHECK(near[k] == (where[k] ? -1 : -7));
	/* No pixel chosen: nothing written. */
	sites[5] = 1;
	memset(where, 0, sizeof(where));
	CHECK(trk_nearest_site_in(bg, sites, where, near) == 0);
	CHECK(near[5] == -7);
}

/* The foreground's closing and hole filling against a plain reference on random frames over a
 * flat background: threshold, 3x3 dilation then erosion with replicated edges, then every
 * background pixel not 4-connected to the border (flood fill here) made foreground. */
static void test_foreground_random(struct trk_bg *bg)
{
	static uint8_t luma[W * H], mask[W * H], a[W * H], b[W * H], out[W * H];
	static int stack[W * H];
	struct frame f = { .luma = luma, .width = W, .height = H, .stride = W };

	trk_bg_set_flat(bg, 90);
	for (int trial = 0; trial < 60; trial++) {
		int per_mille = 150 + 100 * (trial % 6), top = 0, count = 0;

		/* Noise over the whole frame, or (odd trials) only inside a random box, so the
		 * closing and filling confined to the foreground's box meet every placement. */
		random_blobs(out, trial & 1 ? 4 : 0);
		for (int k = 0; k < W * H; k++)
			out[k] = (uint8_t)(trial & 1 ? out[k] : 1);
		for (int k = 0; k < W * H; k++)
			luma[k] = (uint8_t)(out[k] && next_rand() % 1000 < (unsigned)per_mille ? 150 : 90);
		for (int k = 0; k < W * H; k++)
			a[k] = luma[k] > 100;
		for (int pass = 0; pass < 2; pass++) {
			const uint8_t *src = pass ? b : a;
			uint8_t *dst = pass ? a : b;

			for (int y = 0; y < H; y++)
				for (int x = 0; x < W; x++) {
					int acc = pass ? 1 : 0;

					for (int dy = -1; dy <= 1; dy++)
						for (int dx = -1; dx <= 1; dx++) {
							int yy = y + dy < 0 ? 0 : y + dy >= H ? H - 1 : y + dy;
							int xx = x + dx < 0 ? 0 : x + dx >= W ? W - 1 : x + dx;

							acc = pass ? acc & src[yy * W + xx] : acc | src[yy * W + xx];
						}
					dst[y * W + x] = (uint8_t)acc;
				}
		}
		memset(out, 1, sizeof(out));
		for (int k = 0; k < W * H; k++)
			if ((k % W == 0 || k / W == 0 || k % W == W - 1 || k / W == H - 1) && !a[k]) {
				out[k] = 0;
				stack[top++] = k;
			}
		while (top) {
			int k = stack[--top], nb[4] = { k % W > 0 ? k - 1 : -1, k % W < W - 1 ? k + 1 : -1,
						      k >= W ? k - W : -1, k < W * (H - 1) ? k + W : -1 };

			for (int i = 0; i < 4; i++)
				if (nb[i] >= 0 && out[nb[i]] && !a[nb[i]]) {
					out[nb[i]] = 0;
					stack[top++] = nb[i];
				}
		}
		for (int k = 0; k < W * H; k++)
			count += out[k];
		CHECK(trk_bg_foreground(bg, &f, 10, mask) == count);
		CHECK(memcmp(mask, out, sizeof(out)) == 0);
	}
}

static void test_held(void)
{
	const char *path = test_data_path("bvh/cmu_07_01_walk.bvh");
	struct mo_motion *m;
	struct trk_body *full, *held;
	int map[256], n = 0;

	if (mo_bvh_read(path, NULL, &m))
		SKIP("no %s", path);
	CHECK(m->n_channels <= 256);
	CHECK(trk_body_create(m, &full) == 0);
	CHECK(trk_body_create_held(m, "*HipJoint,*Shoulder", mo_frame(m, 0), &held, map, &n) == 0);
	CHECK(n == m->n_channels - 12); /* 4 joints x 3 rotations */
	CHECK(trk_body_n_dofs(held) == n);
	struct mo_xform *a = calloc((size_t)m->n_joints, sizeof(*a)), *b = calloc((size_t)m->n_joints, sizeof(*b));
	double *rv = calloc((size_t)m->n_channels, sizeof(double)), worst = 0;

	/* CMU holds those rotations at zero in every frame, so the poses must agree exactly. */
	for (size_t f = 0; f < m->n_frames; f += 37) {
		for (int k = 0; k < n; k++)
			rv[k] = mo_frame(m, f)[map[k]];
		trk_body_pose(full, mo_frame(m, f), a);
		trk_body_pose(held, rv, b);
		for (int j = 0; j < m->n_joints; j++)
			for (int i = 0; i < 3; i++)
				worst = fmax(worst, fabs(a[j].t[i] - b[j].t[i]));
	}
	fprintf(stderr, "held body: largest joint gap %.2g units\n", worst);
	CHECK(worst < 1e-9);
	for (int k = 0; k < n; k++)
		CHECK(trk_body_dof_joint(held, k) == mo_channel_joint(m, map[k]));
	trk_body_destroy(held);
	/* A held position keeps its value; a held non-zero rotation is refused. */
	CHECK(trk_body_create_held(m, "Hips.Xposition", mo_frame(m, 5), &held, map, &n) == 0);
	for (int k = 0; k < n; k++)
		rv[k] = mo_frame(m, 5)[map[k]];
	trk_body_pose(held, rv, b);
	trk_body_pose(full, mo_frame(m, 5), a);
	CHECK_NEAR(a[0].t[0], b[0].t[0], 1e-12);
	trk_body_destroy(held);
	CHECK(trk_body_create_held(m, "LeftUpLeg.Xrotation", mo_frame(m, 5), &held, map, &n) == -EINVAL);
	CHECK(held == NULL);
	CHECK(trk_body_create_held(m, "NoSuchJoint", mo_frame(m, 5), &held, map, &n) == -EINVAL);
	/* Nothing held: the same DOFs in the same order. */
	CHECK(trk_body_create_held(m, NULL, mo_frame(m, 5), &held, map, &n) == 0);
	CHECK(n == m->n_channels);
	for (int k = 0; k < n; k++)
		CHECK(map[k] == k);
	trk_body_destroy(held);
	free(a);
	free(b);
	free(rv);
	trk_body_destroy(full);
	mo_motion_destroy(m);
}

int main(void)
{
	struct trk_bg *bg;

	CHECK(trk_bg_create(0, 10, &bg) == -EINVAL);
	CHECK(trk_bg_create(W, H, &bg) == 0);
	{
		uint8_t mask[W * H] = { 0 };
		uint8_t luma[W * H] = { 0 };
		struct frame f = { .luma = luma, .width = W, .height = H, .stride = W };

		CHECK(trk_bg_foreground(bg, &f, 10, mask) == -ENODATA);
	}
	test_signed_distance(bg);
	test_foreground(bg);
	test_nearest_site(bg);
	test_nearest_site_in(bg);
	test_foreground_random(bg);
	trk_bg_destroy(bg);
	test_held();
	return 0;
}
