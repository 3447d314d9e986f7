/* SPDX-License-Identifier: MIT */
/* The Gauss-Newton refinement of a hinge (skel_refine_hinge): a textured limb turned about a
 * known point by known angles while its parent moves, started 1.4 px and 1 degree off, comes
 * back to the truth; bad input is refused. Then skel_planar_solve with cfg.refine on the hop
 * figure: the refined joints' cost falls and they stay near the truth. */
#include "skeleton_solve/skel_private.h"
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "tests/lib/solvelib.h"

#define W 160
#define H 120
#define NF 6

/* a smooth texture (grey levels 40..220): sums of sines, 20-50 px periods (bilinear
 * interpolation of shorter ones biases the fit by a few hundredths of a pixel) */
static double tex(double x, double y)
{
	return 130 + 40 * sin(0.16 * x + 0.09 * y) + 30 * sin(0.12 * y - 0.06 * x + 1) + 20 * sin(0.2 * (x + y));
}

static void synthetic(void)
{
	static uint8_t img[NF][W * H];
	struct frame fr[NF];
	const struct frame *fp[NF];
	const double q[2] = { 60, 58 }, theta[NF] = { 0, 0.12, 0.25, 0.18, -0.08, -0.15 };
	struct skel_rigid2 parent[NF];

	for (int j = 0; j < NF; j++) {
		/* the parent drifts and turns a little: the limb's motion is seen through it */
		parent[j] = (struct skel_rigid2){ 0.02 * j, { 1.5 * j, -1.0 * j } };
		struct skel_rigid2 inv;
		skel_rigid2_invert(&parent[j], &inv);
		double c = cos(-theta[j]), s = sin(-theta[j]);
		for (int y = 0; y < H; y++)
			for (int x = 0; x < W; x++) {
				double z[2] = { x, y }, yy[2];
				skel_rigid2_apply(&inv, z, yy);
				double dx = yy[0] - q[0], dy = yy[1] - q[1];
				double x0 = q[0] + c * dx - s * dy, y0 = q[1] + s * dx + c * dy;
				img[j][y * W + x] = (uint8_t)lround(tex(x0, y0));
			}
		fr[j] = (struct frame){ .luma = img[j], .width = W, .height = H, .stride = W };
		fp[j] = &fr[j];
	}
	/* the limb: a 30 x 12 px bar starting 8 px from the joint */
	float px[30 * 12 * 3];
	size_t n = 0;
	for (int y = -6; y < 6; y++)
		for (int x = 8; x < 38; x++) {
			int X = (int)q[0] + x, Y = (int)q[1] + y;
			px[3 * n] = (float)X;
			px[3 * n + 1] = (float)Y;
			px[3 * n + 2] = img[0][Y * W + X];
			n++;
		}
	double qs[2] = { q[0] + 1.2, q[1] - 0.7 }, th[NF], cost[2];
	for (int j = 0; j < NF; j++)
		th[j] = theta[j] + (j ? 0.017 : 0);
	CHECK(skel_refine_hinge(fp, NF, px, n, 3, parent, qs, th, 20, 20, cost) == 0);
	fprintf(stderr, "synthetic: q off by %+.4f %+.4f px, cost %.3f -> %.3f\n", qs[0] - q[0], qs[1] - q[1],
		cost[0], cost[1]);
	/* 8-bit frames: the quantization (0.3 grey rms per image) leaves a few hundredths of a
	 * pixel, most along the bar (x), which turns of 0.1-0.25 rad see only times the angle:
	 * measured -0.054 along, -0.023 across (the start: 1.2 and 0.7 off) */
	CHECK(fabs(qs[0] - q[0]) < 0.1);
	CHECK(fabs(qs[1] - q[1]) < 0.05);
	for (int j = 1; j < NF; j++)
		CHECK_NEAR(th[j], theta[j], 2e-3); /* 0.11 degree: the same (measured 1.1e-3 at most; the start 0.017 off) */
	CHECK(cost[1] < cost[0]);
	/* bad input: refused */
	CHECK(skel_refine_hinge(fp, 2, px, n, 3, parent, qs, th, 20, 20, cost) == -EINVAL);
	CHECK(skel_refine_hinge(fp, NF, px, 4, 3, parent, qs, th, 20, 20, cost) == -EINVAL);
	CHECK(skel_refine_hinge(fp, NF, px, n, 3, NULL, qs, th, 20, 20, cost) == -EINVAL);
}

static void hop(void)
{
	struct test_hop h;
	size_t first = 20;

	test_hop_create(&h, 10, first, 1);
	int nj = h.m->n_joints;
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	struct skel_joint_fit *fits = calloc((size_t)nj, sizeof(*fits));
	struct skel_planar *sp;
	struct skel_planar_config cfg = { .width = h.w, .height = h.h, .refine = 10 };
	CHECK(skel_planar_create(&cfg, &sp) == 0);
	CHECK(skel_planar_solve(sp, h.fp, 10, h.prior, mo_frame(h.m, first), &h.cam, h.caps, h.n_caps, fits,
				NULL) == 0);
	mo_fk(h.m, mo_frame(h.m, first), world);
	int refined = 0;
	for (int k = 0; k < nj; k++) {
		if (fits[k].status != SKEL_SOLVED)
			continue;
		double uv[2];
		trk_camera_project(&h.cam, world[k].t, uv, NULL);
		double e = hypot(fits[k].uv[0] - uv[0], fits[k].uv[1] - uv[1]);
		fprintf(stderr, "%-8s error %.2f px, cost %.2f -> %.2f, moved %.2f px\n", h.m->joints[k].name, e,
			fits[k].refine_cost[0], fits[k].refine_cost[1], fits[k].refine_shift);
		if (fits[k].refine_shift > 0) {
			refined++;
			CHECK(fits[k].refine_cost[1] < fits[k].refine_cost[0]);
		}
		/* measured at 320x240 from 10 frames: 0.25-0.66 px refined (0.35-0.6 unrefined) */
		CHECK(e < 2.0);
	}
	CHECK(refined >= 2);
	skel_planar_destroy(sp);
	free(fits);
	free(world);
	test_hop_destroy(&h);
}

int main(void)
{
	synthetic();
	hop();
	return 0;
}
