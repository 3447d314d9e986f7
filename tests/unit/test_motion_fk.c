/* SPDX-License-Identifier: MIT */
/* fk: world positions of small hand-built skeletons against positions worked out by hand,
 * and random skeletons against a plain 4x4 homogeneous-matrix chain written here. */
#include "motion/motion.h"

#include <math.h>
#include <string.h>

#include "tests/check.h"

#define DEG (M_PI / 180)
/* Hand answers are exact in reals; doubles give cos(90 deg) = 6e-17 and a few roundings
 * of unit-size terms. */
#define EXACT 1e-14

static const uint8_t rot_zxy[3] = {MO_ZROT, MO_XROT, MO_YROT};
static const uint8_t rot_zyx[3] = {MO_ZROT, MO_YROT, MO_XROT};

static void check_pos(const struct mo_xform *x, double a, double b, double c, double tol)
{
	CHECK_NEAR(x->t[0], a, tol);
	CHECK_NEAR(x->t[1], b, tol);
	CHECK_NEAR(x->t[2], c, tol);
}

static void test_identity_pose(void)
{
	struct mo_motion *m = mo_motion_create();
	struct mo_xform w[4];
	const double o0[3] = {1, 2, 3}, o1[3] = {0, 10, 0}, o2[3] = {-4, 0.5, 2}, o3[3] = {0, 0, 7};

	CHECK(mo_motion_add_joint(m, "Hips", -1, o0, rot_zxy, 3, false) == 0);
	CHECK(mo_motion_add_joint(m, "Spine", 0, o1, rot_zyx, 3, false) == 1);
	CHECK(mo_motion_add_joint(m, "Arm", 1, o2, rot_zxy, 3, false) == 2);
	CHECK(mo_motion_add_joint(m, "Arm_End", 2, o3, NULL, 0, true) == 3);
	mo_motion_set_frames(m, 1);
	mo_fk(m, mo_frame(m, 0), w);
	/* All angles zero: positions are the running sums of the offsets, rotations I. */
	check_pos(&w[0], 1, 2, 3, 0);
	check_pos(&w[1], 1, 12, 3, 0);
	check_pos(&w[2], -3, 12.5, 5, 0);
	check_pos(&w[3], -3, 12.5, 12, 0);
	for (int i = 0; i < 4; i++)
		for (int k = 0; k < 9; k++)
			CHECK(w[i].r[k] == (k % 4 == 0));
	mo_motion_destroy(m);
}

static void test_single_rotations(void)
{
	struct mo_motion *m = mo_motion_create();
	struct mo_xform w[3];
	const double zero[3] = {0, 0, 0}, ox[3] = {1, 0, 0}, oy[3] = {0, 2, 0};
	double *v;

	mo_motion_add_joint(m, "Root", -1, zero, rot_zxy, 3, false);
	mo_motion_add_joint(m, "Mid", 0, ox, rot_zxy, 3, false);
	mo_motion_add_joint(m, "Mid_End", 1, oy, NULL, 0, true);
	mo_motion_set_frames(m, 1);
	v = mo_frame(m, 0);

	/* Root Zrotation 90: Mid at Rz(90)(1,0,0) = (0,1,0); the End Site's offset (0,2,0)
	 * turns to (-2,0,0), so it sits at (-2,1,0). */
	v[0] = 90;
	mo_fk(m, v, w);
	check_pos(&w[1], 0, 1, 0, EXACT);
	check_pos(&w[2], -2, 1, 0, EXACT);

	/* Mid Xrotation 90 on top: (0,2,0) turns to (0,0,2) under Rx(90), then Rz(90)
	 * keeps z: End Site at (0,1,2). */
	v[4] = 90;
	mo_fk(m, v, w);
	check_pos(&w[1], 0, 1, 0, EXACT);
	check_pos(&w[2], 0, 1, 2, EXACT);

	/* Root Yrotation 30 alone: Mid at (cos 30, 0, -sin 30), End Site 2 above it. */
	memset(v, 0, (size_t)m->n_channels * sizeof(double));
	v[2] = 30;
	mo_fk(m, v, w);
	check_pos(&w[1], sqrt(3) / 2, 0, -0.5, EXACT);
	check_pos(&w[2], sqrt(3) / 2, 2, -0.5, EXACT);

	/* Angles are degrees, and a full turn is no turn. */
	v[2] = 390;
	mo_fk(m, v, w);
	check_pos(&w[1], sqrt(3) / 2, 0, -0.5, 1e-13);
	mo_motion_destroy(m);
}

static void test_order_matters(void)
{
	const double zero[3] = {0, 0, 0}, ox[3] = {1, 0, 0}, oy[3] = {0, 1, 0};
	const uint8_t *orders[2] = {rot_zxy, rot_zyx};
	struct mo_xform w[3];

	for (int o = 0; o < 2; o++) {
		struct mo_motion *m = mo_motion_create();
		double *v;

		mo_motion_add_joint(m, "Root", -1, zero, orders[o], 3, false);
		mo_motion_add_joint(m, "X_End", 0, ox, NULL, 0, true);
		mo_motion_add_joint(m, "Y", 0, oy, NULL, 0, false);
		mo_motion_set_frames(m, 1);
		v = mo_frame(m, 0);
		v[0] = v[1] = v[2] = 90;
		mo_fk(m, v, w);
		if (o == 0) {
			/* ZXY: Rz Rx Ry x: Ry x = -z, Rx(-z) = y, Rz y = -x.
			 *      Rz Rx Ry y: Ry y = y, Rx y = z, Rz z = z. */
			check_pos(&w[1], -1, 0, 0, EXACT);
			check_pos(&w[2], 0, 0, 1, EXACT);
		} else {
			/* ZYX: Rz Ry Rx x: Rx x = x, Ry x = -z, Rz(-z) = -z.
			 *      Rz Ry Rx y: Rx y = z, Ry z = x, Rz x = y. */
			check_pos(&w[1], 0, 0, -1, EXACT);
			check_pos(&w[2], 0, 1, 0, EXACT);
		}
		mo_motion_destroy(m);
	}
}

static void test_position_channels(void)
{
	struct mo_motion *m = mo_motion_create();
	struct mo_xform w[3];
	const uint8_t xz_then_rot[3] = {MO_ZROT, MO_XPOS, MO_ZPOS}; /* rotation listed first */
	const uint8_t ypos[1] = {MO_YPOS};
	const double o0[3] = {5, 5, 5}, o1[3] = {1, 2, 3}, o2[3] = {0, 0, 1};
	double *v;

	mo_motion_add_joint(m, "Root", -1, o0, xz_then_rot, 3, false);
	mo_motion_add_joint(m, "Slide", 0, o1, ypos, 1, false);
	mo_motion_add_joint(m, "Slide_End", 1, o2, NULL, 0, true);
	mo_motion_set_frames(m, 1);
	v = mo_frame(m, 0);

	/* X and Z of the root replaced (Y keeps its OFFSET 5); the translation comes first
	 * even though Zrotation is listed first. */
	v[0] = 90;
	v[1] = -2;
	v[2] = 7;
	v[3] = 40; /* Slide's Y replaces its OFFSET's 2 */
	mo_fk(m, v, w);
	check_pos(&w[0], -2, 5, 7, EXACT);
	/* Slide local (1, 40, 3) turned by Rz(90): (-40, 1, 3), plus the root. */
	check_pos(&w[1], -42, 6, 10, EXACT);
	check_pos(&w[2], -42, 6, 11, EXACT);
	mo_motion_destroy(m);
}

/* --- random skeletons against 4x4 homogeneous matrices ----------------------------- */

static unsigned long long rng_state = 88172645463325252ULL;
static double uniform(double lo, double hi)
{
	rng_state ^= rng_state << 13;
	rng_state ^= rng_state >> 7;
	rng_state ^= rng_state << 17;
	return lo + (hi - lo) * (rng_state >> 11) * 0x1.0p-53;
}

static void mul4(const double a[16], const double b[16], double o[16])
{
	for (int i = 0; i < 4; i++)
		for (int j = 0; j < 4; j++) {
			o[4 * i + j] = 0;
			for (int k = 0; k < 4; k++)
				o[4 * i + j] += a[4 * i + k] * b[4 * k + j];
		}
}

/* The homogeneous matrix of one channel's elementary rotation (degrees). */
static void rot4(int axis, double deg, double o[16])
{
	double c = cos(deg * DEG), s = sin(deg * DEG);

	memset(o, 0, 16 * sizeof(double));
	o[15] = 1;
	if (axis == 0) {
		o[0] = 1;
		o[5] = c;
		o[6] = -s;
		o[9] = s;
		o[10] = c;
	} else if (axis == 1) {
		o[0] = c;
		o[2] = s;
		o[5] = 1;
		o[8] = -s;
		o[10] = c;
	} else {
		o[0] = c;
		o[1] = -s;
		o[4] = s;
		o[5] = c;
		o[10] = 1;
	}
}

static void test_random_against_homogeneous(void)
{
	for (int trial = 0; trial < 50; trial++) {
		struct mo_motion *m = mo_motion_create();
		int n = 2 + trial % 30;
		double(*ref)[16];
		struct mo_xform *w;

		for (int i = 0; i < n; i++) {
			uint8_t ch[6];
			int nc = 0, parent = i ? (int)uniform(0, i) : -1;
			double off[3] = {uniform(-10, 10), uniform(-10, 10), uniform(-10, 10)};
			char name[16];

			/* Any mix: 0-3 position channels and 0-3 rotations, shuffled. */
			for (int c = 0; c < 6; c++)
				if (uniform(0, 1) < 0.6)
					ch[nc++] = (uint8_t)c;
			for (int c = nc - 1; c > 0; c--) {
				int k = (int)uniform(0, c + 1);
				uint8_t tmp = ch[c];

				ch[c] = ch[k];
				ch[k] = tmp;
			}
			snprintf(name, sizeof(name), "j%d", i);
			mo_motion_add_joint(m, name, parent, off, ch, nc,
					    nc == 0 && uniform(0, 1) < 0.5);
		}
		mo_motion_set_frames(m, 1);
		for (int c = 0; c < m->n_channels; c++)
			m->values[c] = uniform(-400, 400);
		ref = calloc((size_t)n, sizeof(*ref));
		w = calloc((size_t)n, sizeof(*w));
		CHECK(ref && w);
		mo_fk(m, m->values, w);
		for (int i = 0; i < n; i++) {
			const struct mo_joint *j = &m->joints[i];
			double local[16] = {1, 0, 0, j->offset[0], 0, 1, 0, j->offset[1],
					    0, 0, 1, j->offset[2], 0, 0, 0, 1};
			double tmp[16], r[16];

			for (int c = 0; c < j->n_channels; c++)
				if (j->channels[c] <= MO_ZPOS)
					local[4 * j->channels[c] + 3] =
					    m->values[j->first_channel + c];
			for (int c = 0; c < j->n_channels; c++) {
				if (j->channels[c] < MO_XROT)
					continue;
				rot4(j->channels[c] - MO_XROT, m->values[j->first_channel + c], r);
				mul4(local, r, tmp);
				memcpy(local, tmp, sizeof(tmp));
			}
			if (j->parent >= 0)
				mul4(ref[j->parent], local, ref[i]);
			else
				memcpy(ref[i], local, sizeof(local));
			/* Offsets up to 10 over chains of up to 30: positions up to ~300, so
			 * the two orders of summation differ by ~1e-13. */
			for (int k = 0; k < 3; k++) {
				CHECK_NEAR(w[i].t[k], ref[i][4 * k + 3], 1e-11);
				for (int l = 0; l < 3; l++)
					CHECK_NEAR(w[i].r[3 * k + l], ref[i][4 * k + l], 1e-13);
			}
		}
		free(ref);
		free(w);
		mo_motion_destroy(m);
	}
}

int main(void)
{
	test_identity_pose();
	test_single_rotations();
	test_order_matters();
	test_position_channels();
	test_random_against_homogeneous();
	return 0;
}
