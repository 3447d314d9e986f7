/* SPDX-License-Identifier: MIT */
/* pointlib: the point scenes the chain tracker's exact-data tests share: points riding on the
 * segments of a small leg, each carrying an image gradient, placed by a seeded generator. */
#pragma once
#include <stdbool.h>

#include "motion/motion.h"

/* xorshift64*: each test seeds its own, so that its draws do not depend on another test's. */
struct test_rng {
	unsigned long long state;
};
/* Uniform in [lo, hi), 53 random bits. */
double test_uniform(struct test_rng *rng, double lo, double hi);

#define TEST_MAX_POINTS 600

struct test_point_scene {
	struct mo_motion *skel;
	int n;
	int joint[TEST_MAX_POINTS];       /* the segment a point rides on */
	double local[TEST_MAX_POINTS][3]; /* in that joint's frame */
	double grad[TEST_MAX_POINTS][2];
};

/* Hips (no channels, or X Y Z position + Z Y X rotation if root_channels) -> LeftUpLeg (Z X Y
 * rotations) [-> LeftLeg (X Z rotations) if two_joints] -> End Site, one frame of zeros, with
 * 150 points in a blob at the hips (they pin the scale and the root), 200 along the thigh and
 * 200 along the shin. Draws from rng in that order. */
struct test_point_scene *test_point_scene_create(struct test_rng *rng, bool two_joints, bool root_channels);
void test_point_scene_destroy(struct test_point_scene *sc); /* NULL is fine */
/* Point i in the world, its joint posed by world (mo_fk's transforms of sc->skel). */
void test_point_world(const struct test_point_scene *sc, const struct mo_xform *world, int i, double p[3]);
