/* SPDX-License-Identifier: MIT */
/* rnd_body: capsules along the bones of any BVH skeleton, radii by body part. */
#define _GNU_SOURCE /* strcasestr */
#define LOG_TAG "render"
#include "render/render.h"

#include <ctype.h>
#include <errno.h>
#include <fnmatch.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/file.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "render/rnd_private.h"

/* Body parts and their capsule radius as a fraction of stature. Stature is estimated
 * from the skeleton (see stature_of) so the table works for any unit. Fractions are
 * adult proportions, rounded up a little (a capsule has no waist): thigh 9 cm, shin
 * 7 cm, upper arm 6 cm, forearm 5 cm, torso 17 cm for a 1.6 m span of joints.
 * length_frac > 0 instead scales with the bone. */
struct part {
	const char *name;
	double stature_frac;
	double length_frac;
};

static const struct part parts[] = {
    {"hidden", 0, 0},	      {"head", 0.063, 0},   {"neck", 0.043, 0},	    {"torso", 0.107, 0},
    {"upper_torso", 0.10, 0}, {"pelvis", 0.063, 0}, {"clavicle", 0.044, 0}, {"upper_arm", 0.039, 0},
    {"forearm", 0.0315, 0},   {"hand", 0.028, 0},   {"finger", 0.0126, 0},  {"thigh", 0.058, 0},
    {"shin", 0.043, 0},	      {"foot", 0.033, 0},   {"toe", 0.025, 0},	    {"other", 0, 0.15},
};

enum {
	P_HIDDEN,
	P_HEAD,
	P_NECK,
	P_TORSO,
	P_UPPER_TORSO,
	P_PELVIS,
	P_CLAVICLE,
	P_UPPER_ARM,
	P_FOREARM,
	P_HAND,
	P_FINGER,
	P_THIGH,
	P_SHIN,
	P_FOOT,
	P_TOE,
	P_OTHER,
};

static bool has(const char *lower, const char *const *words)
{
	for (; *words; words++)
		if (strstr(lower, *words))
			return true;
	return false;
}

static void lowercase(const char *s, char *out, size_t size)
{
	size_t i = 0;

	for (; s[i] && i + 1 < size; i++)
		out[i] = (char)tolower((unsigned char)s[i]);
	out[i] = 0;
}

/* Classifies the bone owner -> child by names. The child's name says most: a bone that
 * ends at the knee is a thigh in every rig, whatever the owner is called (CMU
 * LeftUpLeg, Bandai UpperLeg_L, CC Thigh, 3dsMax LeftHip). */
static int classify(const char *owner_name, const char *child_name)
{
	static const char *const helper[] = {"sharebone", "facial", "jaw",  "tongue", "teeth",
					     "eye",	  "breast", "ribs", NULL};
	static const char *const fingerw[] = {"finger", "thumb", "index", "mid",
					      "ring",	"pinky", NULL};
	static const char *const handw[] = {"hand", "wrist", NULL};
	static const char *const toew[] = {"toe", NULL};
	static const char *const kneew[] = {"knee", "calf", "lowerleg", NULL};
	static const char *const anklew[] = {"foot", "ankle", NULL};
	static const char *const elboww[] = {"forearm", "lowerarm", "elbow", NULL};
	static const char *const armw[] = {"arm", "shoulder", NULL};
	static const char *const headw[] = {"head", NULL};
	static const char *const neckw[] = {"neck", NULL};
	static const char *const hipw[] = {"upleg", "upperleg", "thigh", "hip", NULL};
	static const char *const torsow[] = {"spine",  "chest",	  "back",  "waist", "hip",
					     "pelvis", "abdomen", "torso", "root",  NULL};
	char o[128], c[128];

	lowercase(owner_name, o, sizeof(o));
	lowercase(child_name ? child_name : "", c, sizeof(c));
	/* Twist bones run inside the limb they twist; drawing both would z-fight. */
	if (has(o, helper) || has(c, helper) ||
	    ((strstr(o, "twist") || strstr(c, "twist")) && !strstr(o, "neck") &&
	     !strstr(c, "neck")))
		return P_HIDDEN;
	if (has(o, toew))
		return P_TOE;
	if (has(o, fingerw))
		return P_FINGER;
	if (has(o, handw))
		return P_HAND;
	if (has(c, toew))
		return P_FOOT;
	if (has(c, anklew))
		return P_SHIN;
	if (has(c, kneew) || (strstr(c, "leg") && !strstr(c, "upleg") && !strstr(c, "upperleg")))
		return P_THIGH;
	if (has(c, handw))
		return P_FOREARM;
	if (has(c, elboww))
		return P_UPPER_ARM;
	if (has(c, armw) || strstr(c, "collar") || strstr(c, "clavicle"))
		return P_CLAVICLE;
	if (has(o, headw))
		return P_HEAD;
	if (has(c, headw) || has(o, neckw))
		return P_NECK;
	if (has(c, neckw))
		return P_UPPER_TORSO;
	if (has(c, hipw))
		return P_PELVIS;
	if (has(o, torsow) || has(c, torsow))
		return P_TORSO;
	return P_OTHER;
}

/* A joint whose position channels change over the motion moves freely (a root's
 * translation, or CC's RL_BoneRoot -> hip): no bone joins it to its parent. Bandai has
 * position channels on every joint, constant at the bone vector: those are bones. */
static bool free_joint(const struct mo_motion *m, int j)
{
	const struct mo_joint *jt = &m->joints[j];

	for (int k = 0; k < jt->n_channels; k++) {
		int ch = jt->first_channel + k;
		double v0;

		if (jt->channels[k] > MO_ZPOS || m->n_frames == 0)
			continue;
		v0 = mo_frame(m, 0)[ch];
		for (size_t f = 1; f < m->n_frames; f++)
			if (fabs(mo_frame(m, f)[ch] - v0) > 1e-6 * (1.0 + fabs(v0)))
				return true;
	}
	return false;
}

/* Stature estimate: the longest path through the skeleton's bones (toe to fingertip),
 * which for the human rigs here (CMU, 3dsMax CMU, Bandai, CC) is 1.35-1.55 x the
 * height spanned by the joints of a standing pose, whatever the units and joint count;
 * 1.45 is the middle. */
static double stature_of(const struct mo_motion *m, const double *bone_len, const bool *bone)
{
	int n = m->n_joints;
	double *down = xcalloc((size_t)n, sizeof(double)); /* longest path down from j */
	double best = 0;

	for (int j = n - 1; j >= 0; j--) {
		double first = 0, second = 0;

		for (int c = j + 1; c < n; c++) {
			double len;

			if (m->joints[c].parent != j || !bone[c])
				continue;
			len = down[c] + fmax(0.0, bone_len[c]);
			if (len > first) {
				second = first;
				first = len;
			} else if (len > second) {
				second = len;
			}
		}
		down[j] = first;
		best = fmax(best, first + second);
	}
	free(down);
	return best / 1.45;
}

/* Reads and parses a shape file. */
static int read_shape_file(const char *path, struct rnd_shape **shape)
{
	uint8_t *data;
	size_t len;
	int err = file_read_all(path, &data, &len);

	*shape = NULL;
	if (err < 0)
		return err;
	err = rnd_shape_parse(data, len, path, shape);
	free(data);
	return err;
}

static void add_segment(struct rnd_body *body, int owner, int child, const double a[3],
			const double b[3], double radius, const char *part)
{
	struct rnd_segment *s;

	body->seg = xreallocarray(body->seg, (size_t)body->n_segments + 1, sizeof(*body->seg));
	s = &body->seg[body->n_segments++];
	s->joint = owner;
	s->child = child;
	memcpy(s->a, a, sizeof(s->a));
	memcpy(s->b, b, sizeof(s->b));
	s->radius = radius;
	s->part = part;
}

/* Local vector of world point x in joint frame w: R^T (x - t). */
static void to_local(const struct mo_xform *w, const double x[3], double out[3])
{
	double d[3];

	v3_sub(x, w->t, d);
	for (int i = 0; i < 3; i++)
		out[i] = w->r[i] * d[0] + w->r[3 + i] * d[1] + w->r[6 + i] * d[2];
}

static bool is_head_joint(const struct mo_joint *jt)
{
	char lower[128];

	lowercase(jt->name, lower, sizeof(lower));
	return !jt->end_site && strstr(lower, "head") && !strstr(lower, "end") &&
	       !strstr(lower, "top");
}

int rnd_body_create(const struct mo_motion *m, size_t frame0, const char *shape_path,
		    struct rnd_body **out)
{
	struct rnd_body *body;
	struct rnd_shape *shape = NULL;
	int n = m->n_joints, err = 0;
	struct mo_xform *world;
	double *len;
	bool *bone;
	int *part;
	static const double zero[3] = {0, 0, 0};

	*out = NULL;
	if (n <= 0 || m->n_frames == 0 || frame0 >= m->n_frames) {
		log_error("the motion has no joints or no frame %zu", frame0);
		return -EINVAL;
	}
	if (shape_path) {
		err = read_shape_file(shape_path, &shape);
		if (err < 0)
			goto done;
	}
	body = xcalloc(1, sizeof(*body));
	body->n_joints = n;
	world = xcalloc((size_t)n, sizeof(*world));
	len = xcalloc((size_t)n, sizeof(double));
	bone = xcalloc((size_t)n, sizeof(bool));
	part = xcalloc((size_t)n, sizeof(int));
	for (int c = 0; c < n; c++)
		len[c] = -1; /* no bone: a root or a free joint */
	mo_fk(m, mo_frame(m, frame0), world);
	for (int c = 0; c < n; c++) {
		int p = m->joints[c].parent;
		double v[3];

		if (p < 0 || free_joint(m, c))
			continue;
		part[c] = classify(m->joints[p].name, m->joints[c].name);
		/* A root named like CC's RL_BoneRoot is the character's ground reference,
		 * not a body part: the "bone" from it to the hips is a stick to the floor. */
		if (m->joints[p].parent < 0 && strcasestr(m->joints[p].name, "root"))
			part[c] = P_HIDDEN;
		to_local(&world[p], world[c].t, v);
		len[c] = sqrt(v3_dot(v, v));
		/* Helper bones stay out of the stature too: they are not the body's size. */
		bone[c] = part[c] != P_HIDDEN;
	}
	body->stature = stature_of(m, len, bone);
	if (!(body->stature > 0))
		body->stature = fmax(mo_skeleton_size(m), 1.0);

	for (int c = 0; c < n; c++) {
		int p = m->joints[c].parent;
		double v[3], radius;
		const struct rnd_shape_rule *rule;

		if (len[c] < 1e-6 * body->stature)
			continue;
		radius = parts[part[c]].stature_frac * body->stature +
			 parts[part[c]].length_frac * len[c];
		rule = rnd_shape_match(shape, m->joints[p].name, m->joints[c].name);
		if (rule)
			radius = rule->radius;
		if (!(radius > 0))
			continue;
		to_local(&world[p], world[c].t, v);
		add_segment(body, p, c, zero, v, radius, parts[part[c]].name);
	}

	/* Bandai's head End Site sits on the head joint and CC's head has only face bones:
	 * give a head with no bone above it a cap along the neck's direction, held in the
	 * head's own frame so it turns with the head. */
	for (int j = 0; j < n; j++) {
		int p = m->joints[j].parent;
		double d[3] = {0, 1, 0}, a[3], b[3], h = body->stature, radius = 0.063 * h;
		bool capped = false;
		const struct rnd_shape_rule *rule;

		if (!is_head_joint(&m->joints[j]))
			continue;
		for (int s = 0; s < body->n_segments; s++)
			if (body->seg[s].joint == j)
				capped = true;
		if (capped)
			continue;
		if (p >= 0) {
			double w[3], nrm;

			v3_sub(world[j].t, world[p].t, w);
			nrm = sqrt(v3_dot(w, w));
			if (nrm > 1e-9 * h) {
				for (int i = 0; i < 3; i++)
					w[i] = world[j].t[i] + w[i] / nrm;
				to_local(&world[j], w, d);
			}
		}
		rule = rnd_shape_match(shape, m->joints[j].name, "cap");
		if (rule)
			radius = rule->radius;
		if (!(radius > 0))
			continue;
		for (int i = 0; i < 3; i++) {
			a[i] = d[i] * 0.069 * h;
			b[i] = d[i] * 0.095 * h;
		}
		add_segment(body, j, -1, a, b, radius, "head");
	}
	free(world);
	free(len);
	free(bone);
	free(part);
	if (body->n_segments == 0) {
		log_error("the skeleton has no bone to draw");
		rnd_body_destroy(body);
		err = -EINVAL;
		goto done;
	}
	*out = body;
done:
	rnd_shape_destroy(shape);
	return err;
}

void rnd_body_destroy(struct rnd_body *body)
{
	if (!body)
		return;
	free(body->seg);
	free(body);
}

void rnd_segment_world(const struct rnd_segment *s, const struct mo_xform *world, double a[3],
		       double b[3])
{
	const struct mo_xform *w = &world[s->joint];

	xform_point(w->r, w->t, s->a, a);
	xform_point(w->r, w->t, s->b, b);
}

/* After Inigo Quilez's capsule intersection: the infinite cylinder first, then the
 * sphere cap at the end the hit falls beyond. */
double rnd_ray_capsule(const double o[3], const double d[3], const double a[3], const double b[3],
		       double r)
{
	double ba[3], oa[3], oc[3];
	double baba, bard, baoa, rdoa, oaoa, qa, qb, qc, h, t, y;

	v3_sub(b, a, ba);
	v3_sub(o, a, oa);
	baba = v3_dot(ba, ba);
	bard = v3_dot(ba, d);
	baoa = v3_dot(ba, oa);
	rdoa = v3_dot(d, oa);
	oaoa = v3_dot(oa, oa);
	qa = baba - bard * bard;
	qb = baba * rdoa - baoa * bard;
	qc = baba * oaoa - baoa * baoa - r * r * baba;
	if (qa > 1e-12 * baba) {
		h = qb * qb - qa * qc;
		if (h < 0)
			return -1;
		t = (-qb - sqrt(h)) / qa;
		y = baoa + t * bard;
		if (y > 0 && y < baba)
			return t > 0 ? t : -1;
		if (y <= 0)
			memcpy(oc, oa, sizeof(oc));
		else
			v3_sub(o, b, oc);
	} else {
		/* Along the axis (or a sphere): the cap the ray meets first. */
		if (bard >= 0)
			memcpy(oc, oa, sizeof(oc));
		else
			v3_sub(o, b, oc);
	}
	qb = v3_dot(d, oc);
	qc = v3_dot(oc, oc) - r * r;
	h = qb * qb - qc;
	if (h < 0)
		return -1;
	t = -qb - sqrt(h);
	return t > 0 ? t : -1;
}

bool rnd_joint_visible(const struct rnd_body *body, const struct rnd_camera *cam,
		       const struct mo_xform *world, int joint)
{
	double uv[2], depth, o[3], d[3], tj, t_touch = INFINITY, t_other = INFINITY;

	if (!rnd_project(cam, world[joint].t, uv, &depth))
		return false;
	if (!(uv[0] >= -0.5 && uv[0] < cam->width - 0.5 && uv[1] >= -0.5 &&
	      uv[1] < cam->height - 0.5))
		return false;
	rnd_pixel_ray(cam, uv[0], uv[1], o, d);
	{
		double w[3];

		v3_sub(world[joint].t, o, w);
		tj = v3_dot(w, d);
	}
	for (int s = 0; s < body->n_segments; s++) {
		const struct rnd_segment *sg = &body->seg[s];
		double a[3], b[3], t;

		rnd_segment_world(sg, world, a, b);
		t = rnd_ray_capsule(o, d, a, b, sg->radius);
		if (t < 0 || t >= tj)
			continue;
		if (sg->joint == joint || sg->child == joint)
			t_touch = fmin(t_touch, t);
		else
			t_other = fmin(t_other, t);
	}
	return t_other == INFINITY || t_touch <= t_other;
}

void rnd_body_bounds(const struct rnd_body *body, const struct mo_motion *m, size_t first,
		     size_t last, size_t step, double lo[3], double hi[3])
{
	struct mo_xform *world = xcalloc((size_t)m->n_joints, sizeof(*world));

	for (int i = 0; i < 3; i++) {
		lo[i] = INFINITY;
		hi[i] = -INFINITY;
	}
	if (step == 0)
		step = 1;
	if (last > m->n_frames)
		last = m->n_frames;
	for (size_t f = first; f < last; f += step) {
		mo_fk(m, mo_frame(m, f), world);
		for (int s = 0; s < body->n_segments; s++) {
			double a[3], b[3], r = body->seg[s].radius;

			rnd_segment_world(&body->seg[s], world, a, b);
			for (int i = 0; i < 3; i++) {
				lo[i] = fmin(lo[i], fmin(a[i], b[i]) - r);
				hi[i] = fmax(hi[i], fmax(a[i], b[i]) + r);
			}
		}
	}
	free(world);
}
