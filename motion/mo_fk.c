/* SPDX-License-Identifier: MIT */
/* mo_fk: world transforms of every joint for one frame (forward kinematics).
 *
 * Joints are stored parent-first, so one pass suffices: world = parent_world * local with
 * local = translate(OFFSET, position channels replacing components) * R_1 * R_2 * ...,
 * the rotation channels in listed order. Each elementary rotation is applied to the
 * running matrix in place (right-multiplying by R_axis touches two columns only), so a
 * rotation channel costs one sin/cos pair and six multiply-adds; nothing is allocated. */
#include "motion/motion.h"

#include <math.h>
#include <string.h>

/* r = r * R_axis(angle): columns p, q of r turn, with (p, q) the cyclic pair after axis. */
static inline void rotate_cols(double r[9], int axis, double angle_deg)
{
	double c, s;
	int p = axis == 0 ? 1 : axis == 1 ? 2 : 0;
	int q = axis == 0 ? 2 : axis == 1 ? 0 : 1;

	if (angle_deg == 0)
		return;
	c = cos(angle_deg * (M_PI / 180));
	s = sin(angle_deg * (M_PI / 180));
	for (int i = 0; i < 3; i++) {
		double a = r[3 * i + p], b = r[3 * i + q];

		r[3 * i + p] = a * c + b * s;
		r[3 * i + q] = b * c - a * s;
	}
}

void mo_fk(const struct mo_motion *m, const double *frame_values, struct mo_xform *world)
{
	static const struct mo_xform identity = {{1, 0, 0, 0, 1, 0, 0, 0, 1}, {0, 0, 0}};

	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];
		const struct mo_xform *p = j->parent >= 0 ? &world[j->parent] : &identity;
		const double *v = frame_values + j->first_channel;
		struct mo_xform *w = &world[i];
		double t[3] = {j->offset[0], j->offset[1], j->offset[2]};

		for (int c = 0; c < j->n_channels; c++)
			if (j->channels[c] <= MO_ZPOS)
				t[j->channels[c]] = v[c];
		/* t_world = R_parent t + t_parent; R_world = R_parent R_1 R_2 ... */
		for (int k = 0; k < 3; k++)
			w->t[k] = p->r[3 * k] * t[0] + p->r[3 * k + 1] * t[1] +
				  p->r[3 * k + 2] * t[2] + p->t[k];
		memcpy(w->r, p->r, sizeof(w->r));
		for (int c = 0; c < j->n_channels; c++)
			if (j->channels[c] >= MO_XROT)
				rotate_cols(w->r, j->channels[c] - MO_XROT, v[c]);
	}
}
