/* SPDX-License-Identifier: MIT */
/* mo_ops: whole-motion operations: resampling to another frame time, and conversion of
 * every joint to one rotation order.
 *
 * Both go through each joint's rotation matrix rather than its angles, so wrapped or
 * unwrapped input angles mean the same thing, and both write Euler angles chosen
 * (mo_mat_to_euler's `near`) closest to the previous output frame, so the curves they
 * produce are continuous and never spin by 360 degrees between frames.
 *
 * Resampling keeps the skeleton and channel layout. Its output frame k samples the input
 * at input frame k * step, step = frame_time / old frame time, and there are
 * floor((n_frames - 1) / step) + 1 frames: the last output frame is at or before the
 * last input frame, never extrapolated. Files print their frame time rounded
 * (.0083333, 0.016667: up to 2e-5 off), so a step within 1e-4 of an integer or of the
 * inverse of one is taken as exact (120 -> 30 fps picks every 4th frame, and 317
 * frames give 80). Other ratios are used as the frame times say.
 * A joint with three rotation channels on distinct axes is slerped; a joint with one
 * rotation channel is interpolated along the shorter arc of that angle (the same thing);
 * any other rotation layout (two channels, a repeated axis) cannot hold an arbitrary
 * slerped rotation, so each of its angles is interpolated on its own shorter arc. */
#define LOG_TAG "motion"
#include "motion/motion.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/log.h"
#include "common/xalloc.h"

#define RAD (M_PI / 180)

/* A joint's rotation layout: the channel offsets of its rotations within the frame. */
struct rot_layout {
	int n;				      /* rotation channels */
	int index[MO_MAX_CHANNELS_PER_JOINT]; /* channel indices in a frame's values */
	int axis[MO_MAX_CHANNELS_PER_JOINT];
	int order; /* enum mo_rot_order when n == 3 on distinct axes, else -1 */
};

static void rot_layout_of(const struct mo_joint *j, struct rot_layout *l)
{
	l->n = 0;
	for (int c = 0; c < j->n_channels; c++) {
		if (j->channels[c] < MO_XROT)
			continue;
		l->index[l->n] = j->first_channel + c;
		l->axis[l->n] = j->channels[c] - MO_XROT;
		l->n++;
	}
	l->order = l->n == 3 ? mo_rot_order_from_axes(l->axis[0], l->axis[1], l->axis[2]) : -1;
}

/* The joint's rotation in one frame: its elementary rotations in listed order. */
static void rot_matrix(const struct rot_layout *l, const double *values, double r[9])
{
	double e[9];

	mo_mat_identity(r);
	for (int i = 0; i < l->n; i++) {
		mo_rot_axis(l->axis[i], values[l->index[i]] * RAD, e);
		mo_mat_mul(r, e, r);
	}
}

/* A new motion with m's joints and the given channel lists (NULL: m's own). */
static struct mo_motion *copy_skeleton(const struct mo_motion *m, const uint8_t (*channels)[6],
				       const int *n_channels)
{
	struct mo_motion *out = mo_motion_create();

	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];

		mo_motion_add_joint(out, j->name, j->parent, j->offset,
				    channels ? channels[i] : j->channels,
				    n_channels ? n_channels[i] : j->n_channels, j->end_site);
	}
	out->frame_time = m->frame_time;
	return out;
}

/* a + t (b - a) along the shorter arc (degrees), as the 360-degree shift nearest near. */
static double lerp_angle(double a, double b, double t, double near)
{
	double d = b - a, x;

	d -= 360 * round(d / 360);
	x = a + t * d;
	return x + 360 * round((near - x) / 360);
}

struct mo_motion *mo_motion_resample(const struct mo_motion *m, double frame_time)
{
	struct mo_motion *out;
	struct rot_layout *lay;
	size_t n_out = 0;
	double step;

	if (!(frame_time > 0) || !isfinite(frame_time) || !(m->frame_time > 0)) {
		log_error("resample: frame times must be positive (have %g s, asked %g s)",
			  m->frame_time, frame_time);
		return NULL;
	}
	step = frame_time / m->frame_time;
	if (step >= 1 && fabs(step - round(step)) < 1e-4 * step)
		step = round(step);
	else if (step < 1 && fabs(1 / step - round(1 / step)) < 1e-4 / step)
		step = 1 / round(1 / step);
	out = copy_skeleton(m, NULL, NULL);
	out->frame_time = frame_time;
	if (m->n_frames > 0) {
		double span = (double)(m->n_frames - 1) / step;

		n_out = (size_t)floor(span + 1e-9) + 1;
	}
	mo_motion_set_frames(out, n_out);
	lay = xcalloc((size_t)(m->n_joints ? m->n_joints : 1), sizeof(*lay));
	for (int i = 0; i < m->n_joints; i++)
		rot_layout_of(&m->joints[i], &lay[i]);

	for (size_t k = 0; k < n_out; k++) {
		double s = (double)k * step;
		size_t i0 = (size_t)floor(s + 1e-9);
		double t = s - (double)i0;
		const double *a, *b;
		/* Continuity reference: the previous output frame, or for the first the input
		 * itself (so frame 0 keeps the input's own unwrapping). */
		const double *prev = k ? mo_frame(out, k - 1) : mo_frame(m, 0);
		double *o = mo_frame(out, k);

		if (i0 >= m->n_frames - 1) {
			i0 = m->n_frames - 1;
			t = 0;
		}
		t = fmin(fmax(t, 0), 1);
		a = mo_frame(m, i0);
		b = t > 0 ? mo_frame(m, i0 + 1) : a;

		for (int c = 0; c < m->n_channels; c++)
			o[c] = a[c] + t * (b[c] - a[c]); /* positions; rotations below */
		for (int i = 0; i < m->n_joints; i++) {
			const struct rot_layout *l = &lay[i];

			if (l->order >= 0) {
				double ra[9], rb[9], qa[4], qb[4], q[4], r[9], near[3], ang[3];

				rot_matrix(l, a, ra);
				rot_matrix(l, b, rb);
				mo_quat_from_mat(ra, qa);
				mo_quat_from_mat(rb, qb);
				mo_quat_slerp(qa, qb, t, q);
				mo_quat_to_mat(q, r);
				for (int n = 0; n < 3; n++)
					near[n] = prev[l->index[n]] * RAD;
				mo_mat_to_euler(l->order, r, near, ang);
				for (int n = 0; n < 3; n++)
					o[l->index[n]] = ang[n] / RAD;
			} else {
				for (int n = 0; n < l->n; n++) {
					int c = l->index[n];

					o[c] = lerp_angle(a[c], b[c], t, prev[c]);
				}
			}
		}
	}
	free(lay);
	return out;
}

/* Whether channel c of j is a position channel the reordered joint keeps: all of them,
 * except that of a repeated one (which the parser refuses but mo_motion_add_joint takes)
 * only the last, the one FK sees, so the joint never needs more than 3 + 3 channels. */
static bool keeps_position(const struct mo_joint *j, int c)
{
	if (j->channels[c] > MO_ZPOS)
		return false;
	for (int d = c + 1; d < j->n_channels; d++)
		if (j->channels[d] == j->channels[c])
			return false;
	return true;
}

struct mo_motion *mo_motion_reorder(const struct mo_motion *m, enum mo_rot_order order)
{
	uint8_t(*channels)[6];
	int *n_channels;
	struct rot_layout *lay;
	struct mo_motion *out;

	if ((unsigned)order >= 6) {
		log_error("reorder: no rotation order %d", (int)order);
		return NULL;
	}
	channels = xcalloc((size_t)(m->n_joints ? m->n_joints : 1), sizeof(*channels));
	n_channels = xcalloc((size_t)(m->n_joints ? m->n_joints : 1), sizeof(*n_channels));
	lay = xcalloc((size_t)(m->n_joints ? m->n_joints : 1), sizeof(*lay));

	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];
		int n = 0;

		rot_layout_of(j, &lay[i]);
		for (int c = 0; c < j->n_channels; c++)
			if (keeps_position(j, c))
				channels[i][n++] = j->channels[c];
		/* A joint that turns at all gets exactly three rotations, padded with zero
		 * angles if it had fewer; more than three (repeated axes) are folded in. */
		if (lay[i].n > 0)
			for (int a = 0; a < 3; a++)
				channels[i][n++] = (uint8_t)(MO_XROT + mo_rot_order_axis(order, a));
		n_channels[i] = n;
	}
	out = copy_skeleton(m, (const uint8_t(*)[6])channels, n_channels);
	mo_motion_set_frames(out, m->n_frames);

	for (size_t f = 0; f < m->n_frames; f++) {
		const double *in = mo_frame(m, f);
		double *o = mo_frame(out, f);

		for (int i = 0; i < m->n_joints; i++) {
			const struct mo_joint *j = &m->joints[i], *nj = &out->joints[i];
			const struct rot_layout *l = &lay[i];
			int n = 0;

			for (int c = 0; c < j->n_channels; c++)
				if (keeps_position(j, c))
					o[nj->first_channel + n++] = in[j->first_channel + c];
			if (l->n > 0) {
				double r[9], near[3], ang[3];
				const double *nearp = near;
				int first = nj->first_channel + n;

				rot_matrix(l, in, r);
				if (f > 0) {
					for (int a = 0; a < 3; a++)
						near[a] = mo_frame(out, f - 1)[first + a] * RAD;
				} else if (l->order == (int)order) {
					/* Same order: keep the input's own angles (and unwrapping).
					 */
					for (int a = 0; a < 3; a++)
						near[a] = in[l->index[a]] * RAD;
				} else {
					nearp = NULL;
				}
				mo_mat_to_euler(order, r, nearp, ang);
				for (int a = 0; a < 3; a++)
					o[first + a] = ang[a] / RAD;
			}
		}
	}
	free(channels);
	free(n_channels);
	free(lay);
	return out;
}
