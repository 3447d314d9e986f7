/* SPDX-License-Identifier: MIT */
/* Per-DOF priors and joint limits: trk_cmu_limits holds every frame of the real CMU walk and
 * dance takes and still bounds knees and elbows to one side, trk_twist_share finds the limb
 * twists, and in trk_track a limit clamps the estimate while an anchor holds a twist the
 * image barely sees.
 *
 * The tracked clip: a rendered leg (pelvis with a free position, thigh Z X Y, shin X) seen from
 * the side at 320x240, as in test_tracker_recover.c; the knee bends 2 degrees a frame from 5,
 * the thigh's Y rotation (its twist about its own axis) stays 0. */
#include "tracker/tracker.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render/render.h"
#include "tests/check.h"
#include "tests/lib/leglib.h"

#define W 320
#define H 240
#define FRAMES 10
#define KNEE_LIMIT 9.0

/* The CMU ranges against every frame of a real take. Returns the number of limited DOFs. */
static int check_take(const char *rel)
{
	struct mo_motion *m;
	struct trk_body *tb;
	int *map, nfree, nlim;
	double *lo, *hi, *share;

	if (mo_bvh_read(test_data_path(rel), NULL, &m))
		SKIP("%s not readable\n", rel);
	map = calloc((size_t)m->n_channels, sizeof(int));
	lo = calloc((size_t)m->n_channels, sizeof(double));
	hi = calloc((size_t)m->n_channels, sizeof(double));
	share = calloc((size_t)m->n_channels, sizeof(double));
	CHECK(trk_body_create_held(m, "*HipJoint,*Shoulder", mo_frame(m, 0), &tb, map, &nfree) == 0);
	nlim = trk_cmu_limits(m, map, nfree, lo, hi);
	trk_twist_share(m, map, nfree, share);
	for (size_t f = 0; f < m->n_frames; f++) {
		const double *v = mo_frame(m, f);

		for (int k = 0; k < nfree; k++)
			if (!(v[map[k]] >= lo[k] && v[map[k]] <= hi[k])) {
				fprintf(stderr, "%s frame %zu channel %d: %g outside [%g, %g]\n", rel, f, map[k],
					v[map[k]], lo[k], hi[k]);
				CHECK(0);
			}
	}
	for (int k = 0; k < nfree; k++) {
		int sel[2];
		/* Knee flexion may not go backwards by more than the margin; the forearm's X
		 * rotation is its twist (CMU arms lie along x), the shin's Y nearly so. */
		if (mo_select_channels(m, "LeftLeg.Xrotation", sel, 2) == 1 && sel[0] == map[k])
			CHECK(lo[k] >= -10 && isfinite(hi[k]) && share[k] < 0.5);
		if (mo_select_channels(m, "LeftForeArm.Xrotation", sel, 2) == 1 && sel[0] == map[k]) {
			fprintf(stderr, "%s: LeftForeArm.Xrotation twist share %.3f\n", rel, share[k]);
			CHECK(share[k] > 0.9);
		}
		if (mo_select_channels(m, "LeftArm.Zrotation", sel, 2) == 1 && sel[0] == map[k])
			CHECK(!isfinite(lo[k]) && !isfinite(hi[k])); /* shoulders left free */
		if (mo_select_channels(m, "Hips.Xposition", sel, 2) == 1 && sel[0] == map[k])
			CHECK(share[k] == 0 && !isfinite(lo[k]));
	}
	free(map);
	free(lo);
	free(hi);
	free(share);
	trk_body_destroy(tb);
	mo_motion_destroy(m);
	return nlim;
}

/* Channels: 0-2 Hips position, 3-5 LeftUpLeg Z X Y, 6 LeftLeg X. */
static struct mo_motion *make_leg(void)
{
	struct mo_motion *m = test_leg_skeleton(true, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f);

		v[3] = 2.0;
		v[4] = -10.0 - 2.5 * (double)f;
		v[6] = 5.0 + 2.0 * (double)f;
	}
	return m;
}

struct limits_ctx {
	double *knee, *twist;
};

/* Keeps the estimates of the knee and the thigh's Y. */
static void keep(void *ctx, struct trk_track *tt, size_t f, const struct trk_track_result *res,
		 const double *values, const struct trk_camera *est)
{
	struct limits_ctx *c = ctx;

	(void)tt;
	(void)est;
	if (!res)
		return;
	c->knee[f] = values[6];
	c->twist[f] = values[5];
}

/* Tracks the clip; knee[f] and twist[f] get the estimates of the knee and the thigh's Y. */
static void track(const struct mo_motion *m, const struct test_leg_clip *clip, const struct trk_track_config *cfg,
		  double *knee, double *twist)
{
	struct limits_ctx c = { knee, twist };

	for (size_t f = 0; f < FRAMES; f++)
		knee[f] = twist[f] = NAN; /* a frame the loop skipped fails the checks */

	test_leg_track(m, clip, cfg, keep, &c);
}

int main(void)
{
	struct mo_motion *m = make_leg();
	struct test_leg_clip clip;
	double lo[7], hi[7], anchor[7] = { 0 }, share[7], knee[3][FRAMES], twist[3][FRAMES];
	int map[7] = { 0, 1, 2, 3, 4, 5, 6 };
	struct trk_track_config cfg = { .prior = 1e-3 };

	/* 16 named CMU joints with 3 rotations each. */
	CHECK(check_take("bvh/cmu_07_01_walk.bvh") == 48);
	CHECK(check_take("bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh") == 48);

	/* The leg: only the thigh's Y rotation is a twist (exactly along the thigh). */
	trk_twist_share(m, map, 7, share);
	for (int k = 0; k < 7; k++)
		CHECK_NEAR(share[k], k == 5 ? 1.0 : 0.0, 1e-12); /* exact axes */
	CHECK(trk_cmu_limits(m, map, 7, lo, hi) == 4); /* LeftUpLeg and LeftLeg's X */

	test_leg_clip_render(m, W, H, -1, &clip);
	/* Free, then the knee limited to KNEE_LIMIT, then the twist anchored. */
	track(m, &clip, &cfg, knee[0], twist[0]);
	for (int k = 0; k < 7; k++) {
		lo[k] = -INFINITY;
		hi[k] = k == 6 ? KNEE_LIMIT : INFINITY;
	}
	cfg.lo = lo;
	cfg.hi = hi;
	track(m, &clip, &cfg, knee[1], twist[1]);
	cfg.lo = cfg.hi = NULL;
	anchor[5] = 1e3;
	cfg.anchor = anchor;
	track(m, &clip, &cfg, knee[2], twist[2]);
	double wander = 0;

	for (size_t f = 1; f < FRAMES; f++) {
		double truth = mo_frame(m, f)[6];

		fprintf(stderr, "frame %zu: knee %.3f free %.3f limited %.3f | twist free %.3f anchored %.4f\n", f,
			truth, knee[0][f], knee[1][f], twist[0][f], twist[2][f]);
		/* Free: within 1.5 degrees (as in test_tracker_recover.c's clean render). */
		CHECK(fabs(knee[0][f] - truth) < 1.5);
		/* Limited: never beyond the limit (clamped exactly), at it once the truth is 3
		 * degrees past it (the image pulls it there). */
		CHECK(knee[1][f] <= KNEE_LIMIT);
		if (truth > KNEE_LIMIT + 3)
			CHECK_NEAR(knee[1][f], KNEE_LIMIT, 1e-9); /* clamped, so exact up to rounding */
		/* Anchored at weight 1e3 of the mean diagonal: the twist cannot move measurably. */
		CHECK(fabs(twist[2][f]) < 0.05);
		CHECK(fabs(knee[2][f] - truth) < 1.5);
		wander = fmax(wander, fabs(twist[0][f]));
	}
	/* Free, the twist wanders (measured 0.33 degree by frame 9), so the check above is one
	 * the anchor must earn. */
	CHECK(wander > 0.1);
	test_leg_clip_free(&clip);
	mo_motion_destroy(m);
	return 0;
}
