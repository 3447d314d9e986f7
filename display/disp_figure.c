/* SPDX-License-Identifier: MIT */
/* disp_figure: a BVH skeleton made into a figure to draw: its scale in metres from bone
 * lengths, limb radii from joint names, the floor and centroid track over its take, and
 * the placed joint positions of one pose. */
#include "display/disp_private.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "common/xalloc.h"

#define FIGURE_HEIGHT_M 1.65f  /* head joint above the soles, what bone lengths are scaled to */
#define TRACK_SMOOTH_S 0.6     /* centroid box filter half width, for a calm camera */

static bool name_has(const char *name, const char *word)
{
	size_t n = strlen(word);

	for (const char *p = name; *p; p++)
		if (!strncasecmp(p, word, n))
			return true;
	return false;
}

static bool is_trunk(const char *name)
{
	static const char *const words[] = { "spine", "chest", "back", "pelvis", "torso",
					     "abdomen", "waist", "hips" };
	for (size_t i = 0; i < sizeof(words) / sizeof(words[0]); i++)
		if (name_has(name, words[i]))
			return true;
	return false;
}

static double offset_len(const struct mo_joint *j)
{
	return sqrt(j->offset[0] * j->offset[0] + j->offset[1] * j->offset[1] +
		    j->offset[2] * j->offset[2]);
}

static bool has_position(const struct mo_joint *j)
{
	for (int c = 0; c < j->n_channels; c++)
		if (j->channels[c] <= MO_ZPOS)
			return true;
	return false;
}

static int find_head(const struct mo_motion *m)
{
	for (int j = 0; j < m->n_joints; j++)
		if (!m->joints[j].end_site && name_has(m->joints[j].name, "head") &&
		    !name_has(m->joints[j].name, "headend"))
			return j;
	return -1;
}

/* Length of the bone chain from joint a up to its ancestor b (file units). */
static double chain_len(const struct mo_motion *m, int a, int b)
{
	double l = 0;

	for (int j = a; j >= 0 && j != b; j = m->joints[j].parent)
		l += offset_len(&m->joints[j]);
	return l;
}

static bool descends(const struct mo_motion *m, int j, int ancestor)
{
	for (; j >= 0; j = m->joints[j].parent)
		if (j == ancestor)
			return true;
	return false;
}

/* Height of the figure from its bone lengths, independent of the motion: from the head
 * down to the branching point of the body, then down the longest other branch (a leg). */
static double skeleton_height(const struct mo_motion *m, int head)
{
	if (head < 0)
		return mo_skeleton_size(m) * 0.7;
	/* The branching point: the deepest ancestor of the head with another child branch
	 * that is longer than the head's distance to it is the hips for any human rig; we
	 * take the ancestor that maximises head chain + other branch. */
	double best = 0;
	for (int b = m->joints[head].parent; b >= 0; b = m->joints[b].parent) {
		double up = chain_len(m, head, b), down = 0;
		for (int j = 0; j < m->n_joints; j++) {
			bool leaf = j + 1 >= m->n_joints || m->joints[j + 1].parent != j;
			if (!leaf || !descends(m, j, b) || descends(m, j, m->joints[head].parent))
				continue;
			/* Skip the branch holding the head (arms hang off the chest). */
			int c = j;
			while (m->joints[c].parent != b)
				c = m->joints[c].parent;
			if (descends(m, head, c))
				continue;
			double l = chain_len(m, j, b);
			if (l > down)
				down = l;
		}
		if (up + down > best)
			best = up + down;
	}
	return best > 0 ? best : mo_skeleton_size(m) * 0.7;
}

/* Bone and joint radii, metres: a thick trunk, medium hip/shoulder links, limbs by length. */
static void build_radii(struct figure *f)
{
	const struct mo_motion *m = f->m;

	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];
		int p = jt->parent;
		float len = (float)offset_len(jt) * f->scale, r;

		f->bone_r[j] = 0;
		if (p < 0 || len < 1e-3f)
			continue;
		/* A root that carries no rotation and whose child moves freely (Bandai's
		 * joint_Root at the origin, Hips with the global translation): no bone. */
		if (m->joints[p].parent < 0 && has_position(jt))
			continue;
		const char *cn = jt->end_site ? m->joints[p].name : jt->name;
		if (is_trunk(cn) && !jt->end_site)
			r = 0.068f;
		else if (name_has(cn, "neck") || (j == f->head_tip && p == f->head))
			r = 0.042f;
		else if (p == f->head || descends(m, p, f->head))
			r = 0.02f;   /* face bones of big rigs: inside the head sphere */
		else if (is_trunk(m->joints[p].name) || name_has(m->joints[p].name, "hip") ||
			 m->joints[p].parent < 0)
			r = 0.05f;
		else
			r = fminf(fmaxf(0.13f * len, 0.016f), 0.058f);
		f->bone_r[j] = r;
	}
	for (int j = 0; j < m->n_joints; j++)
		f->joint_r[j] = 0;
	for (int j = 0; j < m->n_joints; j++) {
		int p = m->joints[j].parent;
		float r = f->bone_r[j] * 1.04f;
		if (r <= 0)
			continue;
		if (r > f->joint_r[j])
			f->joint_r[j] = r;
		if (r > f->joint_r[p])
			f->joint_r[p] = r;
	}
	f->head_tip = -1;
	if (f->head >= 0)
		for (int j = f->head + 1; j < m->n_joints && descends(m, j, f->head); j++)
			if (m->joints[j].parent == f->head && offset_len(&m->joints[j]) * f->scale > 0.02) {
				f->head_tip = j;
				break;
			}
}

void figure_init(struct figure *f, const struct mo_motion *m, const char *name)
{
	f->m = m;
	f->name = xstrdup(name ? name : "");
	f->head = find_head(m);
	double h = skeleton_height(m, f->head);
	f->scale = h > 0 ? FIGURE_HEIGHT_M / (float)h : 1.0f;
	f->bone_r = xcalloc((size_t)m->n_joints, sizeof(float));
	f->joint_r = xcalloc((size_t)m->n_joints, sizeof(float));
	f->world = xcalloc((size_t)m->n_joints, sizeof(*f->world));
	f->pos = xcalloc((size_t)m->n_joints, sizeof(*f->pos));
	f->head_tip = -1;
	build_radii(f);
	build_radii(f);   /* again, now that head_tip is known */
}

void figure_free(struct figure *f)
{
	free(f->name);
	free(f->bone_r);
	free(f->joint_r);
	free(f->world);
	free(f->pos);
	free(f->track);
	memset(f, 0, sizeof(*f));
}

/* Floor height, start position and the smoothed centroid track over the whole take. */
void figure_analyse(struct figure *f)
{
	const struct mo_motion *m = f->m;
	size_t n = m->n_frames;
	double lo = INFINITY;
	double (*c)[2] = xcalloc(n ? n : 1, sizeof(*c));

	for (size_t i = 0; i < n; i++) {
		mo_fk(m, mo_frame(m, i), f->world);
		double sx = 0, sz = 0;
		int k = 0;
		for (int j = 0; j < m->n_joints; j++) {
			if (f->joint_r[j] <= 0)
				continue;
			if (f->world[j].t[1] < lo)
				lo = f->world[j].t[1];
			sx += f->world[j].t[0], sz += f->world[j].t[2], k++;
		}
		c[i][0] = k ? sx / k : 0;
		c[i][1] = k ? sz / k : 0;
	}
	f->floor_y = isfinite(lo) ? lo : 0;
	f->start_x = n ? c[0][0] : 0;
	f->start_z = n ? c[0][1] : 0;
	/* Box filter over +-TRACK_SMOOTH_S with running sums. */
	f->track = xcalloc(n ? n : 1, sizeof(*f->track));
	long half = m->frame_time > 0 ? lround(TRACK_SMOOTH_S / m->frame_time) : 0;
	double ax = 0, az = 0;
	long lo_i = 0, hi_i = -1;
	for (long i = 0; i < (long)n; i++) {
		long a = i - half < 0 ? 0 : i - half, b = i + half >= (long)n ? (long)n - 1 : i + half;
		while (hi_i < b)
			hi_i++, ax += c[hi_i][0], az += c[hi_i][1];
		while (lo_i < a)
			ax -= c[lo_i][0], az -= c[lo_i][1], lo_i++;
		double k = (double)(hi_i - lo_i + 1);
		f->track[i][0] = (float)((ax / k - f->start_x) * f->scale);
		f->track[i][1] = (float)((az / k - f->start_z) * f->scale);
	}
	free(c);
}

void figure_pose(struct disp_view *v, struct figure *f, const double *values)
{
	(void)v;
	mo_fk(f->m, values, f->world);
	if (f->ground_each_pose) {
		double lo = INFINITY;
		for (int j = 0; j < f->m->n_joints; j++)
			if (f->joint_r[j] > 0 && f->world[j].t[1] < lo)
				lo = f->world[j].t[1];
		f->floor_y = isfinite(lo) ? lo : 0;
	}
	for (int j = 0; j < f->m->n_joints; j++) {
		const double *t = f->world[j].t;
		f->pos[j] = v3_add(v3((float)((t[0] - f->start_x) * f->scale),
				      (float)((t[1] - f->floor_y) * f->scale),
				      (float)((t[2] - f->start_z) * f->scale)),
				   f->offset);
	}
	f->valid = true;
}

