/* SPDX-License-Identifier: MIT */
/* trk_body: the product of exponentials of channel twists equals BVH forward kinematics on real
 * files, and the spatial twists equal the derivatives of joint positions.
 *
 * The reference is mo_fk (motion/, tested against hand-worked answers there), which composes
 * Euler rotations directly; trk_body composes twist exponentials (motion/rot.h) about axes
 * fixed in the rest pose. Agreement on every frame of real takes, with their different channel
 * orders and position channels on every joint (Bandai), is "Twists and BVH agree exactly"
 * (DESIGN.md). Derivatives are checked against central differences of the same FK. */
#include "tracker/tracker.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

static struct mo_motion *load(const char *rel)
{
	const char *path = test_data_path(rel);
	struct mo_motion *m = NULL;
	FILE *probe = fopen(path, "rb");

	if (!probe)
		SKIP("no %s", path);
	fclose(probe);
	CHECK(mo_bvh_read(path, NULL, &m) == 0);
	return m;
}

static void check_fk(const char *rel, size_t frame_step)
{
	struct mo_motion *m = load(rel);
	struct trk_body *body;
	struct mo_xform *ref = calloc((size_t)m->n_joints, sizeof(*ref));
	struct mo_xform *got = calloc((size_t)m->n_joints, sizeof(*got));
	double size = mo_skeleton_size(m), worst_t = 0, worst_r = 0;

	CHECK(trk_body_create(m, &body) == 0);
	CHECK(trk_body_n_joints(body) == m->n_joints);
	CHECK(trk_body_n_dofs(body) == m->n_channels);
	for (size_t f = 0; f < m->n_frames; f += frame_step) {
		mo_fk(m, mo_frame(m, f), ref);
		trk_body_pose(body, mo_frame(m, f), got);
		for (int j = 0; j < m->n_joints; j++) {
			for (int i = 0; i < 3; i++)
				worst_t = fmax(worst_t, fabs(ref[j].t[i] - got[j].t[i]));
			for (int i = 0; i < 9; i++)
				worst_r = fmax(worst_r, fabs(ref[j].r[i] - got[j].r[i]));
		}
	}
	fprintf(stderr, "%s: %d joints, %zu frames: largest difference %.3g in position (size %.1f), "
		"%.3g in rotation\n", rel, m->n_joints, m->n_frames, worst_t, size, worst_r);
	/* Both are exact up to double rounding through chains of up to ~10 joints and angles
	 * of a few hundred degrees: 1e-10 of the body's size and 1e-11 in rotation entries
	 * leave a thousand times the rounding seen, and miss any wrong axis or order by far. */
	CHECK(worst_t <= 1e-10 * size);
	CHECK(worst_r <= 1e-11);
	trk_body_destroy(body);
	free(ref);
	free(got);
	mo_motion_destroy(m);
}

static void check_twists(const char *rel, size_t frame)
{
	struct mo_motion *m = load(rel);
	struct trk_body *body;
	int nj = m->n_joints, nd = m->n_channels;
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	struct mo_xform *plus = calloc((size_t)nj, sizeof(*plus)), *minus = calloc((size_t)nj, sizeof(*minus));
	double (*tw)[6] = calloc((size_t)nd, sizeof(*tw));
	double *v = malloc((size_t)nd * sizeof(double)), size = mo_skeleton_size(m), worst = 0;

	CHECK(trk_body_create(m, &body) == 0);
	memcpy(v, mo_frame(m, frame), (size_t)nd * sizeof(double));
	trk_body_twists(body, v, world, tw);
	for (int k = 0; k < nd; k++) {
		int joint = trk_body_dof_joint(body, k), rot = 0;

		for (int c = 0; c < m->joints[joint].n_channels; c++)
			if (m->joints[joint].first_channel + c == k)
				rot = m->joints[joint].channels[c] >= MO_XROT;
		/* Central difference in the channel's own unit; the twist is per radian. */
		double h = rot ? 1e-3 : 1e-4 * size, unit = rot ? M_PI / 180 : 1.0, save = v[k];

		v[k] = save + h;
		mo_fk(m, v, plus);
		v[k] = save - h;
		mo_fk(m, v, minus);
		v[k] = save;
		for (int j = 0; j < nj; j++) {
			const double *p = world[j].t, *xi = tw[k];
			double pred[3] = {
				xi[4] * p[2] - xi[5] * p[1] + xi[0],
				xi[5] * p[0] - xi[3] * p[2] + xi[1],
				xi[3] * p[1] - xi[4] * p[0] + xi[2],
			};
			int moves = trk_body_dof_moves(body, k, j);

			for (int i = 0; i < 3; i++) {
				double fd = (plus[j].t[i] - minus[j].t[i]) / (2 * h);
				double want = moves ? pred[i] * unit : 0;

				worst = fmax(worst, fabs(fd - want));
			}
		}
	}
	fprintf(stderr, "%s frame %zu: %d DOFs, largest twist-vs-difference gap %.3g (size %.1f)\n",
		rel, frame, nd, worst, size);
	/* The central difference errs by h^2/6 times the third derivative: about 1e-8 of the
	 * size per degree here. */
	CHECK(worst <= 1e-6 * size);
	trk_body_destroy(body);
	free(world);
	free(plus);
	free(minus);
	free(tw);
	free(v);
	mo_motion_destroy(m);
}

int main(void)
{
	check_fk("bvh/cmu_07_01_walk.bvh", 1);                 /* CMU names, ZYX, root positions */
	check_fk("bvh/bandai1_walk_normal_001.bvh", 1);        /* ZXY, positions on every joint */
	check_fk("bvh/cmu_131_01_mj_start-walk-stop.bvh", 3);  /* ZYX and ZXY mixed */
	check_fk("bvh/cmu-ccrig_007_01_walk.bvh", 1);          /* 101 joints, local-frame offsets */
	check_fk("bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh", 2); /* a pirouette: big angles */
	check_twists("bvh/cmu_07_01_walk.bvh", 150);
	check_twists("bvh/bandai1_walk_normal_001.bvh", 90);

	struct mo_motion *empty = mo_motion_create();
	struct trk_body *body;
	CHECK(trk_body_create(empty, &body) < 0);
	mo_motion_destroy(empty);
	return 0;
}
