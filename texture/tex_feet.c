/* SPDX-License-Identifier: MIT */
/* tex_feet: keeps the feet planted where the sketch has them on the floor (the IK pass
 * of section 5.4.1). Contacts are found in the sketch by forward kinematics (foot low and
 * still); over each contact the result's hip and knee are turned, frame by frame, by an
 * analytic two-bone IK so the foot sits on the sketch's planted point, faded in and out
 * over a few frames so the correction itself makes no step. Only the hip and knee
 * rotation channels of the planted legs change, and only near contacts. Y is up. */
#define LOG_TAG "texture"
#include "texture/texture.h"

#include <errno.h>
#include <fnmatch.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "common/log.h"
#include "common/xalloc.h"

void tex_plant_options_default(struct tex_plant_options *o)
{
	*o = (struct tex_plant_options){
		.height_tol = 0.05, .speed_tol = 0.3, .min_frames = 3, .blend = 5,
	};
}

/* The three rotation channels of joint j and their order; false if it has no triple. */
static bool rotation_triple(const struct mo_motion *m, int j, int ch[3],
			    enum mo_rot_order *order)
{
	const struct mo_joint *jt = &m->joints[j];
	int axes[3], k = 0, o;

	for (int i = 0; i < jt->n_channels; i++)
		if (jt->channels[i] >= MO_XROT) {
			if (k == 3)
				return false;
			axes[k] = jt->channels[i] - MO_XROT;
			ch[k++] = jt->first_channel + i;
		}
	if (k != 3 || (o = mo_rot_order_from_axes(axes[0], axes[1], axes[2])) < 0)
		return false;
	*order = (enum mo_rot_order)o;
	return true;
}

/* A foot the IK can move: its parent (knee) and grandparent (hip) rotate. */
static bool plantable(const struct mo_motion *m, int foot)
{
	int knee = m->joints[foot].parent, hip = knee >= 0 ? m->joints[knee].parent : -1;
	int ch[3];
	enum mo_rot_order order;

	return hip >= 0 && rotation_triple(m, knee, ch, &order) &&
	       rotation_triple(m, hip, ch, &order);
}

int tex_find_feet(const struct mo_motion *m, const char *globs, int *feet, int max,
		  char *err, size_t err_len)
{
	int n = 0;

	if (!globs || !*globs || !strcmp(globs, "auto")) {
		/* By name: the ankle joints of the common rigs (Foot_L, LeftFoot, LeftAnkle). */
		for (int j = 0; j < m->n_joints && n < max; j++) {
			const char *name = m->joints[j].name;
			bool foot = false;

			for (const char *p = name; *p && !foot; p++)
				foot = !strncasecmp(p, "foot", 4) || !strncasecmp(p, "ankle", 5);
			for (const char *p = name; *p && foot; p++)
				foot = strncasecmp(p, "toe", 3) && strncasecmp(p, "end", 3);
			if (foot && !m->joints[j].end_site && plantable(m, j))
				feet[n++] = j;
		}
		if (!n)
			snprintf(err, err_len, "no foot joint found by name (*Foot*, *Ankle*): "
				 "name them with --plant-feet JOINTS");
		return n ? n : -EINVAL;
	}
	char *copy = xstrdup(globs), *save = NULL;
	for (char *pat = strtok_r(copy, ",", &save); pat; pat = strtok_r(NULL, ",", &save)) {
		int hits = 0;

		for (int j = 0; j < m->n_joints; j++) {
			if (fnmatch(pat, m->joints[j].name, 0))
				continue;
			if (!plantable(m, j)) {
				snprintf(err, err_len, "foot joint %s: its parent and grandparent "
					 "must both have three rotation channels", m->joints[j].name);
				free(copy);
				return -EINVAL;
			}
			hits++;
			if (n < max)
				feet[n++] = j;
		}
		if (!hits) {
			snprintf(err, err_len, "foot joint '%s' matches no joint", pat);
			free(copy);
			return -EINVAL;
		}
	}
	free(copy);
	return n;
}

/* World positions of joint j at frames first..n_frames-1 into pos[3 * (f - first)]. */
static void joint_track(const struct mo_motion *m, size_t first, int j, double *pos,
			struct mo_xform *world)
{
	for (size_t f = first; f < m->n_frames; f++) {
		mo_fk(m, mo_frame(m, f), world);
		memcpy(pos + 3 * (f - first), world[j].t, 3 * sizeof(double));
	}
}

static double dist3(const double *a, const double *b)
{
	double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];

	return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Thigh plus shin at the first frame: the unit of the contact thresholds. */
static double leg_length(const struct mo_motion *m, size_t first, int foot,
			 struct mo_xform *world)
{
	int knee = m->joints[foot].parent, hip = m->joints[knee].parent;

	mo_fk(m, mo_frame(m, first), world);
	return dist3(world[hip].t, world[knee].t) + dist3(world[knee].t, world[foot].t);
}

size_t tex_foot_contacts(const struct mo_motion *m, size_t first, int foot,
			 const struct tex_plant_options *o, bool *contact)
{
	size_t n = m->n_frames - first, count = 0;
	struct mo_xform *world = xmalloc((size_t)m->n_joints * sizeof(*world));
	double *p = xmalloc(3 * n * sizeof(*p)), low = INFINITY, len;

	memset(contact, 0, m->n_frames * sizeof(*contact));
	if (n < 3) {
		free(world), free(p);
		return 0;
	}
	len = leg_length(m, first, foot, world);
	joint_track(m, first, foot, p, world);
	for (size_t i = 0; i < n; i++)
		low = fmin(low, p[3 * i + 1]);
	for (size_t i = 0; i < n; i++) {
		size_t a = i ? i - 1 : 0, b = i + 1 < n ? i + 1 : n - 1;
		double dx = p[3 * b] - p[3 * a], dz = p[3 * b + 2] - p[3 * a + 2];
		double speed = sqrt(dx * dx + dz * dz) / ((double)(b - a) * m->frame_time);

		contact[first + i] = p[3 * i + 1] < low + o->height_tol * len &&
				     speed < o->speed_tol * len;
	}
	/* Close gaps of one or two frames (noise at the thresholds), then drop contacts
	 * shorter than min_frames (a foot passing low through the swing). */
	for (size_t i = first + 1; i + 1 < m->n_frames; i++)
		if (!contact[i] && contact[i - 1]) {
			size_t k = i;

			while (k < m->n_frames && !contact[k] && k - i < 3)
				k++;
			if (k < m->n_frames && contact[k] && k - i <= 2)
				for (size_t g = i; g < k; g++)
					contact[g] = true;
		}
	for (size_t i = first; i < m->n_frames; ) {
		size_t k = i;

		if (!contact[i]) {
			i++;
			continue;
		}
		while (k < m->n_frames && contact[k])
			k++;
		if (k - i < (size_t)o->min_frames)
			memset(contact + i, 0, (k - i) * sizeof(*contact));
		else
			count += k - i;
		i = k;
	}
	free(world), free(p);
	return count;
}

/* Rotation taking direction a to direction b (neither need be unit), into r. */
static void rotation_between(const double a[3], const double b[3], double r[9])
{
	double ax[3] = { a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
			 a[0] * b[1] - a[1] * b[0] };
	double s = sqrt(ax[0] * ax[0] + ax[1] * ax[1] + ax[2] * ax[2]);
	double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];

	mo_axis_angle_to_mat(ax, atan2(s, c), r);
}

/* Turns joint j of frame `row` by the world rotation q about the joint: its local
 * rotation becomes P^T q P L (P the parent's world rotation), written back as the Euler
 * angles of its order nearest the current ones. */
static void turn_joint(const struct mo_motion *m, double *row, int j,
		       const struct mo_xform *world, const double q[9])
{
	const double deg = M_PI / 180.0;
	int ch[3], parent = m->joints[j].parent;
	enum mo_rot_order order;
	double ang[3], near[3], l[9], pr[9], prt[9], t[9];

	rotation_triple(m, j, ch, &order);
	for (int i = 0; i < 3; i++)
		near[i] = row[ch[i]] * deg;
	mo_euler_to_mat(order, near, l);
	if (parent >= 0)
		memcpy(pr, world[parent].r, sizeof(pr));
	else
		mo_mat_identity(pr);
	mo_mat_transpose(pr, prt);
	mo_mat_mul(q, pr, t);
	mo_mat_mul(prt, t, t);
	mo_mat_mul(t, l, t);
	mo_mat_to_euler(order, t, near, ang);
	for (int i = 0; i < 3; i++)
		row[ch[i]] = ang[i] / deg;
}

/* The knee's angle with the shin turned by phi, about the hinge k, between the thigh's
 * direction h and the shin's w(phi) as seen along k. */
static double bend_angle(const double k[3], const double h[3], const double wpar[3],
			 const double wperp[3], const double kxw[3], double phi)
{
	double w[3], x[3];

	for (int i = 0; i < 3; i++)
		w[i] = wpar[i] + cos(phi) * wperp[i] + sin(phi) * kxw[i];
	x[0] = h[1] * w[2] - h[2] * w[1];
	x[1] = h[2] * w[0] - h[0] * w[2];
	x[2] = h[0] * w[1] - h[1] * w[0];
	return atan2(k[0] * x[0] + k[1] * x[1] + k[2] * x[2],
		     h[0] * w[0] + h[1] * w[1] + h[2] * w[2]);
}

/* Two-bone IK on one frame: turns the knee about its own flexion axis (local axis
 * `hinge`) by the smallest angle that makes hip-to-foot span |target - hip|, or as near
 * as the leg allows, then swings the hip by the smallest rotation that puts the foot on
 * target. Bending about the knee's hinge rather than about the plane of the two bones
 * keeps the knee's twist where the data had it: that plane is ill-defined when the leg
 * is nearly straight, which is most of a stance. */
static void two_bone_ik(const struct mo_motion *m, double *row, int foot, int hinge,
			bool side, const double target[3], struct mo_xform *world)
{
	int knee = m->joints[foot].parent, hip = m->joints[knee].parent;
	double k[3], w[3], h[3], wpar[3], wperp[3], kxw[3], q[9], f1[3], tgt[3], w1[3];
	double d, kw, p, qq, r, mag, alpha, c, phi, phi2;

	mo_fk(m, row, world);
	const double *ph = world[hip].t, *pk = world[knee].t, *pf = world[foot].t;
	for (int i = 0; i < 3; i++) {
		k[i] = world[knee].r[i * 3 + hinge];   /* the hinge in world: a column of R */
		w[i] = pf[i] - pk[i], h[i] = ph[i] - pk[i];
	}
	d = dist3(target, ph);
	kw = k[0] * w[0] + k[1] * w[1] + k[2] * w[2];
	for (int i = 0; i < 3; i++)
		wpar[i] = kw * k[i], wperp[i] = w[i] - wpar[i];
	kxw[0] = k[1] * wperp[2] - k[2] * wperp[1];
	kxw[1] = k[2] * wperp[0] - k[0] * wperp[2];
	kxw[2] = k[0] * wperp[1] - k[1] * wperp[0];
	/* The shin turned by phi: w(phi) = wpar + cos(phi) wperp + sin(phi) k x wperp, and
	 * |w(phi) - h|^2 = d^2 gives p cos(phi) + qq sin(phi) = r. */
	p = h[0] * wperp[0] + h[1] * wperp[1] + h[2] * wperp[2];
	qq = h[0] * kxw[0] + h[1] * kxw[1] + h[2] * kxw[2];
	r = 0.5 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + h[0] * h[0] + h[1] * h[1] +
		   h[2] * h[2] - d * d) - (h[0] * wpar[0] + h[1] * wpar[1] + h[2] * wpar[2]);
	mag = sqrt(p * p + qq * qq);
	if (mag < 1e-12)
		return;
	alpha = atan2(qq, p);
	/* Out of reach: as near as the hinge allows, kept a hair short of straight. */
	c = fmax(-0.9995, fmin(0.9995, r / mag));
	phi = remainder(alpha + acos(c), 2 * M_PI), phi2 = remainder(alpha - acos(c), 2 * M_PI);
	/* Of the two solutions, mirror images through the straight leg, keep the one bent
	 * the knee's usual way (`side`): the data may overshoot straight at heel strike,
	 * and following it there would flip the knee between the two from frame to frame.
	 * As the target nears full reach the two meet, so the choice stays continuous. */
	bool s1 = bend_angle(k, h, wpar, wperp, kxw, phi) >= 0;
	bool s2 = bend_angle(k, h, wpar, wperp, kxw, phi2) >= 0;
	if ((s2 == side && s1 != side) || (s1 == s2 && fabs(phi2) < fabs(phi)))
		phi = phi2;
	mo_axis_angle_to_mat(k, phi, q);
	turn_joint(m, row, knee, world, q);
	mo_mat_vec(q, w, w1);
	for (int i = 0; i < 3; i++)
		f1[i] = pk[i] + w1[i] - ph[i], tgt[i] = target[i] - ph[i];
	rotation_between(f1, tgt, q);
	turn_joint(m, row, hip, world, q);
}

/* The way knee bends in most of the sketch's frames: the sign of k . (h x w), k its
 * hinge in world, h toward the hip, w toward the foot (the convention of bend_angle). */
static bool knee_side(const struct mo_motion *sk, size_t first, int foot, int hinge,
		      struct mo_xform *world)
{
	int knee = sk->joints[foot].parent, hip = sk->joints[knee].parent;
	long votes = 0;

	for (size_t f = first; f < sk->n_frames; f++) {
		double k[3], h[3], w[3], x[3];

		mo_fk(sk, mo_frame(sk, f), world);
		for (int i = 0; i < 3; i++) {
			k[i] = world[knee].r[i * 3 + hinge];
			h[i] = world[hip].t[i] - world[knee].t[i];
			w[i] = world[foot].t[i] - world[knee].t[i];
		}
		x[0] = h[1] * w[2] - h[2] * w[1];
		x[1] = h[2] * w[0] - h[0] * w[2];
		x[2] = h[0] * w[1] - h[1] * w[0];
		votes += k[0] * x[0] + k[1] * x[1] + k[2] * x[2] >= 0 ? 1 : -1;
	}
	return votes >= 0;
}

/* The knee's flexion axis: the local axis of its rotation channel that moves most in
 * the sketch (0 = X), by the summed size of its steps with whole turns taken out, so a
 * channel that wraps or runs free (+-800 on the CC rig) does not look like a swing. */
static int knee_hinge(const struct mo_motion *sk, size_t first, int knee)
{
	int ch[3], best = 0;
	enum mo_rot_order order;
	double moved[3] = { 0, 0, 0 };

	rotation_triple(sk, knee, ch, &order);
	for (int i = 0; i < 3; i++) {
		for (size_t f = first + 1; f < sk->n_frames; f++)
			moved[i] += fabs(remainder(mo_frame(sk, f)[ch[i]] - mo_frame(sk, f - 1)[ch[i]],
						   360.0));
		if (moved[i] > moved[best])
			best = i;
	}
	return mo_rot_order_axis(order, best);
}

/* Largest distance of the foot from each contact's mean position, over contact frames. */
static double contact_drift(const struct mo_motion *m, size_t first, int foot,
			    const bool *contact, struct mo_xform *world, double *pos)
{
	double worst = 0;

	joint_track(m, first, foot, pos, world);
	for (size_t i = first; i < m->n_frames; ) {
		size_t k = i;
		double c[3] = { 0, 0, 0 };

		if (!contact[i]) {
			i++;
			continue;
		}
		while (k < m->n_frames && contact[k])
			k++;
		for (size_t g = i; g < k; g++)
			for (int a = 0; a < 3; a++)
				c[a] += pos[3 * (g - first) + a] / (double)(k - i);
		for (size_t g = i; g < k; g++)
			worst = fmax(worst, dist3(pos + 3 * (g - first), c));
		i = k;
	}
	return worst;
}

/* The planted point p as the leg can take it from this frame's hip: p itself while it
 * is well within reach; nearer full reach it is drawn toward the hip by a soft limit
 * (the distance d beyond d0 = 0.98 of the leg becomes d0 + (L - d0)(1 - exp(-(d -
 * d0) / (L - d0))), which never reaches L = thigh + shin). Without it the knee angle,
 * acos of the law of cosines, races as the hip moves away at the end of a stance (its
 * derivative is infinite at full reach) and straightens by 15 degrees in two frames. */
static void reachable(const struct mo_xform *world, int hip, int knee, int foot,
		      const double p[3], double out[3])
{
	const double *h = world[hip].t;
	double len = dist3(h, world[knee].t) + dist3(world[knee].t, world[foot].t);
	double d0 = 0.98 * len, d = dist3(p, h), ds;

	if (d <= d0) {
		memcpy(out, p, 3 * sizeof(double));
		return;
	}
	ds = d0 + (len - d0) * (1 - exp(-(d - d0) / (len - d0)));
	for (int i = 0; i < 3; i++)
		out[i] = h[i] + (p[i] - h[i]) * ds / d;
}

/* row's rotation of joint j becomes slerp(row's, ik's, w), as Euler angles of its
 * order nearest row's. */
static void blend_joint(const struct mo_motion *m, double *row, const double *ik, int j,
			double w)
{
	const double deg = M_PI / 180.0;
	int ch[3];
	enum mo_rot_order order;
	double a[3], b[3], ra[9], rb[9], qa[4], qb[4], q[4], out[3];

	rotation_triple(m, j, ch, &order);
	for (int i = 0; i < 3; i++)
		a[i] = row[ch[i]] * deg, b[i] = ik[ch[i]] * deg;
	if (w >= 1) {
		memcpy(out, b, sizeof(out));
	} else {
		mo_euler_to_mat(order, a, ra);
		mo_euler_to_mat(order, b, rb);
		mo_quat_from_mat(ra, qa);
		mo_quat_from_mat(rb, qb);
		mo_quat_slerp(qa, qb, w, q);
		mo_quat_to_mat(q, ra);
		mo_mat_to_euler(order, ra, a, out);
	}
	for (int i = 0; i < 3; i++)
		row[ch[i]] = out[i] / deg;
}

int tex_plant_feet(const struct mo_motion *sketch, struct mo_motion *res, const int *feet,
		   int n_feet, const struct tex_plant_options *o, struct tex_plant_stats *st)
{
	size_t first = tex_has_reference_frame(sketch) ? 1 : 0, nf = sketch->n_frames;
	struct mo_xform *world;
	bool *contact;
	double *pos, *weight, (*target)[3], *ik;

	memset(st, 0, sizeof(*st));
	if (res->n_frames != nf || res->n_joints != sketch->n_joints ||
	    res->n_channels != sketch->n_channels) {
		log_error("plant feet: the result is not on the sketch's skeleton");
		return -EINVAL;
	}
	if (nf <= first + 2)
		return 0;
	world = xmalloc((size_t)sketch->n_joints * sizeof(*world));
	contact = xmalloc(nf * sizeof(*contact));
	pos = xmalloc(3 * nf * sizeof(*pos));
	weight = xmalloc(nf * sizeof(*weight));
	target = xmalloc(nf * sizeof(*target));
	ik = xmalloc((size_t)res->n_channels * sizeof(*ik));
	for (int fi = 0; fi < n_feet; fi++) {
		int foot = feet[fi], knee = sketch->joints[foot].parent;
		int hip = sketch->joints[knee].parent, ch[6];
		enum mo_rot_order order;
		int hinge;
		bool side;
		size_t prev_end = first;
		bool wrapped[6];

		if (!plantable(sketch, foot))
			continue;
		hinge = knee_hinge(sketch, first, knee);
		side = knee_side(sketch, first, foot, hinge, world);
		st->contact_frames += tex_foot_contacts(sketch, first, foot, o, contact);
		st->drift_sketch = fmax(st->drift_sketch,
					contact_drift(sketch, first, foot, contact, world, pos));
		st->drift_before = fmax(st->drift_before,
					contact_drift(res, first, foot, contact, world, pos));
		/* The planted point of each contact is the sketch's mean foot position over it
		 * (pos holds the sketch's track again); the weight is 1 over the contact and
		 * fades as (1 + cos(pi k / (R + 1))) / 2 over R frames each side, R at most
		 * `blend` and at most half the gap to the neighbouring contact. */
		joint_track(sketch, first, foot, pos, world);
		memset(weight, 0, nf * sizeof(*weight));
		for (size_t i = first; i < nf; ) {
			size_t k = i, next, r_in, r_out;
			double c[3] = { 0, 0, 0 };

			if (!contact[i]) {
				i++;
				continue;
			}
			while (k < nf && contact[k])
				k++;
			for (next = k; next < nf && !contact[next]; next++)
				;
			for (size_t g = i; g < k; g++)
				for (int a = 0; a < 3; a++)
					c[a] += pos[3 * (g - first) + a] / (double)(k - i);
			r_in = (size_t)o->blend, r_out = (size_t)o->blend;
			if (i > first && (i - prev_end) / 2 < r_in)
				r_in = (i - prev_end) / 2;
			if (i - first < r_in)
				r_in = i - first;
			if (next < nf && (next - k) / 2 < r_out)
				r_out = (next - k) / 2;
			if (nf - k < r_out)
				r_out = nf - k;
			for (size_t g = i - r_in; g < k + r_out; g++) {
				size_t dk = g < i ? i - g : g >= k ? g - k + 1 : 0;
				size_t rr = g < i ? r_in : r_out;

				weight[g] = dk ? 0.5 * (1 + cos(M_PI * (double)dk / (double)(rr + 1))) : 1;
				memcpy(target[g], c, sizeof(c));
			}
			prev_end = k;
			i = k;
		}
		rotation_triple(sketch, knee, ch, &order);
		rotation_triple(sketch, hip, ch + 3, &order);
		for (int i = 0; i < 6; i++)
			wrapped[i] = tex_channel_is_wrapped(sketch, ch[i]);
		for (size_t f = first; f < nf; f++) {
			double *row = mo_frame(res, f), goal[3];

			if (weight[f] <= 0)
				continue;   /* frames away from contacts keep every bit */
			mo_fk(res, row, world);
			reachable(world, hip, knee, foot, target[f], goal);
			memcpy(ik, row, (size_t)res->n_channels * sizeof(*ik));
			two_bone_ik(res, ik, foot, hinge, side, goal, world);
			/* Faded: each joint's rotation slerped from the result's to the planted
			 * one, so the correction grows from nothing whatever its size. */
			blend_joint(res, row, ik, knee, weight[f]);
			blend_joint(res, row, ik, hip, weight[f]);
			for (int i = 0; i < 6; i++)   /* the file's convention: wrapped stays +-180 */
				if (wrapped[i])
					tex_wrap180(row + ch[i], 1, 1);
		}
		st->drift_after = fmax(st->drift_after,
				       contact_drift(res, first, foot, contact, world, pos));
	}
	free(world), free(contact), free(pos), free(weight), free(target), free(ik);
	return 0;
}
