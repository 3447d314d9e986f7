/* SPDX-License-Identifier: MIT */
/* rnd_pose: poses between frames (for motion blur) and the exposure drift over time. */
#include "render/render.h"

#include <math.h>

#include "motion/rot.h"
#include "render/rnd_private.h"

/* x = parent^-1 x: R = Rp^T R, t = Rp^T (t - tp). */
static void to_local(const struct mo_xform *parent, struct mo_xform *x)
{
	double rt[9], d[3];

	mo_mat_transpose(parent->r, rt);
	mo_mat_mul(rt, x->r, x->r);
	v3_sub(x->t, parent->t, d);
	mo_mat_vec(rt, d, x->t);
}

void rnd_pose_at(const struct mo_motion *m, double f, struct mo_xform *world,
		 struct mo_xform *scratch)
{
	double last = m->n_frames > 0 ? (double)(m->n_frames - 1) : 0;
	double fc = fmin(fmax(f, 0.0), last), fl = floor(fc), w = fc - fl;
	size_t f0 = (size_t)fl;

	mo_fk(m, mo_frame(m, f0), world);
	if (w <= 0 || f0 + 1 >= m->n_frames)
		return;
	/* Interpolating joint-local transforms, not Euler channels: channels wrap at +-180
	 * in real files (Bandai, CMU), where a linear blend would spin a limb round; and not
	 * world positions, which would shorten a turning bone. Children are made local
	 * before their parents (reverse order), then all are composed parent first. */
	mo_fk(m, mo_frame(m, f0 + 1), scratch);
	for (int j = m->n_joints - 1; j >= 0; j--) {
		int p = m->joints[j].parent;
		double q0[4], q1[4], q[4];

		if (p >= 0) {
			to_local(&world[p], &world[j]);
			to_local(&scratch[p], &scratch[j]);
		}
		mo_quat_from_mat(world[j].r, q0);
		mo_quat_from_mat(scratch[j].r, q1);
		mo_quat_slerp(q0, q1, w, q);
		mo_quat_to_mat(q, world[j].r);
		for (int i = 0; i < 3; i++)
			world[j].t[i] += w * (scratch[j].t[i] - world[j].t[i]);
	}
	for (int j = 0; j < m->n_joints; j++) {
		int p = m->joints[j].parent;

		if (p >= 0) {
			struct mo_xform l = world[j];

			mo_mat_mul(world[p].r, l.r, world[j].r);
			xform_point(world[p].r, world[p].t, l.t, world[j].t);
		}
	}
}

double rnd_exposure_gain(uint64_t seed, double amplitude, double t)
{
	uint64_t k = hash3(seed, 0x65787073, 0);
	double p1, p2, ph1, ph2;

	if (amplitude == 0)
		return 1.0;
	k = mix64(k);
	p1 = 3.0 + 3.0 * unit_double(k); /* slow swing, 3-6 s */
	k = mix64(k);
	p2 = 0.9 + 0.8 * unit_double(k); /* quicker flicker, 0.9-1.7 s */
	k = mix64(k);
	ph1 = 2.0 * M_PI * unit_double(k);
	k = mix64(k);
	ph2 = 2.0 * M_PI * unit_double(k);
	return 1.0 + amplitude * (0.7 * sin(2.0 * M_PI * t / p1 + ph1) +
				  0.3 * sin(2.0 * M_PI * t / p2 + ph2));
}
