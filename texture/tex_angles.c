/* SPDX-License-Identifier: MIT */
/* tex_angles: Euler channels made continuous before any filtering, and written back in
 * the file's own convention (wrapped to +-180 or free-running). */
#include "texture/texture.h"

#include <math.h>
#include <stdlib.h>

#include "common/xalloc.h"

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

		/* Shifts accumulate: after one wrap the whole rest of the curve moves. */
		if (step < -180.0 || step >= 180.0)
			shift -= 360.0 * floor((step + 180.0) / 360.0);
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
static double max_step(const double *x, size_t n)
{
	double worst = 0;

	for (size_t i = 1; i < n; i++)
		worst = fmax(worst, fabs(x[i] - x[i - 1]));
	return worst;
}

/* v shifted by whole turns to lie nearest ref. */
static double nearest_turn(double v, double ref)
{
	return v - 360.0 * round((v - ref) / 360.0);
}

/* Re-picks a joint's Euler triples frame by frame as the solution nearest the previous
 * frame's: per-channel unwrapping cannot undo the other flavour of jump, the flip to the
 * equivalent solution that files make near gimbal lock. For every Tait-Bryan order
 * R_i(a) R_j(b) R_k(c) = R_i(a + 180) R_j(180 - b) R_k(c + 180), so the two branches
 * (each up to whole turns) are compared directly, without trigonometry. c[i] is the
 * i-th listed rotation's curve of n samples. */
static void continuous_triple(double *const c[3], size_t n)
{
	for (size_t f = 1; f < n; f++) {
		double p[3] = { c[0][f - 1], c[1][f - 1], c[2][f - 1] };
		double s1[3], s2[3], d1 = 0, d2 = 0;

		for (int i = 0; i < 3; i++) {
			s1[i] = nearest_turn(c[i][f], p[i]);
			s2[i] = nearest_turn(i == 1 ? 180.0 - c[i][f] : c[i][f] + 180.0, p[i]);
			d1 += (s1[i] - p[i]) * (s1[i] - p[i]);
			d2 += (s2[i] - p[i]) * (s2[i] - p[i]);
		}
		for (int i = 0; i < 3; i++)
			c[i][f] = d2 < d1 ? s2[i] : s1[i];
	}
}

void tex_continuous_columns(const struct mo_joint *jt, double *cols, size_t n)
{
	double *rot[3];
	int n_rot = 0;
	bool jumps = false;

	for (int i = 0; i < jt->n_channels; i++)
		if (jt->channels[i] >= MO_XROT && n_rot < 3)
			rot[n_rot++] = cols + (size_t)i * n;
	/* Start every take on the same representative of its first rotation: the branch
	 * whose middle angle lies within +-90, each angle within [-180, 180). Otherwise a
	 * sketch and a take could describe the same pose on different branches, and their
	 * channels could not be compared one by one. */
	if (n_rot == 3 && fabs(nearest_turn(rot[1][0], 0)) > 90.0)
		for (size_t f = 0; f < n; f++) {
			rot[0][f] += 180.0;
			rot[1][f] = 180.0 - rot[1][f];
			rot[2][f] += 180.0;
		}
	for (int i = 0; i < n_rot; i++) {
		double shift = nearest_turn(rot[i][0], 0) - rot[i][0];

		for (size_t f = 0; f < n && shift != 0; f++)
			rot[i][f] += shift;
		tex_unwrap(rot[i], n, 1);
		/* More than 90 degrees in one frame is no real motion: a flip. */
		jumps |= max_step(rot[i], n) > 90.0;
	}
	if (jumps && n_rot == 3)
		continuous_triple(rot, n);
}

void tex_continuous_joint(const struct mo_motion *m, int joint, size_t first, double *out)
{
	const struct mo_joint *jt = &m->joints[joint];
	size_t n = m->n_frames - first;

	for (int i = 0; i < jt->n_channels; i++)
		for (size_t f = 0; f < n; f++)
			out[(size_t)i * n + f] = mo_frame(m, first + f)[jt->first_channel + i];
	tex_continuous_columns(jt, out, n);
}

void tex_make_continuous(struct mo_motion *m, size_t first)
{
	size_t n;
	double *buf;

	if (m->n_frames <= first + 1)
		return;
	n = m->n_frames - first;
	buf = xmalloc((size_t)MO_MAX_CHANNELS_PER_JOINT * n * sizeof(*buf));
	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];

		if (!jt->n_channels)
			continue;
		tex_continuous_joint(m, j, first, buf);
		for (int i = 0; i < jt->n_channels; i++)
			for (size_t f = 0; f < n; f++)
				mo_frame(m, first + f)[jt->first_channel + i] = buf[(size_t)i * n + f];
	}
	free(buf);
}

/* a shifted by whole turns (radians) to lie nearest ref. */
static double nearest_turn_rad(double a, double ref)
{
	return a - 2.0 * M_PI * round((a - ref) / (2.0 * M_PI));
}

void tex_quat_to_euler(const int axes[3], const double q[4], const double near[3],
		       double out[3])
{
	int i = axes[0], j = axes[1], k = axes[2];
	double s = (j - i + 3) % 3 == 1 ? 1.0 : -1.0, r[9], sb, cand[2][3], d[2] = { 0, 0 };

	mo_quat_to_mat(q, r);
	sb = s * r[i * 3 + k];
	if (fabs(sb) > 1.0 - 1e-12) {   /* gimbal lock: let the general routine decide */
		int order = mo_rot_order_from_axes(i, j, k);

		mo_mat_to_euler((enum mo_rot_order)order, r, near, out);
		return;
	}
	cand[0][0] = atan2(-s * r[j * 3 + k], r[k * 3 + k]);
	cand[0][1] = asin(sb);
	cand[0][2] = atan2(-s * r[i * 3 + j], r[i * 3 + i]);
	/* The other solution of every Tait-Bryan order. */
	cand[1][0] = cand[0][0] + M_PI;
	cand[1][1] = M_PI - cand[0][1];
	cand[1][2] = cand[0][2] + M_PI;
	for (int c = 0; c < 2; c++)
		for (int a = 0; a < 3; a++) {
			cand[c][a] = nearest_turn_rad(cand[c][a], near[a]);
			d[c] += (cand[c][a] - near[a]) * (cand[c][a] - near[a]);
		}
	for (int a = 0; a < 3; a++)
		out[a] = cand[d[1] < d[0]][a];
}
