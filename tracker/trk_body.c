/* SPDX-License-Identifier: MIT */
/* trk_body: a skeleton as a product of exponentials of 1-DOF twists (thesis eq 2.9-2.13, 2.18).
 *
 * In the rest pose (every channel zero; a position channel then contributes 0 in place of its
 * OFFSET component, since in memory it replaces it) every joint frame is aligned with the
 * world, so a channel "Zrotation" of joint j is the twist w = e_z through j's rest position
 * q_j, v = -w x q_j, and a position channel "Xposition" the twist v = e_x, w = 0. With
 * E_j = E_parent(j) * exp(xi_1 theta_1) ... exp(xi_n theta_n) over j's channels (positions
 * first, as mo_fk applies them, then rotations in their listed order), joint j's world
 * transform is E_j * (I, q_j): the same as BVH forward kinematics, which is why the tracker's
 * angles are the channel values. The current spatial twist of a DOF is its rest twist moved
 * by the exponentials before it on the chain, Ad(E_before) xi. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/rot.h"

struct dof {
	int joint;
	int rotation;   /* 1: about an axis (value in degrees), 0: along it */
	int channel;    /* index in a frame's values */
	double xi[6];   /* rest twist (v, w) */
};

struct trk_body {
	int n_joints, n_dofs;
	int *parent;
	double (*rest)[3];  /* rest world position of each joint */
	int *first, *count; /* each joint's DOFs, in the order they are applied */
	struct dof *dofs;   /* by application order */
	int *dof_of_channel; /* channel index -> index in dofs */
};

int trk_body_create(const struct mo_motion *skel, struct trk_body **out)
{
	struct trk_body *b;
	int n = skel->n_joints, k = 0;

	*out = NULL;
	if (n <= 0) {
		log_error("body: the skeleton has no joints");
		return -EINVAL;
	}
	b = xcalloc(1, sizeof(*b));
	b->n_joints = n;
	b->n_dofs = skel->n_channels;
	b->parent = xcalloc((size_t)n, sizeof(*b->parent));
	b->rest = xcalloc((size_t)n, sizeof(*b->rest));
	b->first = xcalloc((size_t)n, sizeof(*b->first));
	b->count = xcalloc((size_t)n, sizeof(*b->count));
	b->dofs = xcalloc((size_t)b->n_dofs + 1, sizeof(*b->dofs));
	b->dof_of_channel = xcalloc((size_t)b->n_dofs + 1, sizeof(*b->dof_of_channel));
	for (int j = 0; j < n; j++) {
		const struct mo_joint *mj = &skel->joints[j];
		double off[3] = { mj->offset[0], mj->offset[1], mj->offset[2] };

		b->parent[j] = mj->parent;
		for (int c = 0; c < mj->n_channels; c++)
			if (mj->channels[c] <= MO_ZPOS)
				off[mj->channels[c]] = 0; /* the channel value replaces it */
		for (int a = 0; a < 3; a++)
			b->rest[j][a] = (mj->parent >= 0 ? b->rest[mj->parent][a] : 0) + off[a];
		b->first[j] = k;
		/* Positions first (mo_fk places the joint, then rotates it), then rotations in
		 * their listed order. */
		for (int pass = 0; pass < 2; pass++)
			for (int c = 0; c < mj->n_channels; c++) {
				int ch = mj->channels[c], rot = ch >= MO_XROT;
				struct dof *d = &b->dofs[k];

				if (rot != pass)
					continue;
				d->joint = j;
				d->rotation = rot;
				d->channel = mj->first_channel + c;
				memset(d->xi, 0, sizeof(d->xi));
				if (rot) {
					int a = ch - MO_XROT;
					const double *q = b->rest[j];
					double w[3] = { 0, 0, 0 };

					w[a] = 1;
					d->xi[3 + a] = 1;
					/* v = -w x q */
					d->xi[0] = -(w[1] * q[2] - w[2] * q[1]);
					d->xi[1] = -(w[2] * q[0] - w[0] * q[2]);
					d->xi[2] = -(w[0] * q[1] - w[1] * q[0]);
				} else {
					d->xi[ch] = 1;
				}
				b->dof_of_channel[d->channel] = k;
				k++;
			}
		b->count[j] = k - b->first[j];
	}
	*out = b;
	return 0;
}

void trk_body_destroy(struct trk_body *b)
{
	if (!b)
		return;
	free(b->parent);
	free(b->rest);
	free(b->first);
	free(b->count);
	free(b->dofs);
	free(b->dof_of_channel);
	free(b);
}

int trk_body_n_joints(const struct trk_body *b)
{
	return b->n_joints;
}

int trk_body_n_dofs(const struct trk_body *b)
{
	return b->n_dofs;
}

int trk_body_dof_joint(const struct trk_body *b, int k)
{
	return b->dofs[b->dof_of_channel[k]].joint;
}

int trk_body_dof_rotation(const struct trk_body *b, int k)
{
	return b->dofs[b->dof_of_channel[k]].rotation;
}

int trk_body_dof_moves(const struct trk_body *b, int k, int j)
{
	int owner = trk_body_dof_joint(b, k);

	for (; j >= 0; j = b->parent[j])
		if (j == owner)
			return 1;
	return 0;
}

/* a = a * (r, t) for rigid transforms. */
static void compose_right(struct mo_xform *a, const double r[9], const double t[3])
{
	double at[3];

	mo_mat_vec(a->r, t, at);
	for (int i = 0; i < 3; i++)
		a->t[i] += at[i];
	mo_mat_mul(a->r, r, a->r);
}

/* Ad_g xi = (R v + t x (R w), R w). */
static void adjoint(const struct mo_xform *g, const double xi[6], double out[6])
{
	double rv[3], rw[3];

	mo_mat_vec(g->r, xi, rv);
	mo_mat_vec(g->r, xi + 3, rw);
	out[0] = rv[0] + g->t[1] * rw[2] - g->t[2] * rw[1];
	out[1] = rv[1] + g->t[2] * rw[0] - g->t[0] * rw[2];
	out[2] = rv[2] + g->t[0] * rw[1] - g->t[1] * rw[0];
	out[3] = rw[0];
	out[4] = rw[1];
	out[5] = rw[2];
}

static void pose(const struct trk_body *b, const double *values, struct mo_xform *world,
		 double (*twist)[6])
{
	static const struct mo_xform identity = { { 1, 0, 0, 0, 1, 0, 0, 0, 1 }, { 0, 0, 0 } };

	/* world[j] holds E_j while the chain is walked (parents come first), and becomes
	 * E_j * (I, q_j) at the end of j's step; E_parent is recovered from the parent's. */
	for (int j = 0; j < b->n_joints; j++) {
		struct mo_xform e = identity;
		int p = b->parent[j];

		if (p >= 0) {
			/* E_parent = world_parent * (I, -q_parent). */
			double back[3];

			e = world[p];
			mo_mat_vec(e.r, b->rest[p], back);
			for (int i = 0; i < 3; i++)
				e.t[i] -= back[i];
		}
		for (int k = b->first[j]; k < b->first[j] + b->count[j]; k++) {
			const struct dof *d = &b->dofs[k];
			double theta = values[d->channel] * (d->rotation ? M_PI / 180 : 1.0);
			double r[9], t[3];

			if (twist)
				adjoint(&e, d->xi, twist[d->channel]);
			mo_twist_exp(d->xi, theta, r, t);
			compose_right(&e, r, t);
		}
		double q[3];

		mo_mat_vec(e.r, b->rest[j], q);
		world[j] = e;
		for (int i = 0; i < 3; i++)
			world[j].t[i] += q[i];
	}
}

void trk_body_pose(const struct trk_body *b, const double *values, struct mo_xform *world)
{
	pose(b, values, world, NULL);
}

void trk_body_twists(const struct trk_body *b, const double *values, struct mo_xform *world,
		     double (*twist)[6])
{
	pose(b, values, world, twist);
}
