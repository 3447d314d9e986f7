/* SPDX-License-Identifier: MIT */
/* tex_angles: Euler channels made continuous before any filtering, and written back in
 * the file's own convention (wrapped to +-180 or free-running). */
#include "texture/texture.h"

#include <math.h>

bool tex_channel_is_rotation(const struct mo_motion *m, int ch)
{
	int j = mo_channel_joint(m, ch);

	if (j < 0)
		return false;
	return m->joints[j].channels[ch - m->joints[j].first_channel] >= MO_XROT;
}

void tex_unwrap(double *x, size_t n, size_t stride)
{
	double shift = 0;

	for (size_t i = 1; i < n; i++) {
		double raw_prev = x[(i - 1) * stride] - shift;   /* the file's value */
		double step = x[i * stride] - raw_prev;
		double k = floor((step + 180.0) / 360.0);

		/* Shifts accumulate: after one wrap the whole rest of the curve moves. */
		shift -= 360.0 * k;
		x[i * stride] += shift;
	}
}

void tex_wrap180(double *x, size_t n, size_t stride)
{
	for (size_t i = 0; i < n; i++) {
		double v = x[i * stride];

		x[i * stride] = v - 360.0 * floor((v + 180.0) / 360.0);
	}
}

bool tex_channel_is_wrapped(const struct mo_motion *m, int ch)
{
	/* A little slack: files write 180.0001 for a wrapped 180. */
	for (size_t f = 0; f < m->n_frames; f++)
		if (fabs(mo_frame(m, f)[ch]) > 180.01)
			return false;
	return true;
}

static double frame_jump(const struct mo_motion *m, size_t f)
{
	const double *a = mo_frame(m, f), *b = mo_frame(m, f + 1);
	double worst = 0;

	for (int c = 0; c < m->n_channels; c++) {
		double d;

		if (!tex_channel_is_rotation(m, c))
			continue;
		d = fabs(b[c] - a[c]);
		d = fmin(d, fabs(360.0 - fmod(d, 360.0)));   /* a wrap is not a jump */
		worst = fmax(worst, d);
	}
	return worst;
}

bool tex_has_reference_frame(const struct mo_motion *m)
{
	const double *v;
	double typical = 0;
	size_t n_typ = 0;
	int n_rot = 0;

	if (m->n_frames < 3)
		return false;
	v = mo_frame(m, 0);
	for (int c = 0; c < m->n_channels; c++) {
		if (!tex_channel_is_rotation(m, c))
			continue;
		n_rot++;
		if (fabs(v[c] - round(v[c])) > 1e-9)
			return false;
	}
	if (!n_rot)
		return false;
	/* The mean worst step of the next frames: the T-pose jumps by tens of degrees. */
	for (size_t f = 1; f + 1 < m->n_frames && f <= 60; f++, n_typ++)
		typical += frame_jump(m, f);
	typical /= (double)n_typ;
	return frame_jump(m, 0) > 10.0 * typical + 5.0;
}

/* Largest step between neighbouring samples. */
static double max_step(const double *x, size_t n, size_t stride)
{
	double worst = 0;

	for (size_t i = 1; i < n; i++)
		worst = fmax(worst, fabs(x[i * stride] - x[(i - 1) * stride]));
	return worst;
}

/* Re-picks a joint's Euler triples frame by frame as the solution nearest the previous
 * frame's: per-channel unwrapping cannot undo the other flavour of jump, the flip to the
 * equivalent (a + 180, 180 - b, c + 180) that files make near gimbal lock. */
static void continuous_triple(struct mo_motion *m, const int ch[3], size_t first)
{
	const double deg = M_PI / 180.0;
	int axes[3], order;
	double prev[3];

	for (int i = 0; i < 3; i++)
		axes[i] = mo_channel_joint(m, ch[i]) >= 0 ?
			  (int)(m->joints[mo_channel_joint(m, ch[i])].channels[ch[i] -
			   m->joints[mo_channel_joint(m, ch[i])].first_channel]) - MO_XROT : -1;
	order = mo_rot_order_from_axes(axes[0], axes[1], axes[2]);
	if (order < 0)
		return;
	for (int i = 0; i < 3; i++)
		prev[i] = mo_frame(m, first)[ch[i]] * deg;   /* start on the file's own values */
	for (size_t f = first + 1; f < m->n_frames; f++) {
		double *v = mo_frame(m, f), a[3], r[9];

		for (int i = 0; i < 3; i++)
			a[i] = v[ch[i]] * deg;
		mo_euler_to_mat((enum mo_rot_order)order, a, r);
		mo_mat_to_euler((enum mo_rot_order)order, r, prev, a);
		for (int i = 0; i < 3; i++) {
			v[ch[i]] = a[i] / deg;
			prev[i] = a[i];
		}
	}
}

void tex_make_continuous(struct mo_motion *m, size_t first)
{
	size_t n, stride = (size_t)m->n_channels;

	if (m->n_frames <= first + 1)
		return;
	n = m->n_frames - first;
	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];
		int rot[3], n_rot = 0;
		bool jumps = false;

		for (int i = 0; i < jt->n_channels; i++)
			if (jt->channels[i] >= MO_XROT && n_rot < 3)
				rot[n_rot++] = jt->first_channel + i;
		for (int i = 0; i < n_rot; i++) {
			double *x = mo_frame(m, first) + rot[i];

			tex_unwrap(x, n, stride);
			/* More than 90 degrees in one frame is no real motion: a flip. */
			jumps |= max_step(x, n, stride) > 90.0;
		}
		if (jumps && n_rot == 3)
			continuous_triple(m, rot, first);
	}
}
