/* SPDX-License-Identifier: MIT */
/* skel_factor_hinge, skel_rigid2: exact recovery of axis, location and angles from noise-free
 * rank-1 matrices (eq 2.39-2.40, 3D and planar), and the degenerate cases that must be refused. */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

static double urand(unsigned *s)
{
	*s = *s * 1103515245u + 12345u;
	return ((*s >> 8) & 0xffff) / 65535.0 * 2 - 1;
}

static void cross(const double a[3], const double b[3], double c[3])
{
	c[0] = a[1] * b[2] - a[2] * b[1];
	c[1] = a[2] * b[0] - a[0] * b[2];
	c[2] = a[0] * b[1] - a[1] * b[0];
}

/* A (5 x t) of a hinge (w, q) turning by theta[j]: columns theta (w; v1; v2), v = q x w. */
static void make_a5(const double w[3], const double q[3], const double *theta, int t, double *a)
{
	double v[3];

	cross(q, w, v);
	for (int j = 0; j < t; j++) {
		a[0 * t + j] = w[0] * theta[j];
		a[1 * t + j] = w[1] * theta[j];
		a[2 * t + j] = w[2] * theta[j];
		a[3 * t + j] = v[0] * theta[j];
		a[4 * t + j] = v[1] * theta[j];
	}
}

static void test_3d_exact(int t)
{
	unsigned seed = 7u + (unsigned)t;
	double w[3] = { urand(&seed), urand(&seed), 0.6 + 0.4 * urand(&seed) };
	double n = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
	double q[3] = { 12.5, -3.0, 40.0 }, qp[3], theta[400], got[400], a[5 * 400];

	for (int i = 0; i < 3; i++)
		w[i] /= n;
	for (int j = 0; j < t; j++)
		theta[j] = 0.3 * sin(0.7 * j + 0.2) + 0.05 * j / t;
	/* the prior is off along the axis (which no hinge motion can fix) and across it */
	for (int i = 0; i < 3; i++)
		qp[i] = q[i] + 2.0 * w[i] + (i == 0 ? 5.0 : -1.0);
	make_a5(w, q, theta, t, a);

	struct skel_hinge h;
	double axis_hint[3] = { -w[0], -w[1], -w[2] }; /* asks for the opposite sign */
	struct skel_factor_config cfg = { .axis_prior = axis_hint };

	CHECK(skel_factor_hinge(a, 5, t, qp, &cfg, &h, got) == 0);
	CHECK(h.status == SKEL_SOLVED);
	CHECK(h.q_free == 1);
	/* exact data: only rounding separates the factors from the truth (A's entries ~ 10,
	 * double precision SVD gives ~1e-14 relative) */
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(h.omega[i], -w[i], 1e-10);
	for (int j = 0; j < t; j++)
		CHECK_NEAR(got[j], -theta[j], 1e-10);
	/* q is the truth plus the prior's component along the axis, reported as `along` */
	double along = 0;
	for (int i = 0; i < 3; i++)
		along += (qp[i] - q[i]) * w[i];
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(h.q[i], q[i] + along * w[i], 1e-8);
	CHECK_NEAR(h.along, 0, 1e-8);
	CHECK_NEAR(h.confidence, 1, 1e-10);
	CHECK(h.sigma[1] < 1e-10 * h.sigma[0]);
}

/* An axis in the image plane: v only fixes the depth of q, two directions stay at the prior. */
static void test_3d_axis_in_plane(void)
{
	double w[3] = { 0.6, 0.8, 0 }, q[3] = { 1, 2, 3 }, qp[3] = { 4, 5, 6 }, theta[6], a[30];
	struct skel_hinge h;

	for (int j = 0; j < 6; j++)
		theta[j] = 0.1 * (j + 1);
	make_a5(w, q, theta, 6, a);
	CHECK(skel_factor_hinge(a, 5, 6, qp, NULL, &h, NULL) == 0);
	CHECK(h.q_free == 2);
	CHECK_NEAR(h.q[2], q[2], 1e-9); /* depth: exact */
	CHECK_NEAR(h.q[0], qp[0], 1e-9); /* x, y: kept at the prior */
	CHECK_NEAR(h.q[1], qp[1], 1e-9);
}

/* The planar case through skel_rigid2: rotations about q seen from origin o. */
static void test_planar_exact(void)
{
	const int t = 10;
	double q[2] = { 231.25, 118.5 }, o[2] = { 220, 130 }, a[30], theta[10], got[10];

	for (int j = 0; j < t; j++) {
		theta[j] = 0.05 + 0.9 * sin(0.4 * j); /* up to 50 degrees: the log is exact */
		struct skel_rigid2 m = { theta[j], { 0, 0 } }, back;
		double qr[2];
		/* rotation about q: x' = R (x - q) + q, so d = q - R q */
		skel_rigid2_apply(&m, q, qr);
		m.d[0] = q[0] - qr[0];
		m.d[1] = q[1] - qr[1];
		/* and a round trip through compose / invert leaves the identity */
		skel_rigid2_invert(&m, &back);
		skel_rigid2_compose(&m, &back, &back);
		CHECK_NEAR(back.angle, 0, 1e-15);
		CHECK_NEAR(back.d[0], 0, 1e-12);
		CHECK_NEAR(back.d[1], 0, 1e-12);
		double col[3];
		skel_rigid2_log(&m, o, col);
		a[0 * t + j] = col[0];
		a[1 * t + j] = col[1];
		a[2 * t + j] = col[2];
	}
	struct skel_hinge h;
	double qp[3] = { 0, 0, 7 };
	CHECK(skel_factor_hinge(a, 3, t, qp, NULL, &h, got) == 0);
	CHECK_NEAR(h.omega[2], 1, 0);
	CHECK_NEAR(h.q[0] + o[0], q[0], 1e-9);
	CHECK_NEAR(h.q[1] + o[1], q[1], 1e-9);
	CHECK_NEAR(h.q[2], 7, 0); /* along omega: the prior's */
	for (int j = 0; j < t; j++)
		CHECK_NEAR(got[j], theta[j], 1e-12);
}

static void test_degenerate(void)
{
	double a[5 * 8], qp[3] = { 1, 2, 3 }, theta[8];
	struct skel_hinge h;
	double w[3] = { 0, 0.6, 0.8 }, q[3] = { 3, 4, 5 };

	/* a joint that never moves: A = 0 */
	memset(a, 0, sizeof(a));
	CHECK(skel_factor_hinge(a, 5, 8, qp, NULL, &h, theta) == -EDOM);
	CHECK(h.status == SKEL_NO_MOTION);
	CHECK(h.q[0] == 1 && h.q[1] == 2 && h.q[2] == 3);
	CHECK(theta[0] == 0);
	/* moving by less than the default 0.5 degree: noise-sized, refused */
	double small[8];
	for (int j = 0; j < 8; j++)
		small[j] = 0.004 * ((j & 1) ? 1 : -1);
	make_a5(w, q, small, 8, a);
	CHECK(skel_factor_hinge(a, 5, 8, qp, NULL, &h, theta) == -EDOM);
	CHECK(h.status == SKEL_NO_MOTION);
	/* ... unless the caller says its angles are cleaner than that */
	struct skel_factor_config cfg = { .min_rotation_rad = 1e-3 };
	CHECK(skel_factor_hinge(a, 5, 8, qp, &cfg, &h, theta) == 0);
	CHECK_NEAR(h.q[0], 3, 1e-8); /* w has w_x = 0: x is across the axis, fixed by v */
	/* one frame pair */
	CHECK(skel_factor_hinge(a, 5, 1, qp, NULL, &h, theta) == -EDOM);
	CHECK(h.status == SKEL_TOO_FEW_FRAMES);
	/* a translation: no rotation part */
	memset(a, 0, sizeof(a));
	for (int j = 0; j < 8; j++)
		a[3 * 8 + j] = 0.5 * (j + 1);
	CHECK(skel_factor_hinge(a, 5, 8, qp, NULL, &h, theta) == -EDOM);
	CHECK(h.status == SKEL_NOT_REVOLUTE);
	/* NaN */
	a[5] = NAN;
	CHECK(skel_factor_hinge(a, 5, 8, qp, NULL, &h, theta) == -EDOM);
	CHECK(h.status == SKEL_BAD_INPUT);
	CHECK(isfinite(h.q[0]) && isfinite(h.omega[2]));
	/* bad shapes */
	CHECK(skel_factor_hinge(a, 4, 8, qp, NULL, &h, theta) == -EINVAL);
	CHECK(skel_factor_hinge(a, 5, 0, qp, NULL, &h, theta) == -EINVAL);
	CHECK(skel_factor_hinge(NULL, 5, 8, qp, NULL, &h, theta) == -EINVAL);
}

/* A nearly rank-1 matrix: the confidence drops below 1 and the fit stays close. */
static void test_noise_confidence(void)
{
	const int t = 30;
	double w[3] = { 0, 0, 1 }, q[3] = { 2, -1, 0 }, theta[30], a[5 * 30];
	unsigned seed = 99;
	struct skel_hinge h;

	for (int j = 0; j < t; j++)
		theta[j] = 0.2 * cos(0.3 * j);
	make_a5(w, q, theta, t, a);
	for (int i = 0; i < 5 * t; i++)
		a[i] += 1e-3 * urand(&seed);
	CHECK(skel_factor_hinge(a, 5, t, NULL, NULL, &h, NULL) == 0);
	CHECK(h.confidence < 1 - 1e-4 && h.confidence > 0.95);
	/* noise 1e-3 against angles 0.2: q within a few hundredths */
	CHECK_NEAR(h.q[0], 2, 0.05);
	CHECK_NEAR(h.q[1], -1, 0.05);
}

int main(void)
{
	test_3d_exact(2);
	test_3d_exact(10);
	test_3d_exact(300); /* beyond the stack buffers */
	test_3d_axis_in_plane();
	test_planar_exact();
	test_degenerate();
	test_noise_confidence();
	return 0;
}
