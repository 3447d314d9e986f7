/* SPDX-License-Identifier: MIT */
/* skel_factor: the rank-1 factorization of eq 2.39-2.40, A = (omega; v) (theta_1 ... theta_t). */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <lapacke.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "skeleton_solve/skel_private.h"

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

/* Jacobi eigen-decomposition of a symmetric 3x3 matrix: a's eigenvalues in lam, eigenvectors
 * as the columns of v. A few sweeps suffice at this size. */
void skel_eigen3(const double a_in[9], double lam[3], double v[9])
{
	double a[9];

	memcpy(a, a_in, sizeof(a));
	for (int i = 0; i < 9; i++)
		v[i] = i % 4 == 0;
	for (int sweep = 0; sweep < 30; sweep++) {
		double off = fabs(a[1]) + fabs(a[2]) + fabs(a[5]);
		if (off < 1e-300)
			break;
		for (int p = 0; p < 2; p++)
			for (int q = p + 1; q < 3; q++) {
				double apq = a[p * 3 + q];
				if (fabs(apq) < 1e-300)
					continue;
				double th = (a[q * 3 + q] - a[p * 3 + p]) / (2 * apq);
				double tt = (th >= 0 ? 1 : -1) / (fabs(th) + sqrt(th * th + 1));
				double c = 1 / sqrt(tt * tt + 1), sn = tt * c;
				for (int k = 0; k < 3; k++) { /* a <- J^T a J */
					double akp = a[k * 3 + p], akq = a[k * 3 + q];
					a[k * 3 + p] = c * akp - sn * akq;
					a[k * 3 + q] = sn * akp + c * akq;
				}
				for (int k = 0; k < 3; k++) {
					double apk = a[p * 3 + k], aqk = a[q * 3 + k];
					a[p * 3 + k] = c * apk - sn * aqk;
					a[q * 3 + k] = sn * apk + c * aqk;
				}
				for (int k = 0; k < 3; k++) {
					double vkp = v[k * 3 + p], vkq = v[k * 3 + q];
					v[k * 3 + p] = c * vkp - sn * vkq;
					v[k * 3 + q] = sn * vkp + c * vkq;
				}
			}
	}
	for (int i = 0; i < 3; i++)
		lam[i] = a[i * 4];
}

int skel_ball_center(const double *a, int t, const double *q_prior, struct skel_ball *out)
{
	static const double origin[3] = { 0, 0, 0 };
	const double *qp = q_prior ? q_prior : origin;
	double n[9] = { 0 }, rhs[3] = { 0 }, rot = 0;

	if (!a || !out || t < 1)
		return -EINVAL;
	memset(out, 0, sizeof(*out));
	memcpy(out->q, qp, sizeof(out->q));
	out->q_free = 3;
	for (int i = 0; i < 5 * t; i++)
		if (!isfinite(a[i])) {
			out->status = SKEL_BAD_INPUT;
			return -EDOM;
		}
	/* rows (0, wz, -wy) q = v1 and (-wz, 0, wx) q = v2, in the residual form about the prior */
	for (int j = 0; j < t; j++) {
		double w[3] = { a[0 * t + j], a[1 * t + j], a[2 * t + j] }, v[2] = { a[3 * t + j], a[4 * t + j] };
		double rows[2][3] = { { 0, w[2], -w[1] }, { -w[2], 0, w[0] } };
		rot = fmax(rot, sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]));
		for (int r = 0; r < 2; r++) {
			double res = v[r] - (rows[r][0] * qp[0] + rows[r][1] * qp[1] + rows[r][2] * qp[2]);
			for (int i = 0; i < 3; i++) {
				rhs[i] += rows[r][i] * res;
				for (int k = 0; k < 3; k++)
					n[i * 3 + k] += rows[r][i] * rows[r][k];
			}
		}
	}
	if (t < 2 || !(rot > 0)) {
		out->status = t < 2 ? SKEL_TOO_FEW_FRAMES : SKEL_NO_MOTION;
		return -EDOM;
	}
	double lam[3], v[9], dq[3] = { 0, 0, 0 }, lmax = 0;
	skel_eigen3(n, lam, v);
	for (int i = 0; i < 3; i++)
		lmax = fmax(lmax, lam[i]);
	out->q_free = 0;
	double lmin = lmax;
	for (int i = 0; i < 3; i++) {
		lmin = fmin(lmin, fmax(lam[i], 0));
		/* a direction the rows hardly see (1e-6 of the best: the axes were parallel to it
		 * in every pair) stays at the prior */
		if (lam[i] < 1e-6 * lmax) {
			out->q_free++;
			continue;
		}
		double c = (v[0 * 3 + i] * rhs[0] + v[1 * 3 + i] * rhs[1] + v[2 * 3 + i] * rhs[2]) / lam[i];
		for (int k = 0; k < 3; k++)
			dq[k] += c * v[k * 3 + i];
	}
	out->conditioning = lmax > 0 ? lmin / lmax : 0;
	for (int k = 0; k < 3; k++)
		out->q[k] = qp[k] + dq[k];
	double ss = 0;
	for (int j = 0; j < t; j++) {
		double w[3] = { a[0 * t + j], a[1 * t + j], a[2 * t + j] };
		double r1 = a[3 * t + j] - (w[2] * out->q[1] - w[1] * out->q[2]);
		double r2 = a[4 * t + j] - (-w[2] * out->q[0] + w[0] * out->q[2]);
		ss += r1 * r1 + r2 * r2;
	}
	out->rms_residual = sqrt(ss / (2.0 * t));
	out->status = SKEL_SOLVED;
	return 0;
}
