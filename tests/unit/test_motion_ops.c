/* SPDX-License-Identifier: MIT */
/* ops: resampling and rotation-order conversion against motions whose answer is known.
 *
 * Resampling by an integer factor must land on the input frames; a rotation at constant
 * angular velocity must resample to the same constant-rate rotation at any rate (slerp is
 * exact there); wrapped input angles must not make the output spin. Reordering must keep
 * every joint's world transform (checked through mo_fk) and produce continuous angles. */
#include "motion/motion.h"

#include <math.h>
#include <string.h>

#include "tests/check.h"

#define DEG (M_PI / 180)

static unsigned long long rng_state = 0x2545f4914f6cdd1dULL;
static double uniform(double lo, double hi)
{
	rng_state ^= rng_state << 13;
	rng_state ^= rng_state >> 7;
	rng_state ^= rng_state << 17;
	return lo + (hi - lo) * (rng_state >> 11) * 0x1.0p-53;
}

static double mat_diff(const double a[9], const double b[9])
{
	double d = 0;

	for (int i = 0; i < 9; i++)
		d = fmax(d, fabs(a[i] - b[i]));
	return d;
}

/* A joint's local rotation in one frame, from its rotation channels in listed order. */
static void local_rot(const struct mo_motion *m, int joint, const double *values, double r[9])
{
	const struct mo_joint *j = &m->joints[joint];
	double e[9];

	mo_mat_identity(r);
	for (int c = 0; c < j->n_channels; c++) {
		if (j->channels[c] < MO_XROT)
			continue;
		mo_rot_axis(j->channels[c] - MO_XROT, values[j->first_channel + c] * DEG, e);
		mo_mat_mul(r, e, r);
	}
}

/* The value of a joint's channel (or NAN if it has none such). */
static double chan(const struct mo_motion *m, int joint, int channel, const double *values)
{
	const struct mo_joint *j = &m->joints[joint];

	for (int c = 0; c < j->n_channels; c++)
		if (j->channels[c] == channel)
			return values[j->first_channel + c];
	return NAN;
}

/* Hips (6 channels, rotations first), a YXZ joint, a Zrotation-only joint, an
 * Xrotation+Yrotation joint, a position-only joint and End Sites. */
static struct mo_motion *mixed_skeleton(void)
{
	struct mo_motion *m = mo_motion_create();
	const uint8_t hips[6] = {MO_ZROT, MO_XROT, MO_YROT, MO_XPOS, MO_YPOS, MO_ZPOS};
	const uint8_t yxz[3] = {MO_YROT, MO_XROT, MO_ZROT};
	const uint8_t z1[1] = {MO_ZROT};
	const uint8_t xy[2] = {MO_XROT, MO_YROT};
	const uint8_t slide[2] = {MO_YPOS, MO_XPOS};
	const double o0[3] = {0, 90, 0}, o1[3] = {0, 10, 1}, o2[3] = {5, 0, 0}, o3[3] = {0, 0, 7},
		     o4[3] = {1, 1, 1}, oe[3] = {0, 3, 0};

	mo_motion_add_joint(m, "Hips", -1, o0, hips, 6, false);
	mo_motion_add_joint(m, "Spine", 0, o1, yxz, 3, false);
	mo_motion_add_joint(m, "Arm", 1, o2, z1, 1, false);
	mo_motion_add_joint(m, "Hand", 2, o3, xy, 2, false);
	mo_motion_add_joint(m, "Hand_End", 3, oe, NULL, 0, true);
	mo_motion_add_joint(m, "Prop", 0, o4, slide, 2, false);
	mo_motion_add_joint(m, "Prop_End", 5, oe, NULL, 0, true);
	return m;
}

/* Smooth curves: every channel a sum of two sines with random amplitudes and phases,
 * large enough (up to +-300 degrees) that the angles pass 180 and wrap. */
static void fill_smooth(struct mo_motion *m, size_t n_frames, double amp)
{
	mo_motion_set_frames(m, n_frames);
	for (int c = 0; c < m->n_channels; c++) {
		double a1 = uniform(-amp, amp), a2 = uniform(-amp, amp) / 3;
		double w1 = uniform(0.5, 2), w2 = uniform(2, 5), p1 = uniform(0, 6),
		       p2 = uniform(0, 6);

		for (size_t f = 0; f < n_frames; f++) {
			double t = (double)f * m->frame_time;

			mo_frame(m, f)[c] = a1 * sin(w1 * t + p1) + a2 * sin(w2 * t + p2);
		}
	}
}

static void test_integer_factor(void)
{
	struct mo_motion *m = mixed_skeleton();
	struct mo_motion *r;

	m->frame_time = 1.0 / 120;
	fill_smooth(m, 481, 300);
	r = mo_motion_resample(m, 1.0 / 30);
	CHECK(r);
	/* 480 intervals of 1/120 s = 4 s = 120 intervals of 1/30 s. */
	CHECK(r->n_frames == 121);
	CHECK(r->frame_time == 1.0 / 30);
	CHECK(r->n_joints == m->n_joints && r->n_channels == m->n_channels);
	for (size_t k = 0; k < r->n_frames; k++) {
		const double *in = mo_frame(m, 4 * k), *out = mo_frame(r, k);

		for (int j = 0; j < m->n_joints; j++) {
			double ra[9], rb[9];

			local_rot(m, j, in, ra);
			local_rot(r, j, out, rb);
			/* The same rotation through a quaternion round trip: ~1e-15. */
			CHECK(mat_diff(ra, rb) < 1e-9);
			for (int ch = MO_XPOS; ch <= MO_ZPOS; ch++) {
				double a = chan(m, j, ch, in), b = chan(r, j, ch, out);

				CHECK(isnan(a) == isnan(b));
				if (!isnan(a))
					CHECK_NEAR(a, b, 1e-9);
			}
		}
	}
	mo_motion_destroy(r);

	/* Frame times as files print them (.0083333 for 120 fps, 0.016667 for 60 fps) are
	 * rounded by up to 2e-5: the nominal ratio still picks exact input frames, and 317
	 * frames at 120 fps are 80 at 30 fps, not 79. */
	{
		const double fts[2][2] = {{0.0083333, 1.0 / 30}, {0.0333333, 0.016667}};

		for (int i = 0; i < 2; i++) {
			struct mo_motion *c = mo_motion_clone(m);
			double step = i == 0 ? 4 : 0.5;

			c->frame_time = fts[i][0];
			mo_motion_set_frames(c, 317);
			r = mo_motion_resample(c, fts[i][1]);
			CHECK(r && r->n_frames == (i == 0 ? 80u : 633u));
			for (size_t k = 0; k < r->n_frames; k++) {
				double s = (double)k * step;
				size_t src = (size_t)s;

				if (s != (double)src)
					continue;
				for (int j = 0; j < m->n_joints; j++) {
					double ra[9], rb[9];

					local_rot(c, j, mo_frame(c, src), ra);
					local_rot(r, j, mo_frame(r, k), rb);
					CHECK(mat_diff(ra, rb) < 1e-9);
				}
			}
			mo_motion_destroy(r);
			mo_motion_destroy(c);
		}
	}

	/* Nothing to do, no frames, one frame, a bad frame time. */
	r = mo_motion_resample(m, m->frame_time);
	CHECK(r && r->n_frames == m->n_frames);
	for (size_t i = 0; i < m->n_frames * (size_t)m->n_channels; i++) {
		/* Rotations pass a quaternion round trip but near = the input frame keeps
		 * them on the input's own branch. */
		CHECK_NEAR(r->values[i], m->values[i], 1e-9);
	}
	mo_motion_destroy(r);
	mo_motion_set_frames(m, 1);
	r = mo_motion_resample(m, 0.5);
	CHECK(r && r->n_frames == 1 && r->frame_time == 0.5);
	mo_motion_destroy(r);
	mo_motion_set_frames(m, 0);
	r = mo_motion_resample(m, 0.5);
	CHECK(r && r->n_frames == 0 && r->n_joints == m->n_joints);
	mo_motion_destroy(r);
	CHECK(mo_motion_resample(m, 0) == NULL);
	CHECK(mo_motion_resample(m, -1) == NULL);
	CHECK(mo_motion_resample(m, NAN) == NULL);
	mo_motion_destroy(m);
}

/* R0 * rotation by angle about u, written independently of the resampler. */
static void constant_rate(const double r0[9], const double u[3], double angle, double r[9])
{
	double e[9];

	mo_axis_angle_to_mat(u, angle, e);
	mo_mat_mul(r0, e, r);
}

static void test_constant_rate(void)
{
	/* The root turns at 100 deg/s about a skew body axis and moves at constant
	 * velocity; recorded at 10 fps, resampled to 20 fps (the midpoints) and to 24 fps
	 * (no common frames but the first): both are the same constant-rate motion. */
	const double u[3] = {0.3, -0.5, 0.8}, a0[3] = {0.4, -0.2, 1.1}, vel[3] = {3, -1, 0.5};
	const uint8_t ch[6] = {MO_XPOS, MO_YPOS, MO_ZPOS, MO_YROT, MO_ZROT, MO_XROT};
	const double zero[3] = {0, 0, 0}, off[3] = {0, 4, 0};
	const double rates[2] = {20, 24};
	const double omega = 100 * DEG;
	struct mo_motion *m = mo_motion_create();
	double r0[9];

	mo_motion_add_joint(m, "Root", -1, zero, ch, 6, false);
	mo_motion_add_joint(m, "Root_End", 0, off, NULL, 0, true);
	m->frame_time = 0.1;
	mo_motion_set_frames(m, 31);
	mo_euler_to_mat(MO_ORDER_YZX, a0, r0);
	for (size_t f = 0; f < m->n_frames; f++) {
		double t = (double)f * 0.1, r[9], ang[3], *v = mo_frame(m, f);

		constant_rate(r0, u, omega * t, r);
		/* Stored wrapped into (-180, 180]: the principal solution every frame. */
		mo_mat_to_euler(MO_ORDER_YZX, r, NULL, ang);
		for (int i = 0; i < 3; i++) {
			v[i] = vel[i] * t;
			v[3 + i] = ang[i] / DEG;
		}
	}
	for (int k = 0; k < 2; k++) {
		struct mo_motion *r = mo_motion_resample(m, 1 / rates[k]);

		CHECK(r);
		/* 3 s: 61 frames at 20 fps, 73 at 24 fps. */
		CHECK(r->n_frames == (k == 0 ? 61u : 73u));
		for (size_t f = 0; f < r->n_frames; f++) {
			double t = (double)f / rates[k], ref[9], got[9];
			const double *v = mo_frame(r, f);

			constant_rate(r0, u, omega * t, ref);
			local_rot(r, 0, v, got);
			/* Slerp of a constant-rate rotation is exact; rounding only. */
			CHECK(mat_diff(ref, got) < 1e-9);
			for (int i = 0; i < 3; i++)
				CHECK_NEAR(v[i], vel[i] * t, 1e-9);
			if (f > 0) /* 100 deg/s at >= 20 fps: no channel moves 30 deg per frame */
				for (int i = 3; i < 6; i++)
					CHECK(fabs(v[i] - mo_frame(r, f - 1)[i]) < 30);
		}
		mo_motion_destroy(r);
	}
	mo_motion_destroy(m);
}

static void test_wrapped_input(void)
{
	/* Z turns at 8 degrees per frame from 170, stored wrapped into [-180, 180) on a
	 * ZXY joint and on a Zrotation-only joint; resampled 4x finer the output climbs
	 * 2 degrees per frame, unwrapped (170, 172, ..., 186, ...), with no 360 spin. */
	const uint8_t zxy[3] = {MO_ZROT, MO_XROT, MO_YROT}, z1[1] = {MO_ZROT};
	const double zero[3] = {0, 0, 0};
	struct mo_motion *m = mo_motion_create();
	struct mo_motion *r, *orig;

	mo_motion_add_joint(m, "A", -1, zero, zxy, 3, false);
	mo_motion_add_joint(m, "B", 0, zero, z1, 1, false);
	m->frame_time = 0.04;
	mo_motion_set_frames(m, 60);
	for (size_t f = 0; f < m->n_frames; f++) {
		double z = 170 + 8.0 * (double)f;

		z -= 360 * floor((z + 180) / 360);
		mo_frame(m, f)[0] = z;
		mo_frame(m, f)[3] = z;
	}
	CHECK(mo_frame(m, 2)[0] == -174); /* the input does wrap */
	r = mo_motion_resample(m, 0.01);
	CHECK(r && r->n_frames == 237); /* 59 * 4 + 1 */
	for (size_t f = 0; f < r->n_frames; f++) {
		const double *v = mo_frame(r, f);

		CHECK_NEAR(v[0], 170 + 2.0 * (double)f, 1e-9);
		CHECK_NEAR(v[1], 0, 1e-9);
		CHECK_NEAR(v[2], 0, 1e-9);
		CHECK_NEAR(v[3], 170 + 2.0 * (double)f, 1e-9);
	}
	mo_motion_destroy(r);
	mo_motion_destroy(m);

	/* Smooth random motion (up to +-400 degrees, so unwrapped well beyond 180) stored
	 * wrapped into [-180, 180) on every rotation channel, resampled to 3x the rate:
	 * every third output frame must be the original unwrapped curve, shifted on each
	 * channel by one fixed multiple of 360 (fixed by frame 0); a spin anywhere would
	 * change that multiple. The middle angles of the three-axis joints are kept within
	 * 60 degrees, so the curves stay clear of gimbal lock, where the branch is free. */
	m = mixed_skeleton();
	m->frame_time = 1.0 / 30;
	fill_smooth(m, 300, 300);
	for (int j = 0; j < 2; j++) /* Hips and Spine: the middle rotation */
		for (size_t f = 0; f < m->n_frames; f++)
			mo_frame(m, f)[m->joints[j].first_channel + 1] *= 0.15;
	orig = mo_motion_clone(m);
	for (size_t f = 0; f < m->n_frames; f++)
		for (int j = 0; j < m->n_joints; j++)
			for (int c = 0; c < m->joints[j].n_channels; c++)
				if (m->joints[j].channels[c] >= MO_XROT) {
					double *x = &mo_frame(m, f)[m->joints[j].first_channel + c];

					*x -= 360 * floor((*x + 180) / 360);
				}
	r = mo_motion_resample(m, 1.0 / 90);
	CHECK(r && r->n_frames == 3 * (m->n_frames - 1) + 1);
	for (int c = 0; c < r->n_channels; c++) {
		double shift = mo_frame(r, 0)[c] - mo_frame(orig, 0)[c];

		CHECK_NEAR(shift, 360 * round(shift / 360), 1e-9);
		for (size_t f = 0; f < orig->n_frames; f++)
			CHECK_NEAR(mo_frame(r, 3 * f)[c] - mo_frame(orig, f)[c], shift, 1e-9);
	}
	mo_motion_destroy(orig);
	mo_motion_destroy(r);
	mo_motion_destroy(m);
}

static void test_reorder(void)
{
	for (int o = 0; o < 6; o++) {
		struct mo_motion *m = mixed_skeleton();
		struct mo_motion *r;
		struct mo_xform wa[16], wb[16];
		double scale;

		m->frame_time = 1.0 / 60;
		fill_smooth(m, 200, 400);
		r = mo_motion_reorder(m, o);
		CHECK(r && r->n_frames == m->n_frames && r->n_joints == m->n_joints);
		CHECK(r->frame_time == m->frame_time);
		/* Layout: positions first (in their old relative order), then the order's
		 * three rotations on every joint that rotates; others untouched. */
		for (int j = 0; j < m->n_joints; j++) {
			const struct mo_joint *a = &m->joints[j], *b = &r->joints[j];
			int n_pos = 0, n_rot = 0;

			CHECK(!strcmp(a->name, b->name) && a->parent == b->parent);
			CHECK(a->end_site == b->end_site &&
			      !memcmp(a->offset, b->offset, sizeof(a->offset)));
			for (int c = 0; c < a->n_channels; c++) {
				if (a->channels[c] <= MO_ZPOS)
					CHECK(b->channels[n_pos++] == a->channels[c]);
				else
					n_rot++;
			}
			CHECK(b->n_channels == n_pos + (n_rot ? 3 : 0));
			for (int i = 0; n_rot && i < 3; i++)
				CHECK(b->channels[n_pos + i] == MO_XROT + mo_rot_order_axis(o, i));
		}
		scale = mo_skeleton_size(m);
		for (size_t f = 0; f < m->n_frames; f++) {
			mo_fk(m, mo_frame(m, f), wa);
			mo_fk(r, mo_frame(r, f), wb);
			for (int j = 0; j < m->n_joints; j++) {
				/* Positions of size ~100: rounding well below 1e-9. */
				for (int k = 0; k < 3; k++)
					CHECK_NEAR(wa[j].t[k], wb[j].t[k], 1e-9);
				CHECK(mat_diff(wa[j].r, wb[j].r) < 1e-9);
			}
		}
		CHECK(scale > 0);
		mo_motion_destroy(r);
		mo_motion_destroy(m);
	}

	/* Random (not smooth) angles anywhere, gimbal lock included: the same world
	 * transforms. */
	for (int o = 0; o < 6; o++) {
		struct mo_motion *m = mixed_skeleton();
		struct mo_motion *r;
		struct mo_xform wa[16], wb[16];

		mo_motion_set_frames(m, 300);
		for (size_t i = 0; i < m->n_frames * (size_t)m->n_channels; i++)
			m->values[i] = i % 7 == 0 ? 90 * (int)uniform(-4, 4) : uniform(-720, 720);
		r = mo_motion_reorder(m, o);
		for (size_t f = 0; f < m->n_frames; f++) {
			mo_fk(m, mo_frame(m, f), wa);
			mo_fk(r, mo_frame(r, f), wb);
			for (int j = 0; j < m->n_joints; j++) {
				for (int k = 0; k < 3; k++)
					CHECK_NEAR(wa[j].t[k], wb[j].t[k], 1e-9);
				CHECK(mat_diff(wa[j].r, wb[j].r) < 1e-9);
			}
		}
		mo_motion_destroy(r);
		mo_motion_destroy(m);
	}
}

static void test_reorder_continuity(void)
{
	/* A ZXY joint spinning two full turns about Z with small X/Y wobble, converted to
	 * each order: the angles stay continuous (no frame-to-frame jump beyond what the
	 * motion itself does), the spin accumulates instead of wrapping, and the matrices
	 * agree. Converting back to ZXY returns the input angles themselves. */
	const uint8_t zxy[3] = {MO_ZROT, MO_XROT, MO_YROT}, x1[1] = {MO_XROT};
	const double zero[3] = {0, 0, 0};

	for (int o = 0; o < 6; o++) {
		struct mo_motion *m = mo_motion_create();
		struct mo_motion *r, *back;

		mo_motion_add_joint(m, "J", -1, zero, zxy, 3, false);
		mo_motion_add_joint(m, "K", 0, zero, x1, 1, false);
		mo_motion_set_frames(m, 721);
		for (size_t f = 0; f < m->n_frames; f++) {
			double *v = mo_frame(m, f);

			v[0] = (double)f; /* 0 .. 720 degrees */
			v[1] = 20 * sin((double)f * 0.05);
			v[2] = 15 * cos((double)f * 0.03) - 15;
			v[3] = 30 + 200 * sin((double)f * 0.01); /* beyond 180 */
		}
		r = mo_motion_reorder(m, o);
		for (size_t f = 0; f < r->n_frames; f++) {
			double ra[9], rb[9];

			local_rot(m, 0, mo_frame(m, f), ra);
			local_rot(r, 0, mo_frame(r, f), rb);
			CHECK(mat_diff(ra, rb) < 1e-9);
			local_rot(m, 1, mo_frame(m, f), ra);
			local_rot(r, 1, mo_frame(r, f), rb);
			CHECK(mat_diff(ra, rb) < 1e-9);
			/* About 1 degree of rotation per frame; away from gimbal lock (the
			 * tilt stays under 35 degrees) no angle moves more than a few. Orders
			 * with Z in the middle pass through gimbal lock at every quarter of
			 * the Z spin, where the outer angles must swing: not checked there. */
			bool z_middle = mo_rot_order_axis(o, 1) == 2;

			for (int c = 0; f > 0 && !z_middle && c < r->n_channels; c++)
				CHECK(fabs(mo_frame(r, f)[c] - mo_frame(r, f - 1)[c]) < 5);
		}
		/* K (Xrotation only) is padded to three channels: the X angle carries the
		 * whole rotation, the others stay 0. */
		for (size_t f = 0; f < r->n_frames; f++)
			for (int i = 0; i < 3; i++) {
				double v = mo_frame(r, f)[3 + i];

				if (mo_rot_order_axis(o, i) == 0)
					CHECK_NEAR(v, mo_frame(m, f)[3], 1e-9);
				else
					CHECK_NEAR(v, 0, 1e-9);
			}
		back = mo_motion_reorder(r, MO_ORDER_ZXY);
		for (size_t f = 0; f < m->n_frames; f++)
			for (int c = 0; c < 3; c++)
				CHECK_NEAR(mo_frame(back, f)[c], mo_frame(m, f)[c], 1e-9);
		/* The two full turns about Z accumulate rather than wrap: exactly 720 in the
		 * input's own order, and within the tilt (< 40 degrees) of it in the other
		 * order that starts with Z. */
		if (o == MO_ORDER_ZXY)
			CHECK_NEAR(mo_frame(r, 720)[0], 720, 1e-9);
		if (o == MO_ORDER_ZYX)
			CHECK_NEAR(mo_frame(r, 720)[0], 720, 40);
		mo_motion_destroy(back);
		mo_motion_destroy(r);
		mo_motion_destroy(m);
	}
}

static void test_odd_layouts(void)
{
	/* A joint built by hand with a repeated position channel (the later one counts in
	 * FK) and a repeated rotation axis (Z X Z): reordering keeps one X position and
	 * three rotations with the same world transform; resampling by 2 keeps the
	 * input frames (those joints interpolate per channel). A bad order is refused. */
	const uint8_t odd[5] = {MO_XPOS, MO_ZROT, MO_XPOS, MO_XROT, MO_ZROT};
	const double off[3] = {1, 2, 3}, oe[3] = {0, 5, 0};
	struct mo_motion *m = mo_motion_create();
	struct mo_motion *r;
	struct mo_xform wa[2], wb[2];

	mo_motion_add_joint(m, "Odd", -1, off, odd, 5, false);
	mo_motion_add_joint(m, "Odd_End", 0, oe, NULL, 0, true);
	mo_motion_set_frames(m, 50);
	for (size_t i = 0; i < 50 * 5; i++)
		m->values[i] = uniform(-200, 200);
	for (int o = 0; o < 6; o++) {
		r = mo_motion_reorder(m, o);
		CHECK(r && r->joints[0].n_channels == 4 && r->joints[0].channels[0] == MO_XPOS);
		for (size_t f = 0; f < m->n_frames; f++) {
			mo_fk(m, mo_frame(m, f), wa);
			mo_fk(r, mo_frame(r, f), wb);
			CHECK_NEAR(mo_frame(r, f)[0], mo_frame(m, f)[2], 0);
			for (int j = 0; j < 2; j++) {
				for (int k = 0; k < 3; k++)
					CHECK_NEAR(wa[j].t[k], wb[j].t[k], 1e-9);
				CHECK(mat_diff(wa[j].r, wb[j].r) < 1e-9);
			}
		}
		mo_motion_destroy(r);
	}
	CHECK(mo_motion_reorder(m, (enum mo_rot_order)6) == NULL);
	r = mo_motion_resample(m, 2 * m->frame_time);
	CHECK(r && r->n_frames == 25);
	for (size_t f = 0; f < r->n_frames; f++) {
		double ra[9], rb[9];

		local_rot(m, 0, mo_frame(m, 2 * f), ra);
		local_rot(r, 0, mo_frame(r, f), rb);
		CHECK(mat_diff(ra, rb) < 1e-9);
	}
	mo_motion_destroy(r);
	mo_motion_destroy(m);
}

int main(void)
{
	test_odd_layouts();
	test_integer_factor();
	test_constant_rate();
	test_wrapped_input();
	test_reorder();
	test_reorder_continuity();
	return 0;
}
