/* SPDX-License-Identifier: MIT */
/* skel_rigid2: rigid maps of the image plane, and their twist (the planar column of eq 2.39). */
#include "skeleton_solve/skeleton_solve.h"

#include <math.h>

void skel_rigid2_apply(const struct skel_rigid2 *m, const double x[2], double out[2])
{
	double c = cos(m->angle), s = sin(m->angle);
	double x0 = x[0], x1 = x[1];

	out[0] = c * x0 - s * x1 + m->d[0];
	out[1] = s * x0 + c * x1 + m->d[1];
}

void skel_rigid2_compose(const struct skel_rigid2 *a, const struct skel_rigid2 *b, struct skel_rigid2 *out)
{
	double d[2];

	skel_rigid2_apply(a, b->d, d);
	out->angle = a->angle + b->angle;
	out->d[0] = d[0];
	out->d[1] = d[1];
}

void skel_rigid2_invert(const struct skel_rigid2 *m, struct skel_rigid2 *out)
{
	double c = cos(m->angle), s = sin(m->angle);
	double d0 = m->d[0], d1 = m->d[1];

	out->angle = -m->angle;
	out->d[0] = -(c * d0 + s * d1);
	out->d[1] = -(-s * d0 + c * d1);
}

void skel_rigid2_log(const struct skel_rigid2 *m, const double o[2], double col[3])
{
	double th = remainder(m->angle, 2 * M_PI);
	double c = cos(th), s = sin(th);
	/* the translation of the same map written in coordinates centred at o */
	double d0 = c * o[0] - s * o[1] + m->d[0] - o[0];
	double d1 = s * o[0] + c * o[1] + m->d[1] - o[1];
	/* d = V rho with V = [a -b; b a], a = sin(th)/th, b = (1 - cos(th))/th */
	double a = fabs(th) < 1e-8 ? 1 - th * th / 6 : s / th;
	double b = fabs(th) < 1e-8 ? th / 2 : (1 - c) / th;
	double n = a * a + b * b;

	col[0] = th;
	col[1] = (a * d0 + b * d1) / n;
	col[2] = (-b * d0 + a * d1) / n;
}
