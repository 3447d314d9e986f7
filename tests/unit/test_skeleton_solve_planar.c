/* SPDX-License-Identifier: MIT */
/* skel_planar_solve: the thesis's planar experiment on the planar_hop fixture's figure and
 * camera, rendered here at 320x240 by render/: from a skeleton whose bones are 20 % too long
 * or too short, 10 frames give the hinged joints back where the true skeleton has them. */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "motion/rot.h"
#include "render/render.h"
#include "tests/check.h"
#include "tests/lib/solvelib.h"

#define N 10

int main(void)
{
	struct test_hop hop;
	struct mo_motion *solved = NULL;
	size_t first = 20; /* mid-hop: every leg joint turns */
	/* SKEL_SCALE: a look at other sizes by hand; the test itself is 320x240 */
	unsigned scale = getenv("SKEL_SCALE") ? (unsigned)atoi(getenv("SKEL_SCALE")) : 1;

	test_hop_create(&hop, N, first, scale ? scale : 1);
	struct mo_motion *m = hop.m, *prior = hop.prior;
	int nj = m->n_joints, W = (int)hop.w, H = (int)hop.h, n_caps = hop.n_caps;
	const struct frame *const *fp = hop.fp;
	struct trk_capsule *caps = hop.caps;
	struct trk_camera cam = hop.cam;
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));

	struct skel_planar *sp;
	struct skel_planar_config cfg = { .width = W, .height = H };
	struct skel_joint_fit *fits = calloc((size_t)nj, sizeof(*fits));
	CHECK(skel_planar_create(&cfg, &sp) == 0);
	/* too few frames: refused */
	CHECK(skel_planar_solve(sp, fp, 2, prior, mo_frame(m, first), &cam, caps, n_caps,
				fits, NULL) == -EINVAL);
	int rc = skel_planar_solve(sp, fp, N, prior, mo_frame(m, first), &cam, caps,
				   n_caps, fits, &solved);
	CHECK(rc == 0);

	/* truth: the true skeleton at the same pose */
	mo_fk(m, mo_frame(m, first), world);
	int n_hinges = 0, tailtip = mo_find_joint(m, "TailTip");
	double worst = 0, sum = 0, sum_prior = 0;
	for (int k = 0; k < nj; k++) {
		double uv[2];
		trk_camera_project(&cam, world[k].t, uv, NULL);
		double e = hypot(fits[k].uv[0] - uv[0], fits[k].uv[1] - uv[1]);
		double e0 = hypot(fits[k].prior_uv[0] - uv[0], fits[k].prior_uv[1] - uv[1]);
		fprintf(stderr, "%-12s %-12s conf %.4f px %5zu rms %5.2f  error %6.2f px (prior %6.2f)\n",
			m->joints[k].name, skel_status_name(fits[k].status), fits[k].hinge.confidence,
			fits[k].pixels, fits[k].rms_residual, e, e0);
		/* an unsolved joint keeps the prior's place: never a made-up one */
		if (fits[k].status != SKEL_SOLVED) {
			CHECK(e == e0);
			continue;
		}
		CHECK(fits[k].parent_segment == m->joints[k].parent);
		n_hinges++;
		worst = fmax(worst, e);
		sum += e;
		sum_prior += e0;
	}
	fprintf(stderr, "solved %d joints: worst %.2f px, sum %.2f px (prior %.2f px)\n", n_hinges, worst,
		sum, sum_prior);
	/* Measured at 320x240 from 10 frames: knee 0.35 px (prior 4.7 px), tail tip 1.12 (6.5),
	 * thigh 0.58 (0.8), tail 0.34 (1.1); chest, arm and hand show too few pixels to be
	 * followed and the head's parent (the chest) none, so they stay at the prior, reported.
	 * (At 640x480 all five are within 0.8 px: bench/solve_bench.) The bounds leave room for
	 * other compilers' rounding, not for another outcome. */
	int knee = mo_find_joint(m, "Knee");
	CHECK(n_hinges >= 3);
	CHECK(fits[tailtip].status == SKEL_SOLVED && fits[knee].status == SKEL_SOLVED);
	CHECK(hypot(fits[tailtip].uv[0] - fits[tailtip].prior_uv[0],
		    fits[tailtip].uv[1] - fits[tailtip].prior_uv[1]) > 4.0); /* it did move */
	{
		double uv[2];
		trk_camera_project(&cam, world[knee].t, uv, NULL);
		CHECK(hypot(fits[knee].uv[0] - uv[0], fits[knee].uv[1] - uv[1]) < 1.0);
	}
	CHECK(worst < 1.5);
	CHECK(sum < 0.3 * sum_prior);
	/* the solved skeleton puts the tail tip where the fit says */
	CHECK(solved && solved->n_joints == nj);
	{
		struct mo_xform *w2 = calloc((size_t)nj, sizeof(*w2));
		double uv[2];
		mo_fk(solved, mo_frame(m, first), w2);
		trk_camera_project(&cam, w2[tailtip].t, uv, NULL);
		CHECK_NEAR(uv[0], fits[tailtip].uv[0], 1e-6); /* exact back-projection */
		CHECK_NEAR(uv[1], fits[tailtip].uv[1], 1e-6);
		free(w2);
	}

	skel_planar_destroy(sp);
	mo_motion_destroy(solved);
	free(fits);
	free(world);
	test_hop_destroy(&hop);
	return 0;
}
