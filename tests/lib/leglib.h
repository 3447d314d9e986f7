/* SPDX-License-Identifier: MIT */
/* leglib: the rendered leg the tracker tests follow (a hip, a thigh with Z X Y rotations, a
 * shin with X), seen from the side by a scaled orthographic camera, in one place. */
#pragma once
#include <stdbool.h>
#include <stddef.h>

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
