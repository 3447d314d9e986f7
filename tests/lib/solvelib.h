/* SPDX-License-Identifier: MIT */
/* solvelib: the planar hop figure the skeleton_solve tests solve (tests/fixtures/planar_hop),
 * rendered here with its fixture's camera, and its prior with every bone alternately 20 % long
 * and short, in one place. */
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "common/frame.h"
#include "motion/motion.h"
#include "render/render.h"
#include "tracker/tracker.h"

#define TEST_HOP_MAX_FRAMES 32

struct test_hop {
	struct mo_motion *m;          /* the fixture's figure and motion (the truth) */
	struct mo_motion *prior;      /* bones alternately 20 % long and short (End Sites kept) */
	struct rnd_camera rcam;       /* the fixture's camera, scaled */
	struct trk_camera cam;        /* the same for the tracker and the solver */
	struct rnd_body *rb, *prior_body;
	struct rnd_renderer *rr;
	struct rnd_look look;         /* the renderer borrows it */
	struct trk_capsule *caps;     /* the prior's capsules (at frame `first`) */
	int n_caps;
	unsigned w, h;
	size_t first;                 /* source frame of frame 0 */
	int n;                        /* frames rendered */
	uint8_t *img[TEST_HOP_MAX_FRAMES];
	struct frame fr[TEST_HOP_MAX_FRAMES];
	const struct frame *fp[TEST_HOP_MAX_FRAMES];
};

/* Renders n frames (at most TEST_HOP_MAX_FRAMES) of the hop from source frame `first`, one
 * source frame each, at the fixture's 320x240 times scale (1: the fixture's size), noise
 * texture, no sensor noise. Fails the test if anything cannot be set up. */
void test_hop_create(struct test_hop *h, int n, size_t first, unsigned scale);
void test_hop_destroy(struct test_hop *h);
