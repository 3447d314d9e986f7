/* SPDX-License-Identifier: MIT */
/* leglib: the rendered leg the tracker tests follow (a hip, a thigh with Z X Y rotations, a
 * shin with X), seen from the side by a scaled orthographic camera, its rendered clip and the
 * loop that tracks it, in one place. */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "motion/motion.h"
#include "render/render.h"
#include "tracker/tracker.h"

/* Hips (with X Y Z position channels 0-2 if hips_position), LeftUpLeg Z X Y, LeftLeg X,
 * LeftFoot End Site; offsets in world units (thigh 8, shin 7.5), n_frames frames of zeros. */
struct mo_motion *test_leg_skeleton(bool hips_position, size_t n_frames);
/* The camera the leg is filmed with: orthographic from +x, 11 px a unit, width x height, as
 * render/'s camera (rc) and as the same camera for the tracker (tc). Fails the test if the
 * camera cannot be made. */
void test_leg_camera(unsigned width, unsigned height, struct rnd_camera *rc, struct trk_camera *tc);

#define TEST_LEG_MAX_CAPS 8

/* Every frame of a skeleton rendered by render/ through test_leg_camera. */
struct test_leg_clip {
	struct rnd_body *rb;                           /* render/'s shapes of the skeleton */
	struct trk_capsule caps[TEST_LEG_MAX_CAPS];    /* the same capsules, for the tracker */
	int n_caps;
	struct rnd_camera rc;
	struct trk_camera tc;
	unsigned width, height;
	size_t n_frames;
	uint8_t *frames;  /* frame f's luma at f * width * height (stride width) */
	double bg_level;  /* the renders' flat background level */
};

/* Renders every frame of m (noise texture, seed 7; ambient share `ambient`, < 0: render/'s
 * default). Fails the test on any error. */
void test_leg_clip_render(const struct mo_motion *m, unsigned width, unsigned height, double ambient,
			  struct test_leg_clip *clip);
void test_leg_clip_free(struct test_leg_clip *clip);

/* What a test checks while its clip is tracked. Called with res == NULL and f == 0 once the
 * tracker is made, before the background (if any) and the start; after every step f =
 * 1..n_frames - 1 with its result, the estimate's values and camera; and with res == NULL and
 * f == n_frames after the last step, before the tracker is destroyed. */
typedef void test_leg_step_fn(void *ctx, struct trk_track *tt, size_t f, const struct trk_track_result *res,
			      const double *values, const struct trk_camera *est);

/* Tracks the clip with m's body and the clip's capsules under cfg (its size is the clip's)
 * from the true pose of frame 0; with cfg->silhouette > 0 over a flat background at the
 * renders' level. Every step must return 0. */
void test_leg_track(const struct mo_motion *m, const struct test_leg_clip *clip, const struct trk_track_config *cfg,
		    test_leg_step_fn *step, void *ctx);
