/* SPDX-License-Identifier: MIT */
/* skel_refine: one hinge's location and per-frame angles refined together by Gauss-Newton on
 * the brightness residual of its segment's frame-0 pixels over all frames (the step
 * after the SVD), the parent segment's tracked motion held fixed. */
#include "skeleton_solve/skel_private.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"

/* Bilinear sample of 8-bit luma at (x, y) with its central differences (as trk_gradient:
 * one pixel either side), for points at least one pixel inside the border; 0 elsewhere. */
static int sample_luma(const struct frame *f, double x, double y, double *v, double *gx, double *gy)
{
	if (!(x >= 1 && y >= 1 && x < (double)f->width - 3 && y < (double)f->height - 3))
		return 0;
	int x0 = (int)x, y0 = (int)y;
	double fx = x - x0, fy = y - y0, ex = 1 - fx, ey = 1 - fy;
	const uint8_t *r = f->luma + (size_t)(y0 - 1) * f->stride + (size_t)(x0 - 1);
	double row[4][3];
	for (int q = 0; q < 4; q++)
		for (int e = 0; e < 3; e++)
			row[q][e] = ex * r[(size_t)q * f->stride + (size_t)e] + fx * r[(size_t)q * f->stride + (size_t)e + 1];
	*v = ey * row[1][1] + fy * row[2][1];
	*gx = 0.5 * ((ey * row[1][2] + fy * row[2][2]) - (ey * row[1][0] + fy * row[2][0]));
	*gy = 0.5 * ((ey * row[2][1] + fy * row[3][1]) - (ey * row[0][1] + fy * row[1][1]));
	return 1;
}

static double tukey_rho(double r, double k2)
{
	double u = r * r / k2;
	return u < 1 ? k2 / 6 * (1 - (1 - u) * (1 - u) * (1 - u)) : k2 / 6;
}

/* The robust cost of the parameters (q, theta[1..t], offset[1..t]) and, with want_normal,
 * the Gauss-Newton system's parts: per frame j the 2x2 block a[j] over (theta_j, b_j), the
 * 2x2 coupling c[j] (rows q0, q1), its gradient gj[j], and the q block hq, gq. */
struct gn_sys {
	double hq[4], gq[2];
	double (*a)[4], (*c)[4], (*gj)[2];
};

static double evaluate(const struct frame *const *frames, int n_frames, const float *px, size_t n_px,
		       size_t px_stride, const struct skel_rigid2 *parent, const double q[2], const double *theta,
		       const double *off, double k2, struct gn_sys *sys, size_t *n_used)
{
	double cost = 0;
	size_t used = 0;

	if (sys) {
		memset(sys->hq, 0, sizeof(sys->hq));
		memset(sys->gq, 0, sizeof(sys->gq));
	}
	for (int j = 1; j < n_frames; j++) {
		const struct frame *f = frames[j];
		const struct skel_rigid2 *mp = &parent[j];
		double c = cos(theta[j]), s = sin(theta[j]), pc = cos(mp->angle), ps = sin(mp->angle);
		double a[4] = { 0, 0, 0, 0 }, cc[4] = { 0, 0, 0, 0 }, g[2] = { 0, 0 };
		for (size_t i = 0; i < n_px; i++) {
			const float *p = px + i * px_stride;
			double dx = p[0] - q[0], dy = p[1] - q[1];
			double y0 = q[0] + c * dx - s * dy, y1 = q[1] + s * dx + c * dy;
			double z0 = pc * y0 - ps * y1 + mp->d[0], z1 = ps * y0 + pc * y1 + mp->d[1];
			double v, gx, gy;
			if (!sample_luma(f, z0, z1, &v, &gx, &gy))
				continue;
			double r = v - p[2] - off[j];
			cost += tukey_rho(r, k2);
			used++;
			if (!sys || r * r >= k2)
				continue;
			double u = 1 - r * r / k2, w = u * u;
			/* the gradient seen from y (before the parent's rotation) */
			double hy0 = pc * gx + ps * gy, hy1 = -ps * gx + pc * gy;
			double jt = hy0 * -(y1 - q[1]) + hy1 * (y0 - q[0]);
			double jq0 = hy0 * (1 - c) - hy1 * s, jq1 = hy0 * s + hy1 * (1 - c);
			double jb = -1;
			a[0] += w * jt * jt;
			a[1] += w * jt * jb;
			a[3] += w * jb * jb;
			cc[0] += w * jq0 * jt;
			cc[1] += w * jq0 * jb;
			cc[2] += w * jq1 * jt;
			cc[3] += w * jq1 * jb;
			g[0] += w * jt * r;
			g[1] += w * jb * r;
			sys->hq[0] += w * jq0 * jq0;
			sys->hq[1] += w * jq0 * jq1;
			sys->hq[3] += w * jq1 * jq1;
			sys->gq[0] += w * jq0 * r;
			sys->gq[1] += w * jq1 * r;
		}
		if (sys) {
			a[2] = a[1];
			memcpy(sys->a[j], a, sizeof(a));
			memcpy(sys->c[j], cc, sizeof(cc));
			memcpy(sys->gj[j], g, sizeof(g));
		}
	}
	if (sys)
		sys->hq[2] = sys->hq[1];
	if (n_used)
		*n_used = used;
	return cost;
}

static int inv2(const double m[4], double out[4])
{
	double det = m[0] * m[3] - m[1] * m[2];
	if (!(fabs(det) > 1e-12 * (fabs(m[0] * m[3]) + 1e-30)))
		return -1;
	out[0] = m[3] / det;
	out[1] = -m[1] / det;
	out[2] = -m[2] / det;
	out[3] = m[0] / det;
	return 0;
}

int skel_refine_hinge(const struct frame *const *frames, int n_frames, const float *px, size_t n_px,
		      size_t px_stride, const struct skel_rigid2 *parent, double q[2], double *theta,
		      unsigned iterations, double robust_k, double cost[2])
{
	if (!frames || n_frames < 3 || !px || n_px < 8 || !parent || !q || !theta || !cost || robust_k <= 0)
		return -EINVAL;
	double k2 = robust_k * robust_k, lambda = 1e-3;
	size_t nf = (size_t)n_frames, used = 0;
	double *off = xcalloc(nf, sizeof(double)), *th2 = xmalloc(nf * sizeof(double));
	double *off2 = xmalloc(nf * sizeof(double));
	struct gn_sys sys = { .a = xcalloc(nf, sizeof(*sys.a)), .c = xcalloc(nf, sizeof(*sys.c)),
			      .gj = xcalloc(nf, sizeof(*sys.gj)) };
	double (*ainv)[4] = xcalloc(nf, sizeof(*ainv));

	theta[0] = 0; /* the offsets start at 0: the first step fits them */
	double cur = evaluate(frames, n_frames, px, n_px, px_stride, parent, q, theta, off, k2, NULL, &used);
	cost[0] = used ? cur / (double)used : 0;
	for (unsigned it = 0; it < iterations && used; it++) {
		evaluate(frames, n_frames, px, n_px, px_stride, parent, q, theta, off, k2, &sys, NULL);
		int accepted = 0;
		for (int tries = 0; tries < 6 && !accepted; tries++) {
			/* Levenberg-Marquardt damping of every diagonal; the per-frame blocks are
			 * eliminated (Schur complement) so the system is 2x2 in q */
			double s[4], rhs[2], dq[2];
			memcpy(s, sys.hq, sizeof(s));
			s[0] *= 1 + lambda;
			s[3] *= 1 + lambda;
			rhs[0] = -sys.gq[0];
			rhs[1] = -sys.gq[1];
			int bad = 0;
			for (int j = 1; j < n_frames && !bad; j++) {
				double a[4];
				memcpy(a, sys.a[j], sizeof(a));
				a[0] *= 1 + lambda;
				a[3] *= 1 + lambda;
				if (inv2(a, ainv[j])) {
					bad = 1;
					break;
				}
				const double *c = sys.c[j], *ai = ainv[j], *g = sys.gj[j];
				/* c A^-1 c^T and c A^-1 g */
				double ca[4] = { c[0] * ai[0] + c[1] * ai[2], c[0] * ai[1] + c[1] * ai[3],
						 c[2] * ai[0] + c[3] * ai[2], c[2] * ai[1] + c[3] * ai[3] };
				s[0] -= ca[0] * c[0] + ca[1] * c[1];
				s[1] -= ca[0] * c[2] + ca[1] * c[3];
				s[2] -= ca[2] * c[0] + ca[3] * c[1];
				s[3] -= ca[2] * c[2] + ca[3] * c[3];
				rhs[0] += ca[0] * g[0] + ca[1] * g[1];
				rhs[1] += ca[2] * g[0] + ca[3] * g[1];
			}
			double si[4];
			if (bad || inv2(s, si))
				break;
			dq[0] = si[0] * rhs[0] + si[1] * rhs[1];
			dq[1] = si[2] * rhs[0] + si[3] * rhs[1];
			double q2[2] = { q[0] + dq[0], q[1] + dq[1] };
			th2[0] = 0;
			off2[0] = 0;
			for (int j = 1; j < n_frames; j++) {
				const double *c = sys.c[j], *ai = ainv[j], *g = sys.gj[j];
				double r0 = -g[0] - (c[0] * dq[0] + c[2] * dq[1]);
				double r1 = -g[1] - (c[1] * dq[0] + c[3] * dq[1]);
				th2[j] = theta[j] + ai[0] * r0 + ai[1] * r1;
				off2[j] = off[j] + ai[2] * r0 + ai[3] * r1;
			}
			size_t u2;
			double nc = evaluate(frames, n_frames, px, n_px, px_stride, parent, q2, th2, off2, k2, NULL, &u2);
			/* compare means: a step may move pixels out of the frames */
			if (u2 && nc / (double)u2 < cur / (double)used) {
				accepted = 1;
				cur = nc;
				used = u2;
				q[0] = q2[0];
				q[1] = q2[1];
				memcpy(theta, th2, nf * sizeof(double));
				memcpy(off, off2, nf * sizeof(double));
				lambda = fmax(lambda / 3, 1e-6);
			} else {
				lambda *= 4;
			}
		}
		if (!accepted)
			break;
	}
	cost[1] = used ? cur / (double)used : 0;
	free(off);
	free(off2);
	free(th2);
	free(sys.a);
	free(sys.c);
	free(sys.gj);
	free(ainv);
	return 0;
}
