/* SPDX-License-Identifier: MIT */
/* skel_factor: the rank-1 factorization of eq 2.39-2.40, A = (omega; v) (theta_1 ... theta_t). */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"

#define STACK_T 256

const char *skel_status_name(enum skel_status status)
{
	switch (status) {
	case SKEL_SOLVED: return "solved";
	case SKEL_TOO_FEW_FRAMES: return "too_few_frames";
	case SKEL_NO_MOTION: return "no_motion";
	case SKEL_NOT_REVOLUTE: return "not_revolute";
	case SKEL_BAD_INPUT: return "bad_input";
	case SKEL_IMPLAUSIBLE: return "implausible";
	}
	return "unknown";
}

/* q = q_prior + M^+ (v - M q_prior) for the 2x3 M of v = -omega x q restricted to its first two
 * components: the solution nearest the prior. M M^T has eigenvalues 1 and omega_z^2, so the
 * pseudo-inverse is formed from its 2x2 eigen-decomposition with the small one dropped when
 * the axis lies in the image plane. Returns the number of directions left to the prior. */
static int locate(const double w[3], const double v[2], const double qp[3], double q[3])
{
	double m[2][3] = { { 0, w[2], -w[1] }, { -w[2], 0, w[0] } };
	double r[2], g[3], ev[2][2], lam[2];
	int free_dirs = 1;

	for (int i = 0; i < 2; i++)
		r[i] = v[i] - (m[i][0] * qp[0] + m[i][1] * qp[1] + m[i][2] * qp[2]);
	/* g = M M^T = [g0 g1; g1 g2] */
	g[0] = m[0][0] * m[0][0] + m[0][1] * m[0][1] + m[0][2] * m[0][2];
	g[1] = m[0][0] * m[1][0] + m[0][1] * m[1][1] + m[0][2] * m[1][2];
	g[2] = m[1][0] * m[1][0] + m[1][1] * m[1][1] + m[1][2] * m[1][2];
	double tr = g[0] + g[2], diff = g[0] - g[2];
	double disc = sqrt(diff * diff / 4 + g[1] * g[1]);
	lam[0] = tr / 2 + disc;
	lam[1] = tr / 2 - disc;
	for (int k = 0; k < 2; k++) {
		/* eigenvector of [g0 g1; g1 g2] for lam[k]: (g1, lam - g0) or (lam - g2, g1) */
		double a = g[1], b = lam[k] - g[0];
		if (fabs(a) + fabs(b) < 1e-12) {
			a = lam[k] - g[2];
			b = g[1];
		}
		double n = hypot(a, b);
		if (n < 1e-12) { /* g diagonal with equal entries: any basis */
			a = k == 0;
			b = k == 1;
			n = 1;
		}
		ev[k][0] = a / n;
		ev[k][1] = b / n;
	}
	double y[2] = { 0, 0 }; /* (M M^T)^+ r */
	for (int k = 0; k < 2; k++) {
		if (lam[k] < 1e-6) { /* omega_z^2 under 1e-6: the axis is in the image plane */
			free_dirs = 2;
			continue;
		}
		double c = (ev[k][0] * r[0] + ev[k][1] * r[1]) / lam[k];
		y[0] += c * ev[k][0];
		y[1] += c * ev[k][1];
	}
	for (int i = 0; i < 3; i++)
		q[i] = qp[i] + m[0][i] * y[0] + m[1][i] * y[1];
	return free_dirs;
}

static void fail(struct skel_hinge *out, enum skel_status status, const double qp[3],
		 const double *axis_prior, double *theta, int t)
{
	out->status = status;
	memcpy(out->q, qp, sizeof(out->q));
	out->omega[0] = out->omega[1] = 0;
	out->omega[2] = 1;
	if (axis_prior) {
		double n = sqrt(axis_prior[0] * axis_prior[0] + axis_prior[1] * axis_prior[1] +
				axis_prior[2] * axis_prior[2]);
		if (n > 0)
			for (int i = 0; i < 3; i++)
				out->omega[i] = axis_prior[i] / n;
	}
	if (theta)
		for (int j = 0; j < t; j++)
			theta[j] = 0;
}

int skel_factor_hinge(const double *a, int rows, int t, const double *q_prior,
		      const struct skel_factor_config *cfg, struct skel_hinge *out, double *theta)
{
	static const double origin[3] = { 0, 0, 0 };
	const double *qp = q_prior ? q_prior : origin;
	const double *axis_prior = cfg ? cfg->axis_prior : NULL;
	double min_rot = cfg && cfg->min_rotation_rad > 0 ? cfg->min_rotation_rad : 0.5 * M_PI / 180;

	if (!a || !out || (rows != 3 && rows != 5) || t < 1)
		return -EINVAL;
	memset(out, 0, sizeof(*out));
	for (int i = 0; i < rows * t; i++)
		if (!isfinite(a[i])) {
			fail(out, SKEL_BAD_INPUT, qp, axis_prior, theta, t);
			return -EDOM;
		}
	if (t < 2) {
		fail(out, SKEL_TOO_FEW_FRAMES, qp, axis_prior, theta, t);
		return -EDOM;
	}

	/* LAPACK is column-major: the row-major rows x t array is A^T (t x rows) to it, whose SVD
	 * V S U^T hands back A's left vectors as the rows of its vt. */
	int k = rows < t ? rows : t;
	double s_stack[5], vt_stack[25], buf_stack[STACK_T * 5 * 2 + 4 * STACK_T + 64];
	double *buf = t <= STACK_T ? buf_stack : xmalloc(sizeof(double) * ((size_t)t * 10 + 4 * (size_t)t + 64));
	double *acopy = buf, *uu = buf + (size_t)t * 5, *work = buf + (size_t)t * 10;
	lapack_int lwork = 4 * t + 64;

	memcpy(acopy, a, sizeof(double) * (size_t)rows * (size_t)t);
	lapack_int info = LAPACKE_dgesvd_work(LAPACK_COL_MAJOR, 'S', 'S', t, rows, acopy, t, s_stack, uu,
					      t, vt_stack, k, work, lwork);
	if (info != 0) { /* dgesvd did not converge: cannot happen for finite 5 x t input */
		if (buf != buf_stack)
			free(buf);
		fail(out, SKEL_BAD_INPUT, qp, axis_prior, theta, t);
		return -EDOM;
	}
	double u1[5], th[STACK_T], *thp = t <= STACK_T ? th : xmalloc(sizeof(double) * (size_t)t);
	for (int r = 0; r < rows; r++)
		u1[r] = vt_stack[r * k];	/* row 0 of vt (k x rows, column-major) */
	out->sigma[0] = s_stack[0];
	out->sigma[1] = k > 1 ? s_stack[1] : 0;
	out->confidence = out->sigma[0] > 0 ? 1 - out->sigma[1] / out->sigma[0] : 0;

	/* |omega| = 1 fixes the constant c of eq 2.40: (omega; v) = u1 / c, theta = c s1 v1. */
	double w[3], c;
	if (rows == 5) {
		c = sqrt(u1[0] * u1[0] + u1[1] * u1[1] + u1[2] * u1[2]);
	} else {
		c = fabs(u1[0]);
	}
	enum skel_status st = SKEL_SOLVED;
	if (!(out->sigma[0] > 0) || c < 1e-6)
		st = out->sigma[0] > 0 ? SKEL_NOT_REVOLUTE : SKEL_NO_MOTION;
	if (st == SKEL_SOLVED) {
		if (rows == 5) {
			w[0] = u1[0] / c;
			w[1] = u1[1] / c;
			w[2] = u1[2] / c;
		} else {
			w[0] = w[1] = 0;
			w[2] = u1[0] / c;
		}
		/* The sign of (omega, theta) is free: point omega along the prior, else +z (or
		 * its largest component when it has no z). */
		double ref[3] = { 0, 0, 1 };
		if (axis_prior)
			memcpy(ref, axis_prior, sizeof(ref));
		else if (fabs(w[2]) < 1e-6)
			ref[0] = w[0], ref[1] = w[1], ref[2] = 0;
		double sgn = w[0] * ref[0] + w[1] * ref[1] + w[2] * ref[2] < 0 ? -1 : 1;
		for (int i = 0; i < 3; i++)
			out->omega[i] = sgn * w[i];
		out->v[0] = sgn * u1[rows - 2] / c;
		out->v[1] = sgn * u1[rows - 1] / c;
		double maxr = 0;
		for (int j = 0; j < t; j++) {
			thp[j] = sgn * c * out->sigma[0] * uu[j];
			if (fabs(thp[j]) > maxr)
				maxr = fabs(thp[j]);
		}
		out->max_rotation_rad = maxr;
		if (maxr < min_rot)
			st = SKEL_NO_MOTION;
	}
	if (st != SKEL_SOLVED) {
		double sig[2] = { out->sigma[0], out->sigma[1] }, conf = out->confidence;
		fail(out, st, qp, axis_prior, theta, t);
		out->sigma[0] = sig[0];
		out->sigma[1] = sig[1];
		out->confidence = conf;
	} else {
		out->status = SKEL_SOLVED;
		out->q_free = locate(out->omega, out->v, qp, out->q);
		out->along = (out->q[0] - qp[0]) * out->omega[0] + (out->q[1] - qp[1]) * out->omega[1] +
			     (out->q[2] - qp[2]) * out->omega[2];
		if (theta)
			memcpy(theta, thp, sizeof(double) * (size_t)t);
	}
	if (thp != th)
		free(thp);
	if (buf != buf_stack)
		free(buf);
	return st == SKEL_SOLVED ? 0 : -EDOM;
}
