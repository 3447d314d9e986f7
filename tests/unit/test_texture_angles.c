/* SPDX-License-Identifier: MIT */
/* texture angles: unwrapping, the file's convention, and CMU's reference frame 0. */
#include "texture/texture.h"

#include <math.h>
#include <stdlib.h>

#include "tests/check.h"

static struct mo_motion *one_joint(size_t frames)
{
	struct mo_motion *m = mo_motion_create();
	const uint8_t ch[] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_XROT, MO_YROT };
	const double off[3] = { 0, 0, 0 };

	mo_motion_add_joint(m, "Hips", -1, off, ch, 6, false);
	mo_motion_add_joint(m, "Hips_End", 0, off, NULL, 0, true);
	mo_motion_set_frames(m, frames);
	m->frame_time = 1.0 / 30;
	return m;
}

/* Same rotation for every joint of every frame, and how many steps over 90 degrees. */
static int check_continuous(const struct mo_motion *orig, const struct mo_motion *m,
			    size_t first)
{
	const double deg = M_PI / 180.0;
	int big = 0;

	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];
		int rot[3], n_rot = 0, axes[3];

		for (int i = 0; i < jt->n_channels; i++)
			if (jt->channels[i] >= MO_XROT && n_rot < 3) {
				axes[n_rot] = jt->channels[i] - MO_XROT;
				rot[n_rot++] = jt->first_channel + i;
			}
		if (n_rot != 3)
			continue;
		int order = mo_rot_order_from_axes(axes[0], axes[1], axes[2]);
		for (size_t f = first; f < m->n_frames; f++) {
			double a[3], b[3], ra[9], rb[9];

			for (int i = 0; i < 3; i++) {
				a[i] = mo_frame(orig, f)[rot[i]] * deg;
				b[i] = mo_frame(m, f)[rot[i]] * deg;
				if (f > first && fabs(mo_frame(m, f)[rot[i]] - mo_frame(m, f - 1)[rot[i]]) > 90)
					big++;
			}
			mo_euler_to_mat(order, a, ra);
			mo_euler_to_mat(order, b, rb);
			for (int k = 0; k < 9; k++)
				CHECK_NEAR(ra[k], rb[k], 1e-9);   /* a round trip through a matrix */
		}
		if (first)    /* the reference frame stays as it was */
			for (int i = 0; i < 3; i++)
				CHECK(mo_frame(m, 0)[rot[i]] == mo_frame(orig, 0)[rot[i]]);
	}
	return big;
}

static void real_files(void)
{
	static const struct { const char *name; bool ref; int max_big; } files[] = {
		{ "bvh/bandai1_walk_proud_001.bvh", false, 0 },     /* 70 wraps and flips */
		{ "bvh/bandai1_dance-short_normal_001.bvh", false, 10 },   /* 90-94 deg near gimbal lock */
		{ "bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh", true, 0 },
		{ "bvh/cmu_07_01_walk.bvh", true, 0 },
		{ "bvh/cmu_08_01_walk.bvh", true, 8 },   /* RThumb only: a noisy, near-degenerate joint */
		{ "bvh/cmu_131_02_mj_start-walk-stop.bvh", false, 60 },   /* 52, all RThumb */
		{ "bvh/cmu-ccrig_007_01_walk.bvh", false, 0 },   /* runs to +-570, no wraps */
	};

	for (size_t i = 0; i < sizeof(files) / sizeof(files[0]); i++) {
		struct mo_motion *orig, *m;
		size_t first;
		int big, wraps = 0;

		CHECK(mo_bvh_read(test_data_path(files[i].name), NULL, &orig) == 0);
		CHECK(tex_has_reference_frame(orig) == files[i].ref);
		first = files[i].ref;
		m = mo_motion_clone(orig);
		tex_make_continuous(m, first);
		for (int c = 0; c < m->n_channels; c++)
			for (size_t f = first + 1; tex_channel_is_rotation(m, c) && f < m->n_frames; f++)
				wraps += fabs(mo_frame(orig, f)[c] - mo_frame(orig, f - 1)[c]) > 180;
		big = check_continuous(orig, m, first);
		fprintf(stderr, "%s: %d wraps in the file, %d steps over 90 degrees after\n",
			files[i].name, wraps, big);
		CHECK(big <= files[i].max_big);
		mo_motion_destroy(m);
		mo_motion_destroy(orig);
	}
}

/* tex_quat_to_euler: the same rotation, in every order, on the branch nearest `near`. */
static void quat_to_euler(void)
{
	unsigned seed = 3;

	for (int order = 0; order < 6; order++)
		for (int t = 0; t < 2000; t++) {
			int axes[3];
			double a[3], near[3], q[4], r1[9], r2[9], out[3];

			for (int i = 0; i < 3; i++) {
				seed = seed * 1103515245u + 12345u;
				a[i] = ((seed >> 8) % 100000) / 100000.0 * 6.0 - 3.0;
				axes[i] = mo_rot_order_axis(order, i);
			}
			if (t % 4 == 0)
				a[1] = (t % 8 ? 1 : -1) * (M_PI / 2 - 1e-13);   /* gimbal lock */
			mo_euler_to_mat(order, a, r1);
			mo_quat_from_mat(r1, q);
			/* near: the angles themselves shifted by turns and slightly off */
			for (int i = 0; i < 3; i++)
				near[i] = a[i] + 2 * M_PI * ((t + i) % 3 - 1) + 0.01;
			tex_quat_to_euler(axes, q, near, out);
			mo_euler_to_mat(order, out, r2);
			for (int k = 0; k < 9; k++)
				CHECK_NEAR(r1[k], r2[k], 1e-9);   /* rounding; looser at gimbal lock */
			if (t % 4)   /* away from gimbal lock the nearest solution is a itself */
				for (int i = 0; i < 3; i++)
					CHECK_NEAR(out[i], near[i] - 0.01, 1e-7);
		}
}

int main(void)
{
	double x[400], truth[400];

	/* A spin of 3 turns, wrapped into [-180, 180) like a Bandai file. */
	for (int i = 0; i < 400; i++) {
		truth[i] = -170 + 2.7 * i + 20 * sin(0.1 * i);
		x[i] = truth[i];
	}
	tex_wrap180(x, 400, 1);
	for (int i = 0; i < 400; i++)
		CHECK(x[i] >= -180 && x[i] < 180);
	tex_unwrap(x, 400, 1);
	for (int i = 0; i < 400; i++)
		CHECK_NEAR(x[i], truth[i], 1e-9);   /* only the rounding of +-360 k */
	/* An unwrapped curve (the CC rig's +-800) is left as it is. */
	for (int i = 0; i < 400; i++)
		x[i] = 800 * sin(0.01 * i);
	tex_unwrap(x, 400, 1);
	for (int i = 0; i < 400; i++)
		CHECK(x[i] == 800 * sin(0.01 * i));
	/* Strided columns. */
	double cols[3 * 4] = { 0, 170, 5, 0, -175, 5, 0, 175, 5, 0, -170, 5 };
	tex_unwrap(cols + 1, 4, 3);
	CHECK(cols[1] == 170 && cols[4] == 185 && cols[7] == 175 && cols[10] == 190);
	CHECK(cols[0] == 0 && cols[2] == 5);

	struct mo_motion *m = one_joint(100);
	CHECK(!tex_channel_is_rotation(m, 0) && tex_channel_is_rotation(m, 3));
	for (size_t f = 0; f < 100; f++) {
		double *v = mo_frame(m, f);

		v[0] = 1000 * sin(0.1 * f);    /* positions may be anything */
		v[3] = 170 * sin(0.01 * f) + 0.5;   /* under 2 degrees a frame */
		v[4] = 10 + f * 0.3;
		v[5] = -3;
	}
	CHECK(tex_channel_is_wrapped(m, 3));
	mo_frame(m, 50)[3] = 181;
	CHECK(!tex_channel_is_wrapped(m, 3));
	CHECK(!tex_has_reference_frame(m));
	/* A T-pose in frame 0: whole numbers, far from frame 1. */
	double *v0 = mo_frame(m, 0);
	v0[3] = 0, v0[4] = -90, v0[5] = 21;
	CHECK(tex_has_reference_frame(m));
	/* Whole numbers that continue smoothly are a keyframe, not a reference pose. */
	v0[3] = round(mo_frame(m, 1)[3]), v0[4] = round(mo_frame(m, 1)[4]), v0[5] = -3;
	CHECK(!tex_has_reference_frame(m));
	mo_motion_destroy(m);
	quat_to_euler();
	real_files();
	return 0;
}
