/* SPDX-License-Identifier: MIT */
/* skel_ball_center: a ball joint's centre from twists about a different axis each frame pair
 * (v_j = q x omega_j), exact on noise-free data; a hinge leaves its axis' direction to the
 * prior; too little data is refused. */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <math.h>
#include <string.h>

#include "tests/check.h"

static double urand(unsigned *s)
{
	*s = *s * 1103515245u + 12345u;
	return ((*s >> 8) & 0xffff) / 65535.0 * 2 - 1;
}

/* column j of the 5 x t twist matrix for axis w (unit), angle th, centre q */
static void column(double *a, int t, int j, const double w[3], double th, const double q[3])
{
	double v[3] = { q[1] * w[2] - q[2] * w[1], q[2] * w[0] - q[0] * w[2], q[0] * w[1] - q[1] * w[0] };
	for (int i = 0; i < 3; i++)
		a[i * t + j] = w[i] * th;
	a[3 * t + j] = v[0] * th;
	a[4 * t + j] = v[1] * th;
}

int main(void)
{
	const int t = 8;
	double a[5 * 8], q[3] = { 10.5, -4.25, 31.0 }, qp[3] = { 0, 0, 0 };
	unsigned seed = 5;
	struct skel_ball b;

	/* a ball joint: random axes */
	for (int j = 0; j < t; j++) {
		double w[3] = { urand(&seed), urand(&seed), urand(&seed) };
		double n = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
		for (int i = 0; i < 3; i++)
			w[i] /= n;
		column(a, t, j, w, 0.1 + 0.05 * j, q);
	}
	CHECK(skel_ball_center(a, t, qp, &b) == 0);
	CHECK(b.status == SKEL_SOLVED && b.q_free == 0);
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(b.q[i], q[i], 1e-8); /* exact data, entries ~ 5: rounding only */
	CHECK(b.rms_residual < 1e-10);
	CHECK(b.conditioning > 1e-3);

	/* a hinge seen through the same call: all axes parallel, the centre along it stays at
	 * the prior, the rest is exact */
	double w[3] = { 0, 0.6, 0.8 }, qh[3] = { 1, 2, 3 }, qph[3] = { 5, 5, 5 };
	for (int j = 0; j < t; j++)
		column(a, t, j, w, 0.2 * sin(j + 1.0), qh);
	CHECK(skel_ball_center(a, t, qph, &b) == 0);
	CHECK(b.q_free == 1);
	double along_prior = qph[1] * w[1] + qph[2] * w[2], along = b.q[1] * w[1] + b.q[2] * w[2];
	CHECK_NEAR(along, along_prior, 1e-8);
	CHECK_NEAR(b.q[0], qh[0], 1e-8); /* across the axis: fixed by the motion */
	double across = -qh[1] * w[2] + qh[2] * w[1], got = -b.q[1] * w[2] + b.q[2] * w[1];
	CHECK_NEAR(got, across, 1e-8);

	/* noise: 1e-3 on every entry against angles of 0.1-0.45 rad: q within a few hundredths */
	seed = 11;
	for (int j = 0; j < t; j++) {
		double wr[3] = { urand(&seed), urand(&seed), urand(&seed) };
		double n = sqrt(wr[0] * wr[0] + wr[1] * wr[1] + wr[2] * wr[2]);
		for (int i = 0; i < 3; i++)
			wr[i] /= n;
		column(a, t, j, wr, 0.1 + 0.05 * j, q);
	}
	for (int i = 0; i < 5 * t; i++)
		a[i] += 1e-3 * urand(&seed);
	CHECK(skel_ball_center(a, t, qp, &b) == 0);
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(b.q[i], q[i], 0.3); /* 1e-3 noise on v (~3 per unit angle) over 16 rows */
	CHECK(b.rms_residual > 1e-5);

	/* refused: one pair, no rotation, NaN, bad arguments */
	CHECK(skel_ball_center(a, 1, qp, &b) == -EDOM && b.status == SKEL_TOO_FEW_FRAMES);
	memset(a, 0, sizeof(a));
	CHECK(skel_ball_center(a, t, qph, &b) == -EDOM && b.status == SKEL_NO_MOTION);
	CHECK(b.q[0] == 5 && b.q[1] == 5 && b.q[2] == 5);
	a[3] = NAN;
	CHECK(skel_ball_center(a, t, qp, &b) == -EDOM && b.status == SKEL_BAD_INPUT);
	CHECK(skel_ball_center(NULL, t, qp, &b) == -EINVAL);
	CHECK(skel_ball_center(a, 0, qp, &b) == -EINVAL);
	return 0;
}
