/* SPDX-License-Identifier: MIT */
/* rot: Euler orders, axis-angle, quaternions and twists against hand-derived answers.
 *
 * The references here are written independently of mo_rot.c: elementary rotations spelled
 * out from cos/sin, quaternions from the half-angle formula, the twist exponential from a
 * Taylor series of the 4x4 matrix, and points moved by hand. Round trips then tie the
 * inverses (mat -> Euler, rotvec, quaternion, twist log) to those references. */
#include "motion/rot.h"

#include <math.h>
#include <string.h>

#include "tests/check.h"

#define DEG (M_PI / 180)

/* A fixed-seed generator so a failure reproduces (xorshift64*). */
static unsigned long long rng_state = 0x9e3779b97f4a7c15ULL;
static double uniform(double lo, double hi)
{
	rng_state ^= rng_state >> 12;
	rng_state ^= rng_state << 25;
	rng_state ^= rng_state >> 27;
	return lo + (hi - lo) * ((rng_state * 2685821657736338717ULL) >> 11) * 0x1.0p-53;
}

/* The three elementary rotations written out (right-handed, x' = R x). */
static void ref_axis(int axis, double a, double r[9])
{
	double c = cos(a), s = sin(a);
	double rx[9] = {1, 0, 0, 0, c, -s, 0, s, c};
	double ry[9] = {c, 0, s, 0, 1, 0, -s, 0, c};
	double rz[9] = {c, -s, 0, s, c, 0, 0, 0, 1};

	memcpy(r, axis == 0 ? rx : axis == 1 ? ry : rz, sizeof(rx));
}

static void ref_mul(const double a[9], const double b[9], double o[9])
{
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			o[3 * i + j] = 0;
			for (int k = 0; k < 3; k++)
				o[3 * i + j] += a[3 * i + k] * b[3 * k + j];
		}
}

static double mat_diff(const double a[9], const double b[9])
{
	double d = 0;

	for (int i = 0; i < 9; i++)
		d = fmax(d, fabs(a[i] - b[i]));
	return d;
}

static void check_rotation(const double r[9])
{
	double rt[9], p[9], id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
	double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
		     r[2] * (r[3] * r[7] - r[4] * r[6]);

	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			rt[3 * i + j] = r[3 * j + i];
	ref_mul(r, rt, p);
	/* A few products of unit-size terms: rounding stays near 1e-15. */
	CHECK(mat_diff(p, id) < 1e-12);
	CHECK_NEAR(det, 1.0, 1e-12);
}

static void check_vec(const double a[3], double x, double y, double z, double tol)
{
	CHECK_NEAR(a[0], x, tol);
	CHECK_NEAR(a[1], y, tol);
	CHECK_NEAR(a[2], z, tol);
}

static void test_orders(void)
{
	for (int o = 0; o < 6; o++) {
		const char *name = mo_rot_order_name(o);
		char lower[4] = {(char)(name[0] + 32), (char)(name[1] + 32), (char)(name[2] + 32),
				 0};

		CHECK(mo_rot_order_parse(name) == o);
		CHECK(mo_rot_order_parse(lower) == o);
		CHECK(mo_rot_order_from_axes(mo_rot_order_axis(o, 0), mo_rot_order_axis(o, 1),
					     mo_rot_order_axis(o, 2)) == o);
		for (int i = 0; i < 3; i++)
			CHECK(mo_rot_order_axis(o, i) == name[i] - 'X');
	}
	CHECK(mo_rot_order_parse("XXY") == -1);
	CHECK(mo_rot_order_parse("XY") == -1);
	CHECK(mo_rot_order_from_axes(0, 0, 1) == -1);
}

static void test_single_axis_by_hand(void)
{
	double r[9], v[3];
	const double x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, z[3] = {0, 0, 1};
	const double a90[3] = {90 * DEG, 0, 0};

	/* Right-handed quarter turns: Rz x = y, Rx y = z, Ry z = x. cos(pi/2) is 6e-17. */
	mo_rot_axis(2, 90 * DEG, r);
	mo_mat_vec(r, x, v);
	check_vec(v, 0, 1, 0, 1e-15);
	mo_rot_axis(0, 90 * DEG, r);
	mo_mat_vec(r, y, v);
	check_vec(v, 0, 0, 1, 1e-15);
	mo_rot_axis(1, 90 * DEG, r);
	mo_mat_vec(r, z, v);
	check_vec(v, 1, 0, 0, 1e-15);
	mo_rot_axis(1, 90 * DEG, r);
	mo_mat_vec(r, x, v);
	check_vec(v, 0, 0, -1, 1e-15);

	/* The first listed angle alone is that axis' rotation. */
	mo_euler_to_mat(MO_ORDER_ZXY, a90, r);
	mo_mat_vec(r, x, v);
	check_vec(v, 0, 1, 0, 1e-15);

	/* ZXY (90, 90, 0) = Rz(90) Rx(90): x stays x under Rx, then goes to y;
	 * y goes to z under Rx, which Rz keeps. ZYX (90, 90, 0) = Rz(90) Ry(90): x goes to
	 * -z under Ry, which Rz keeps; y stays y under Ry, then goes to -x. */
	{
		const double ang[3] = {90 * DEG, 90 * DEG, 0};

		mo_euler_to_mat(MO_ORDER_ZXY, ang, r);
		mo_mat_vec(r, x, v);
		check_vec(v, 0, 1, 0, 1e-15);
		mo_mat_vec(r, y, v);
		check_vec(v, 0, 0, 1, 1e-15);
		mo_euler_to_mat(MO_ORDER_ZYX, ang, r);
		mo_mat_vec(r, x, v);
		check_vec(v, 0, 0, -1, 1e-15);
		mo_mat_vec(r, y, v);
		check_vec(v, -1, 0, 0, 1e-15);
	}
}

static void test_euler_vs_reference(void)
{
	for (int n = 0; n < 200; n++) {
		for (int o = 0; o < 6; o++) {
			double ang[3] = {uniform(-4, 4), uniform(-4, 4), uniform(-4, 4)};
			double r[9], a[9], b[9], c[9], ab[9], ref[9];

			mo_euler_to_mat(o, ang, r);
			ref_axis(mo_rot_order_axis(o, 0), ang[0], a);
			ref_axis(mo_rot_order_axis(o, 1), ang[1], b);
			ref_axis(mo_rot_order_axis(o, 2), ang[2], c);
			ref_mul(a, b, ab);
			ref_mul(ab, c, ref);
			CHECK(mat_diff(r, ref) < 1e-14);
			check_rotation(r);
		}
	}
}

static void test_euler_round_trip(void)
{
	for (int n = 0; n < 500; n++) {
		for (int o = 0; o < 6; o++) {
			/* Principal range: first/last in (-pi, pi), middle in (-pi/2, pi/2). */
			double ang[3] = {uniform(-M_PI, M_PI), uniform(-1.5, 1.5),
					 uniform(-M_PI, M_PI)};
			double r[9], back[3], r2[9];

			mo_euler_to_mat(o, ang, r);
			mo_mat_to_euler(o, r, NULL, back);
			/* Away from gimbal lock (|middle| <= 1.5 rad, cos >= 0.07) angles are
			 * recovered to rounding amplified by at most 1/cos = 14. */
			for (int i = 0; i < 3; i++)
				CHECK_NEAR(back[i], ang[i], 1e-12);
			mo_euler_to_mat(o, back, r2);
			CHECK(mat_diff(r, r2) < 1e-14);
		}
	}
}

static void test_gimbal_lock(void)
{
	for (int n = 0; n < 200; n++) {
		for (int o = 0; o < 6; o++) {
			double sign = n % 2 ? -1 : 1;
			/* Exactly at lock, and 1e-9 / 1e-13 rad short of it, where the first angle
			 * is ill-conditioned but the matrix must still come back. */
			double eps[] = {0, 1e-13, 1e-9};
			double e = eps[n % 3];
			double ang[3] = {uniform(-M_PI, M_PI), sign * (M_PI / 2 - e),
					 uniform(-M_PI, M_PI)};
			double r[9], back[3], r2[9], near[3] = {0.3, 1.0, -2.0};

			mo_euler_to_mat(o, ang, r);
			mo_mat_to_euler(o, r, NULL, back);
			mo_euler_to_mat(o, back, r2);
			/* Compare matrices, not angles: at lock only a -+ c is defined. */
			CHECK(mat_diff(r, r2) < 1e-12);
			CHECK(fabs(back[1]) <= M_PI / 2 + 1e-12);
			if (e == 0)
				CHECK(back[0] == 0);
			mo_mat_to_euler(o, r, near, back);
			mo_euler_to_mat(o, back, r2);
			CHECK(mat_diff(r, r2) < 1e-12);
			if (e == 0)
				CHECK(back[0] == near[0]); /* lock: first angle from near */
			for (int i = 1; i < 3; i++)
				CHECK(fabs(back[i] - near[i]) <= M_PI + 1e-12);
		}
	}
}

static void test_near(void)
{
	for (int n = 0; n < 1000; n++) {
		for (int o = 0; o < 6; o++) {
			double ang[3] = {uniform(-10, 10), uniform(-10, 10), uniform(-10, 10)};
			double near[3] = {uniform(-20, 20), uniform(-20, 20), uniform(-20, 20)};
			double r[9], back[3], r2[9];

			mo_euler_to_mat(o, ang, r);
			mo_mat_to_euler(o, r, near, back);
			mo_euler_to_mat(o, back, r2);
			CHECK(mat_diff(r, r2) < 1e-13);
			/* Each component is the 2*pi shift closest to near. */
			for (int i = 0; i < 3; i++)
				CHECK(fabs(back[i] - near[i]) <= M_PI + 1e-12);
			/* With near equal to a solution, that solution comes back (unwrapped
			 * angles far beyond +-180 degrees included). */
			mo_mat_to_euler(o, r, ang, back);
			for (int i = 0; i < 3; i++)
				CHECK_NEAR(back[i], ang[i], 1e-9);
		}
	}

	/* A curve that spins three and a half turns about its first axis, with a wobble on
	 * the other two, decoded frame by frame with near = the previous frame: comes back
	 * unwrapped (1260 degrees at the end), not folded into +-180. */
	for (int o = 0; o < 6; o++) {
		double prev[3] = {0, 0, 0};

		for (int f = 0; f <= 700; f++) {
			double t = f / 700.0;
			double ang[3] = {1260 * DEG * t, 0.4 * sin(9 * t), -0.7 * cos(5 * t) + 0.7};
			double r[9], back[3];

			mo_euler_to_mat(o, ang, r);
			mo_mat_to_euler(o, r, prev, back);
			for (int i = 0; i < 3; i++)
				CHECK_NEAR(back[i], ang[i], 1e-9);
			memcpy(prev, back, sizeof(prev));
		}
		CHECK_NEAR(prev[0], 1260 * DEG, 1e-9);
	}
}

static void test_axis_angle(void)
{
	const double diag[3] = {2, 2, 2}, zero[3] = {0, 0, 0};
	const double x[3] = {1, 0, 0}, y[3] = {0, 1, 0};
	double r[9], v[3], id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

	/* 120 degrees about (1,1,1) (any length) permutes the axes: x -> y -> z -> x. */
	mo_axis_angle_to_mat(diag, 120 * DEG, r);
	mo_mat_vec(r, x, v);
	check_vec(v, 0, 1, 0, 1e-15);
	mo_mat_vec(r, y, v);
	check_vec(v, 0, 0, 1, 1e-15);
	check_rotation(r);
	mo_axis_angle_to_mat(zero, 1.0, r);
	CHECK(mat_diff(r, id) == 0);

	/* Any axis against the single-axis references. */
	for (int axis = 0; axis < 3; axis++) {
		double u[3] = {0, 0, 0}, ref[9];

		u[axis] = 0.5;
		mo_axis_angle_to_mat(u, 0.77, r);
		ref_axis(axis, 0.77, ref);
		CHECK(mat_diff(r, ref) < 1e-15);
	}
}

/* Angle (radians) of the relative rotation between two matrices. */
static double angle_between(const double a[9], const double b[9])
{
	double at[9], p[9], tr;

	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			at[3 * i + j] = a[3 * j + i];
	ref_mul(at, b, p);
	tr = (p[0] + p[4] + p[8] - 1) / 2;
	return acos(fmax(-1, fmin(1, tr)));
}

static void test_rotvec(void)
{
	/* Angles near 0 (down to 1e-12) and near pi (down to pi - 1e-10), and random. */
	const double special[] = {0, 1e-12, 1e-8,	 1e-5,	      1e-3,	   0.5,
				  2, 3,	    M_PI - 1e-4, M_PI - 1e-7, M_PI - 1e-10};
	int n_special = (int)(sizeof(special) / sizeof(special[0]));

	for (int n = 0; n < 2000; n++) {
		double u[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
		double len = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
		double th = n < n_special * 20 ? special[n % n_special] : uniform(0, M_PI);
		double rv[3], back[3], r[9], r2[9], ref[9];

		for (int i = 0; i < 3; i++)
			rv[i] = u[i] / len * th;
		mo_rotvec_to_mat(rv, r);
		check_rotation(r);
		mo_axis_angle_to_mat(u, th, ref);
		CHECK(mat_diff(r, ref) < 1e-15);
		mo_mat_to_rotvec(r, back);
		/* The rotation vector is defined to rounding of the matrix (1e-16) at every
		 * angle below pi; a few operations amplify that a little. */
		for (int i = 0; i < 3; i++)
			CHECK_NEAR(back[i], rv[i], 1e-14);
		mo_rotvec_to_mat(back, r2);
		CHECK(mat_diff(r, r2) < 1e-15);
	}

	/* Exactly pi: the axis sign is free, the matrix is not. */
	for (int axis = 0; axis < 3; axis++) {
		double r[9], rv[3], r2[9];

		ref_axis(axis, M_PI, r);
		mo_mat_to_rotvec(r, rv);
		CHECK_NEAR(fabs(rv[axis]), M_PI, 1e-15);
		mo_rotvec_to_mat(rv, r2);
		CHECK(mat_diff(r, r2) < 1e-15);
	}
	{
		const double u[3] = {1, -2, 0.5};
		double r[9], rv[3], r2[9];

		mo_axis_angle_to_mat(u, M_PI, r);
		mo_mat_to_rotvec(r, rv);
		CHECK_NEAR(sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]), M_PI, 1e-14);
		mo_rotvec_to_mat(rv, r2);
		CHECK(mat_diff(r, r2) < 1e-14);
	}
}

/* Quaternion of a rotation by th about unit u, from the half-angle formula. */
static void ref_quat(const double u[3], double th, double q[4])
{
	double n = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);

	q[0] = cos(th / 2);
	for (int i = 0; i < 3; i++)
		q[i + 1] = sin(th / 2) * u[i] / n;
}

static void test_quat(void)
{
	const double z[3] = {0, 0, 1};
	double q[4], r[9];

	/* Rz(90) is (cos 45, 0, 0, sin 45). */
	mo_rot_axis(2, 90 * DEG, r);
	mo_quat_from_mat(r, q);
	CHECK_NEAR(q[0], sqrt(0.5), 1e-15);
	CHECK_NEAR(q[1], 0, 1e-15);
	CHECK_NEAR(q[2], 0, 1e-15);
	CHECK_NEAR(q[3], sqrt(0.5), 1e-15);
	(void)z;

	for (int n = 0; n < 2000; n++) {
		double u[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
		/* Angles in (0, 2pi): beyond pi the w >= 0 form is the negated quaternion.
		 * A few near 0, pi and 2pi where the Shepperd branch changes. */
		const double special[] = {1e-9, M_PI - 1e-9, M_PI, M_PI + 1e-9, 2 * M_PI - 1e-9};
		double th = n < 50 ? special[n % 5] : uniform(0, 2 * M_PI);
		double ref[4], r2[9], rr[9];

		ref_quat(u, th, ref);
		if (ref[0] < 0)
			for (int i = 0; i < 4; i++)
				ref[i] = -ref[i];
		mo_axis_angle_to_mat(u, th, rr);
		mo_quat_from_mat(rr, q);
		CHECK(q[0] >= 0);
		if (ref[0] > 1e-6) /* at w = 0 the sign is free */
			for (int i = 0; i < 4; i++)
				CHECK_NEAR(q[i], ref[i], 1e-15);
		mo_quat_to_mat(ref, r2);
		check_rotation(r2);
		CHECK(mat_diff(r2, rr) < 4e-15);
		mo_quat_to_mat(q, r2);
		CHECK(mat_diff(r2, rr) < 4e-15);
	}
}

static void test_slerp(void)
{
	for (int n = 0; n < 1000; n++) {
		double u[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
		double w[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
		double th = n < 100 ? 1e-9 * n : uniform(0, M_PI);
		double a[4], d[4], b[4], mid[4], ref_mid[4], out[4], ra[9], rb[9], rm[9], rd[9];
		double t = uniform(0, 1);

		/* b = a * d with d a rotation by th about u: slerp(a, b, t) = a * d(t th). */
		ref_quat(w, uniform(0, 2 * M_PI), a);
		ref_quat(u, th, d);
		mo_quat_to_mat(a, ra);
		mo_quat_to_mat(d, rd);
		ref_mul(ra, rd, rb);
		mo_quat_from_mat(rb, b);

		mo_quat_slerp(a, b, 0, out);
		mo_quat_to_mat(out, rm);
		CHECK(mat_diff(rm, ra) < 1e-15);
		mo_quat_slerp(a, b, 1, out);
		mo_quat_to_mat(out, rm);
		CHECK(mat_diff(rm, rb) < 1e-14);

		mo_quat_slerp(a, b, t, mid);
		ref_quat(u, th * t, ref_mid);
		mo_quat_to_mat(ref_mid, rd);
		ref_mul(ra, rd, rb);
		mo_quat_to_mat(mid, rm);
		CHECK(mat_diff(rm, rb) < 1e-14);
		/* The angle covered is t of the whole. */
		CHECK_NEAR(angle_between(ra, rm), th * t, th * t < 1e-6 ? 1e-7 : 1e-12);

		/* Shortest arc: the sign of b does not matter. */
		for (int i = 0; i < 4; i++)
			b[i] = -b[i];
		mo_quat_slerp(a, b, t, out);
		mo_quat_to_mat(out, rd);
		CHECK(mat_diff(rm, rd) < 1e-14);
	}

	/* Identity to 350 degrees about z goes the short way: midpoint is -5 degrees. */
	{
		const double id[4] = {1, 0, 0, 0}, zax[3] = {0, 0, 1};
		double b[4], out[4], r[9], ref[9];

		ref_quat(zax, 350 * DEG, b);
		mo_quat_slerp(id, b, 0.5, out);
		mo_quat_to_mat(out, r);
		ref_axis(2, -5 * DEG, ref);
		CHECK(mat_diff(r, ref) < 1e-15);
	}
}

/* exp of the 4x4 twist matrix by its Taylor series, after scaling by 2^-8 and squaring
 * back: independent of any closed form. */
static void ref_twist_exp(const double xi[6], double theta, double r[9], double t[3])
{
	double x[16] = {0}, term[16], sum[16], tmp[16];
	const double *v = xi, *w = xi + 3;
	double s = theta / 256;

	x[1] = -w[2] * s;
	x[2] = w[1] * s;
	x[3] = v[0] * s;
	x[4] = w[2] * s;
	x[6] = -w[0] * s;
	x[7] = v[1] * s;
	x[8] = -w[1] * s;
	x[9] = w[0] * s;
	x[11] = v[2] * s;
	memset(sum, 0, sizeof(sum));
	memset(term, 0, sizeof(term));
	for (int i = 0; i < 4; i++)
		sum[5 * i] = term[5 * i] = 1;
	for (int k = 1; k < 20; k++) {
		for (int i = 0; i < 4; i++)
			for (int j = 0; j < 4; j++) {
				tmp[4 * i + j] = 0;
				for (int l = 0; l < 4; l++)
					tmp[4 * i + j] += term[4 * i + l] * x[4 * l + j];
			}
		for (int i = 0; i < 16; i++) {
			term[i] = tmp[i] / k;
			sum[i] += term[i];
		}
	}
	for (int sq = 0; sq < 8; sq++) {
		for (int i = 0; i < 4; i++)
			for (int j = 0; j < 4; j++) {
				tmp[4 * i + j] = 0;
				for (int l = 0; l < 4; l++)
					tmp[4 * i + j] += sum[4 * i + l] * sum[4 * l + j];
			}
		memcpy(sum, tmp, sizeof(sum));
	}
	for (int i = 0; i < 3; i++) {
		for (int j = 0; j < 3; j++)
			r[3 * i + j] = sum[4 * i + j];
		t[i] = sum[4 * i + 3];
	}
}

static void cross(const double a[3], const double b[3], double o[3])
{
	o[0] = a[1] * b[2] - a[2] * b[1];
	o[1] = a[2] * b[0] - a[0] * b[2];
	o[2] = a[0] * b[1] - a[1] * b[0];
}

static void test_twist(void)
{
	/* Rotation by 90 degrees about the z axis through q = (1, 2, 0): v = -w x q. The
	 * point (2, 2, 0) is (1, 0, 0) from q, which turns to (0, 1, 0): (1, 3, 0). */
	{
		const double q[3] = {1, 2, 0}, w[3] = {0, 0, 1}, p[3] = {2, 2, 0};
		double xi[6], r[9], t[3], out[3];

		cross(w, q, xi);
		for (int i = 0; i < 3; i++) {
			xi[i] = -xi[i];
			xi[3 + i] = w[i];
		}
		mo_twist_exp(xi, 90 * DEG, r, t);
		mo_mat_vec(r, q, out);
		check_vec((double[3]){out[0] + t[0], out[1] + t[1], out[2] + t[2]}, 1, 2, 0, 1e-15);
		mo_mat_vec(r, p, out);
		check_vec((double[3]){out[0] + t[0], out[1] + t[1], out[2] + t[2]}, 1, 3, 0, 1e-15);
	}

	/* Random axes through random points: q stays put, x goes to R(x - q) + q with R the
	 * axis-angle rotation. */
	for (int n = 0; n < 500; n++) {
		double w[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
		double q[3] = {uniform(-5, 5), uniform(-5, 5), uniform(-5, 5)};
		double x[3] = {uniform(-5, 5), uniform(-5, 5), uniform(-5, 5)};
		double len = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
		double th = uniform(-4, 4), xi[6], r[9], t[3], ra[9], d[3], out[3], ref[3];

		for (int i = 0; i < 3; i++)
			w[i] /= len;
		cross(w, q, xi);
		for (int i = 0; i < 3; i++) {
			xi[i] = -xi[i];
			xi[3 + i] = w[i];
			d[i] = x[i] - q[i];
		}
		mo_twist_exp(xi, th, r, t);
		check_rotation(r);
		mo_axis_angle_to_mat(w, th, ra);
		CHECK(mat_diff(r, ra) < 1e-14);
		mo_mat_vec(r, q, out);
		/* Coordinates up to 5: rounding of a few products of size 5. */
		check_vec((double[3]){out[0] + t[0], out[1] + t[1], out[2] + t[2]}, q[0], q[1],
			  q[2], 1e-13);
		mo_mat_vec(ra, d, ref);
		mo_mat_vec(r, x, out);
		for (int i = 0; i < 3; i++)
			CHECK_NEAR(out[i] + t[i], ref[i] + q[i], 1e-13);
	}

	/* Pure translation (w = 0): R = I, t = v theta. */
	{
		const double xi[6] = {1, -2, 3, 0, 0, 0};
		double r[9], t[3], id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, back[6];

		mo_twist_exp(xi, 2.5, r, t);
		CHECK(mat_diff(r, id) == 0);
		check_vec(t, 2.5, -5, 7.5, 1e-15);
		mo_twist_log(r, t, back);
		for (int i = 0; i < 6; i++)
			CHECK_NEAR(back[i], xi[i] * 2.5, 1e-15);
	}

	/* General twists (pitch, any |w|, tiny rotations) against the series, and
	 * Murray-Li-Sastry 2.36 for unit w: t = (I - R)(w x v) + w w^T v theta. */
	for (int n = 0; n < 300; n++) {
		double scale = n < 30 ? 1e-7 : n < 60 ? 1e-3 : 1;
		double xi[6], r[9], t[3], rr[9], tr[3];

		for (int i = 0; i < 3; i++)
			xi[i] = uniform(-3, 3);
		for (int i = 3; i < 6; i++)
			xi[i] = uniform(-1.5, 1.5) * scale;
		double th = uniform(-1.5, 1.5);
		mo_twist_exp(xi, th, r, t);
		ref_twist_exp(xi, th, rr, tr);
		CHECK(mat_diff(r, rr) < 1e-12); /* series + 8 squarings: ~1e-13 */
		for (int i = 0; i < 3; i++)
			CHECK_NEAR(t[i], tr[i], 1e-12);

		double wl = sqrt(xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5]);
		double u[3] = {xi[3] / wl, xi[4] / wl, xi[5] / wl}, vu[3], wxv[3], im[9], tm[3];
		double unit[6];

		for (int i = 0; i < 3; i++) {
			vu[i] = xi[i] / wl; /* exp(xi th) = exp((xi/|w|) (|w| th)) */
			unit[i] = vu[i];
			unit[3 + i] = u[i];
		}
		mo_twist_exp(unit, wl * th, r, t);
		cross(u, vu, wxv);
		for (int i = 0; i < 9; i++)
			im[i] = (i % 4 == 0) - r[i];
		mo_mat_vec(im, wxv, tm);
		double wv = u[0] * vu[0] + u[1] * vu[1] + u[2] * vu[2];
		for (int i = 0; i < 3; i++)
			CHECK_NEAR(t[i], tm[i] + u[i] * wv * wl * th, 1e-12 * fmax(1, 1 / wl));
	}

	/* exp(log(g)) = g for random rigid motions, including rotations near 0 and pi. */
	for (int n = 0; n < 2000; n++) {
		double u[3] = {uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
		const double special[] = {0, 1e-12, 1e-6, 1e-4, M_PI - 1e-6, M_PI - 1e-9};
		double th = n < 60 ? special[n % 6] : uniform(0, M_PI);
		double t[3] = {uniform(-10, 10), uniform(-10, 10), uniform(-10, 10)};
		double r[9], xi[6], r2[9], t2[3];

		mo_axis_angle_to_mat(u, th, r);
		mo_twist_log(r, t, xi);
		mo_twist_exp(xi, 1, r2, t2);
		CHECK(mat_diff(r, r2) < 1e-14);
		/* Translations of size 10; near pi, V^-1 has entries of size ~pi^2/4 and V
		 * undoes it with cancellation of that size. */
		for (int i = 0; i < 3; i++)
			CHECK_NEAR(t2[i], t[i], 1e-12);
		/* The log's rotation part is the rotation vector. */
		double rv[3];
		mo_mat_to_rotvec(r, rv);
		check_vec(xi + 3, rv[0], rv[1], rv[2], 0);
	}
}

int main(void)
{
	test_orders();
	test_single_axis_by_hand();
	test_euler_vs_reference();
	test_euler_round_trip();
	test_gimbal_lock();
	test_near();
	test_axis_angle();
	test_rotvec();
	test_quat();
	test_slerp();
	test_twist();
	return 0;
}
