/* SPDX-License-Identifier: MIT */
/* skel_solve3d: joint locations from frames in 3D (thesis 2.3, eq 2.27-2.40): every segment
 * followed by a rigid motion of space under the scaled orthographic camera, each joint's
 * motion taken relative to its parent's, and the 5 x t matrix of every joint factored
 * (skel_factor_hinge) or, for a ball joint, its centre solved (skel_ball_center). */
#include "skeleton_solve/skeleton_solve.h"
#include "skeleton_solve/skel_private.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/log.h"
#include "common/xalloc.h"
#include "motion/rot.h"

#define TAG "skeleton_solve"

/* All motions live in "image space" P = scale Q + (cx, cy, 0), Q = r X + t the camera
 * coordinates: level-0 pixels across, image-scaled depth along the view. P is a similarity
 * of Q, so rigid motions of the body are rigid motions of P with the camera's rotation. */
struct rigid3 {
	double r[9], t[3];
};

struct px3 {
	float x, y, z;   /* level coordinates (depth scaled with the level) */
	float t, gx, gy; /* template value and gradients (carried pixels only) */
};

struct seg3 {
	struct px3 *p[TRK_MAX_LEVELS];
	size_t n[TRK_MAX_LEVELS];
};

struct skel_solve3d {
	struct skel_solve3d_config cfg;
	struct trk_pyramid *p0, *p1, *pf; /* frames j-1, j, and 0 */
	unsigned levels;
	uint8_t *labels, *seg;
	float *depth, *dist;
	struct seg3 carried;       /* max_pixels per level */
	double *rows;              /* 8 per carried pixel */
	double damping;
};

int skel_solve3d_create(const struct skel_solve3d_config *cfg, struct skel_solve3d **out)
{
	struct skel_solve3d *s;

	if (!cfg || !out || cfg->width < 16 || cfg->height < 16 || cfg->width > 16384 || cfg->height > 16384) {
		log_write(LOG_LEVEL_ERROR, TAG, "3D solver: bad frame size");
		return -EINVAL;
	}
	s = xcalloc(1, sizeof(*s));
	s->cfg = *cfg;
	if (!s->cfg.iterations)
		s->cfg.iterations = 20;
	if (s->cfg.robust_k == 0)
		s->cfg.robust_k = 20;
	if (s->cfg.erode_px <= 0)
		s->cfg.erode_px = 1.5;
	if (s->cfg.min_rotation_deg <= 0)
		s->cfg.min_rotation_deg = 3;
	if (!s->cfg.min_pixels)
		s->cfg.min_pixels = 60;
	if (!s->cfg.max_pixels)
		s->cfg.max_pixels = 600;
	if (s->cfg.max_pixels < s->cfg.min_pixels)
		s->cfg.max_pixels = s->cfg.min_pixels;
	if (s->cfg.joint_margin == 0)
		s->cfg.joint_margin = 0.25;
	if (s->cfg.min_confidence <= 0)
		s->cfg.min_confidence = 0.8;
	if (s->cfg.max_move <= 0)
		s->cfg.max_move = 0.5;
	if (!s->cfg.refine)
		s->cfg.refine = 3;
	if (s->cfg.min_conditioning <= 0)
		s->cfg.min_conditioning = 0.02;
	if (s->cfg.window == 1 || s->cfg.window == 2)
		s->cfg.window = 3;
	if (trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &s->p0) ||
	    trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &s->p1) ||
	    trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &s->pf)) {
		skel_solve3d_destroy(s);
		return -EINVAL;
	}
	s->levels = trk_pyramid_levels(s->p0);
	s->damping = 1; /* measured on the test's leg: 0.1 12 deg axis error, 1 5 deg, 3 6 deg, 10 21 deg */
	size_t n = (size_t)cfg->width * cfg->height;
	s->labels = xmalloc(n);
	s->seg = xmalloc(n);
	s->depth = xmalloc(n * sizeof(float));
	s->dist = xmalloc(n * sizeof(float));
	for (unsigned l = 0; l < s->levels; l++)
		s->carried.p[l] = xmalloc(s->cfg.max_pixels * sizeof(struct px3));
	s->rows = xmalloc(s->cfg.max_pixels * 8 * sizeof(double));
	*out = s;
	return 0;
}

void skel_solve3d_destroy(struct skel_solve3d *s)
{
	if (!s)
		return;
	trk_pyramid_destroy(s->p0);
	trk_pyramid_destroy(s->p1);
	trk_pyramid_destroy(s->pf);
	for (unsigned l = 0; l < TRK_MAX_LEVELS; l++)
		free(s->carried.p[l]);
	free(s->labels);
	free(s->seg);
	free(s->depth);
	free(s->dist);
	free(s->rows);
	free(s);
}

/* ---- rigid motions of P ---------------------------------------------------------------- */

static void r3_identity(struct rigid3 *m)
{
	mo_mat_identity(m->r);
	m->t[0] = m->t[1] = m->t[2] = 0;
}

static void r3_apply(const struct rigid3 *m, const double x[3], double out[3])
{
	double y[3];
	mo_mat_vec(m->r, x, y);
	for (int i = 0; i < 3; i++)
		out[i] = y[i] + m->t[i];
}

/* out = a o b (b first); out may alias a or b. The product is made orthonormal again: the
 * prediction composes a motion with its own inverse (the transpose), which would grow the
 * rounding error threefold a frame. */
static void r3_compose(const struct rigid3 *a, const struct rigid3 *b, struct rigid3 *out)
{
	struct rigid3 o;
	double q[4];
	mo_mat_mul(a->r, b->r, o.r);
	mo_quat_from_mat(o.r, q);
	double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
	for (int i = 0; i < 4; i++)
		q[i] /= n;
	mo_quat_to_mat(q, o.r);
	r3_apply(a, b->t, o.t);
	*out = o;
}

static void r3_invert(const struct rigid3 *m, struct rigid3 *out)
{
	struct rigid3 o;
	mo_mat_transpose(m->r, o.r);
	mo_mat_vec(o.r, m->t, o.t);
	for (int i = 0; i < 3; i++)
		o.t[i] = -o.t[i];
	*out = o;
}

/* World point -> P, and back. */
static void world_to_p(const struct trk_camera *cam, const double x[3], double p[3])
{
	double q[3];
	mo_mat_vec(cam->r, x, q);
	p[0] = cam->scale * (q[0] + cam->t[0]) + cam->cx;
	p[1] = cam->scale * (q[1] + cam->t[1]) + cam->cy;
	p[2] = cam->scale * (q[2] + cam->t[2]);
}

static void p_to_world(const struct trk_camera *cam, const double p[3], double x[3])
{
	double q[3], rt[9];
	q[0] = (p[0] - cam->cx) / cam->scale - cam->t[0];
	q[1] = (p[1] - cam->cy) / cam->scale - cam->t[1];
	q[2] = p[2] / cam->scale - cam->t[2];
	mo_mat_transpose(cam->r, rt);
	mo_mat_vec(rt, q, x);
}

/* ---- support pixels --------------------------------------------------------------------- */

static size_t level_min(const struct skel_solve3d *s, int l)
{
	size_t n = s->cfg.min_pixels >> (2 * l);
	return n < 12 ? 12 : n;
}

/* Every segment's frame-0 support pixels per level with their surface depth (the prior's
 * capsules), an even spread of at most max_pixels. excl: per joint a disc (x, y, r) no
 * segment uses. */
static void gather(struct skel_solve3d *s, const struct trk_capsule *caps, int nj, struct seg3 *segs,
		   const double (*excl)[3])
{
	unsigned w = s->cfg.width, h = s->cfg.height;
	size_t n = (size_t)w * h;

	for (size_t i = 0; i < n; i++) {
		int lab = s->labels[i];
		s->seg[i] = lab ? (uint8_t)(caps[lab - 1].joint % 255 + 1) : 0;
	}
	skel_distance_map(s->seg, w, h, s->dist);
	skel_clear_discs(s->dist, w, h, excl, nj);
	size_t *count = xcalloc((size_t)nj, sizeof(size_t));
	for (unsigned l = 0; l < s->levels; l++) {
		const struct trk_image *im = trk_pyramid_level(s->p0, l);
		double thr = s->cfg.erode_px + 0.5 * (double)((1u << l) - 1), sc = 1.0 / (double)(1u << l);
		for (int pass = 0; pass < 2; pass++) {
			memset(count, 0, (size_t)nj * sizeof(size_t));
			for (unsigned y = 0; y < im->height; y++)
				for (unsigned x = 0; x < im->width; x++) {
					unsigned x0 = x << l, y0 = y << l;
					if (x0 >= w || y0 >= h)
						continue;
					size_t i0 = (size_t)y0 * w + x0;
					int lab = s->labels[i0];
					if (!lab || s->dist[i0] <= thr || !isfinite(s->depth[i0]))
						continue;
					int j = caps[lab - 1].joint;
					if (j < 0 || j >= nj)
						continue;
					if (pass == 1)
						segs[j].p[l][count[j]] = (struct px3){ (float)x, (float)y,
										       (float)(s->depth[i0] * sc), 0, 0, 0 };
					count[j]++;
				}
			for (int j = 0; pass == 0 && j < nj; j++) {
				segs[j].n[l] = count[j];
				segs[j].p[l] = count[j] ? xmalloc(count[j] * sizeof(struct px3)) : NULL;
			}
		}
		for (int j = 0; j < nj; j++) {
			struct seg3 *g = &segs[j];
			if (g->n[l] <= s->cfg.max_pixels)
				continue;
			double step = (double)g->n[l] / (double)s->cfg.max_pixels;
			size_t m = 0;
			for (double q = 0; (size_t)q < g->n[l] && m < s->cfg.max_pixels; q += step)
				g->p[l][m++] = g->p[l][(size_t)q];
			g->n[l] = m;
		}
	}
	free(count);
}

static void free_segs(struct seg3 *segs, int nj)
{
	for (int j = 0; j < nj; j++)
		for (int l = 0; l < TRK_MAX_LEVELS; l++) {
			free(segs[j].p[l]);
			segs[j].p[l] = NULL;
			segs[j].n[l] = 0;
		}
}

/* The segment's frame-0 surface points carried by m (frame 0 to frame j-1) into frame j-1
 * (pyr): the template of the pair (j-1, j) with its values and gradients there (m the
 * identity and pyr frame 0's: the template of the pair (0, j)). */
static void carry(struct skel_solve3d *s, const struct trk_pyramid *pyr, const struct seg3 *base,
		  const struct rigid3 *m)
{
	for (unsigned l = 0; l < s->levels; l++) {
		const struct trk_image *im = trk_pyramid_level(pyr, l);
		double sc = 1.0 / (double)(1u << l), t[3] = { m->t[0] * sc, m->t[1] * sc, m->t[2] * sc };
		size_t n = 0;
		for (size_t i = 0; i < base->n[l]; i++) {
			const struct px3 *b = &base->p[l][i];
			double x = m->r[0] * b->x + m->r[1] * b->y + m->r[2] * b->z + t[0];
			double y = m->r[3] * b->x + m->r[4] * b->y + m->r[5] * b->z + t[1];
			double z = m->r[6] * b->x + m->r[7] * b->y + m->r[8] * b->z + t[2];
			double v, gx, gy;
			if (!skel_sample_grad(im, x, y, &v, &gx, &gy))
				continue;
			s->carried.p[l][n++] = (struct px3){ (float)x, (float)y, (float)z, (float)v, (float)gx, (float)gy };
		}
		s->carried.n[l] = n;
	}
}

/* Follows the carried segment from frame j-1 to frame j (s->p1): the rigid step d (P,
 * level-0 units; the prediction on entry), inverse compositional per level, coarse to fine.
 * Unknowns: the twist (omega, v1, v2) about the pixels' centroid and the brightness b0 + b1 ex
 * + b2 ey; rows [-Iy z, Ix z, Iy x - Ix y, Ix, Iy, 1, ex, ey] (eq 2.29 with the brightness
 * columns the planar side needs for shading). Returns the rms residual at the finest level
 * used, or -1 if no level had pixels enough. top >= 0: from that level down only (a polish
 * from a close start). */
static double track_step(struct skel_solve3d *s, struct rigid3 *d, int top)
{
	const struct seg3 *g = &s->carried;
	double br[3] = { 0, 0, 0 }, rms = -1;
	double k2 = s->cfg.robust_k * s->cfg.robust_k;

	for (int l = top < 0 ? (int)s->levels - 1 : top; l >= 0; l--) {
		size_t np = g->n[l];
		if (np < level_min(s, l))
			continue;
		const struct trk_image *im = trk_pyramid_level(s->p1, (unsigned)l);
		double sc = 1.0 / (double)(1u << l), c[3] = { 0, 0, 0 }, rad = 1;
		struct rigid3 dl = *d;
		for (int i = 0; i < 3; i++)
			dl.t[i] *= sc;
		for (size_t i = 0; i < np; i++) {
			c[0] += g->p[l][i].x;
			c[1] += g->p[l][i].y;
			c[2] += g->p[l][i].z;
		}
		for (int i = 0; i < 3; i++)
			c[i] /= (double)np;
		for (size_t i = 0; i < np; i++)
			rad = fmax(rad, hypot(g->p[l][i].x - c[0], g->p[l][i].y - c[1]));
		for (size_t i = 0; i < np; i++) {
			const struct px3 *p = &g->p[l][i];
			double *row = s->rows + 8 * i, dx = p->x - c[0], dy = p->y - c[1], dz = p->z - c[2];
			row[0] = -p->gy * dz;
			row[1] = p->gx * dz;
			row[2] = p->gy * dx - p->gx * dy;
			row[3] = p->gx;
			row[4] = p->gy;
			row[5] = 1;
			row[6] = dx / rad;
			row[7] = dy / rad;
		}
		for (unsigned it = 0; it < s->cfg.iterations; it++) {
			double hm[64], b[8], ss = 0, wsum = 0;
			size_t inside = 0;
			int robust = it > 0 && s->cfg.robust_k > 0;
			for (int pass = 0; pass < 2; pass++) {
				memset(hm, 0, sizeof(hm));
				memset(b, 0, sizeof(b));
				ss = wsum = 0;
				inside = 0;
				for (size_t i = 0; i < np; i++) {
					const struct px3 *p = &g->p[l][i];
					const double *row = s->rows + 8 * i;
					double wx = dl.r[0] * p->x + dl.r[1] * p->y + dl.r[2] * p->z + dl.t[0];
					double wy = dl.r[3] * p->x + dl.r[4] * p->y + dl.r[5] * p->z + dl.t[1];
					double v;
					if (!skel_sample(im, wx, wy, &v))
						continue;
					double r = v - (p->t + br[0] + br[1] * row[6] + br[2] * row[7]), w = 1;
					if (robust) {
						if (r * r >= k2)
							continue;
						double u = 1 - r * r / k2;
						w = u * u;
					}
					for (int a = 0; a < 8; a++) {
						double wa = w * row[a];
						b[a] += wa * r;
						for (int q = a; q < 8; q++)
							hm[a * 8 + q] += wa * row[q];
					}
					ss += w * r * r;
					wsum += w;
					inside++;
				}
				/* Tukey rejected nearly everything (a bad start): least squares once */
				if (robust && wsum < 0.2 * (double)np) {
					robust = 0;
					continue;
				}
				break;
			}
			if (inside < level_min(s, l) / 2 + 8)
				break;
			for (int a = 0; a < 8; a++)
				for (int q = 0; q < a; q++)
					hm[a * 8 + q] = hm[q * 8 + a];
			/* The turns out of the image plane (omega_x, omega_y) move a pixel only through
			 * its depth across the segment, a limb's radius: at the coarse levels, with a
			 * few dozen smoothed pixels, they took radian steps and ran away; they are held
			 * there (the in-plane motion carries the large displacements) and damped at the
			 * fine levels, where a step is also limited to 0.05 rad. */
			int hold = l > 0 && l >= (int)s->levels - 2;
			for (int a = 0; a < 2; a++) {
				if (hold) {
					for (int q = 0; q < 8; q++)
						hm[a * 8 + q] = hm[q * 8 + a] = 0;
					hm[a * 8 + a] = 1;
					b[a] = 0;
				}
			}
			for (int a = 0; a < 5; a++)
				hm[a * 8 + a] *= 1 + s->damping;
			if (skel_solve_small(hm, b, 8))
				break;
			double wo = hypot(b[0], b[1]);
			if (wo > 0.05) {
				b[0] *= 0.05 / wo;
				b[1] *= 0.05 / wo;
			}
			/* d <- d o E^-1, E(X) = R(omega) (X - c) + c + (v1, v2, 0) */
			double rw[9], rwt[9], cv[3] = { c[0] + b[3], c[1] + b[4], c[2] }, e[3], de[3];
			mo_rotvec_to_mat(b, rw);
			mo_mat_transpose(rw, rwt);
			mo_mat_vec(rwt, cv, e);
			for (int i = 0; i < 3; i++)
				e[i] = c[i] - e[i];
			mo_mat_vec(dl.r, e, de);
			mo_mat_mul(dl.r, rwt, dl.r);
			for (int i = 0; i < 3; i++)
				dl.t[i] += de[i];
			br[0] += b[5];
			br[1] += b[6];
			br[2] += b[7];
			rms = sqrt(ss / (wsum > 0 ? wsum : 1));
			if (sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]) * rad + hypot(b[3], b[4]) < 0.01)
				break;
		}
		*d = dl;
		for (int i = 0; i < 3; i++)
			d->t[i] /= sc;
	}
	return rms;
}

/* Mean Tukey cost (units of k^2, cut-off 20 grey levels) of the carried segment under step d
 * at level l, after its mean brightness change: how well a candidate start fits. */
static double step_cost(const struct skel_solve3d *s, int l, const struct rigid3 *d)
{
	const struct seg3 *g = &s->carried;
	const struct trk_image *im = trk_pyramid_level(s->p1, (unsigned)l);
	double sc = 1.0 / (double)(1u << l), k2 = 400, mean = 0, sum = 0, *res = s->rows;
	size_t n = 0;

	for (size_t i = 0; i < g->n[l]; i++) {
		const struct px3 *p = &g->p[l][i];
		double x = d->r[0] * p->x + d->r[1] * p->y + d->r[2] * p->z + d->t[0] * sc;
		double y = d->r[3] * p->x + d->r[4] * p->y + d->r[5] * p->z + d->t[1] * sc, v;
		if (!skel_sample(im, x, y, &v))
			continue;
		res[n] = v - p->t;
		mean += res[n++];
	}
	if (n < g->n[l] / 2 + 1)
		return 1e9;
	mean /= (double)n;
	for (size_t i = 0; i < n; i++) {
		double r2 = (res[i] - mean) * (res[i] - mean), u = 1 - r2 / k2;
		sum += r2 < k2 ? 1 - u * u * u : 1;
	}
	return sum / (double)n;
}

/* The gradient fit reaches a few pixels at the coarsest level only: before it, try starts
 * around the prediction d on the coarsest level with pixels enough: shifts by up to 3 of its
 * pixels for a segment that rides on nothing (the whole body moving), turns about the joint
 * (P, in the image plane, up to 24 degrees) for one that rides on its parent. */
static void search_start(const struct skel_solve3d *s, struct rigid3 *d, const double *joint)
{
	int lv = 0;
	while (lv + 1 < (int)s->levels && s->carried.n[lv + 1] >= 60)
		lv++;
	double best = step_cost(s, lv, d), step = (double)(1u << lv);
	struct rigid3 start = *d;

	if (!joint) {
		for (int dy = -3; dy <= 3; dy++)
			for (int dx = -3; dx <= 3; dx++) {
				struct rigid3 c = *d;
				if (!dx && !dy)
					continue;
				c.t[0] += dx * step;
				c.t[1] += dy * step;
				double cost = step_cost(s, lv, &c);
				if (cost < best) {
					best = cost;
					start = c;
				}
			}
	} else {
		double o[3];
		r3_apply(d, joint, o); /* where the prediction puts the joint in frame j */
		for (int c = -4; c <= 4; c++) {
			struct rigid3 rot, cand;
			double ro[3];
			if (!c)
				continue;
			mo_rot_axis(2, c * 6.0 * M_PI / 180, rot.r);
			mo_mat_vec(rot.r, o, ro);
			for (int i = 0; i < 3; i++)
				rot.t[i] = o[i] - ro[i];
			r3_compose(&rot, d, &cand);
			double cost = step_cost(s, lv, &cand);
			if (cost < best) {
				best = cost;
				start = cand;
			}
		}
	}
	*d = start;
}

static int has_rotation(const struct mo_joint *jt)
{
	for (int c = 0; c < jt->n_channels; c++)
		if (jt->channels[c] == MO_XROT || jt->channels[c] == MO_YROT || jt->channels[c] == MO_ZROT)
			return 1;
	return 0;
}

/* The twists of joint k against segment p over the window of frames [s0, s1]: column j-s0-1
 * is the log of D_p,j^-1 D_k,j, D_j = M_j M_s0^-1 the motions from frame s0 (which have drifted
 * little within a window), seen from o_s = M_p,s0 o (o: the prior joint, P at frame 0), with
 * D_k,j's unseen depth shift set so that the joint's current estimate (q at frame 0, carried
 * to s0 by the parent) has one depth on both segments. a is 5 x (s1 - s0), row-major. */
static void joint_columns(const struct rigid3 *mp, const struct rigid3 *mk, int s0, int s1, const double o[3],
			  const double q[3], double *a, double os[3])
{
	int t = s1 - s0;
	struct rigid3 ips, iks;
	double qs[3];

	r3_invert(&mp[s0], &ips);
	r3_invert(&mk[s0], &iks);
	r3_apply(&mp[s0], o, os);
	r3_apply(&mp[s0], q, qs);
	for (int j = s0 + 1; j <= s1; j++) {
		struct rigid3 dp, dk, ip, rel;
		double qp[3], qk[3], xi[6], ro[3];
		r3_compose(&mp[j], &ips, &dp);
		r3_compose(&mk[j], &iks, &dk);
		r3_apply(&dp, qs, qp);
		r3_apply(&dk, qs, qk);
		dk.t[2] += qp[2] - qk[2];
		r3_invert(&dp, &ip);
		r3_compose(&ip, &dk, &rel);
		/* seen from os: Y -> rel(Y + os) - os */
		mo_mat_vec(rel.r, os, ro);
		for (int i = 0; i < 3; i++)
			rel.t[i] += ro[i] - os[i];
		mo_twist_log(rel.r, rel.t, xi);
		int c = j - s0 - 1;
		a[0 * t + c] = xi[3];
		a[1 * t + c] = xi[4];
		a[2 * t + c] = xi[5];
		a[3 * t + c] = xi[0];
		a[4 * t + c] = xi[1];
	}
}

/* One window's fit: the hinge (skel_factor_hinge) or the ball centre (skel_ball_center) as
 * the joint's kind asks; qrel (in: the current estimate, out: the fit) relative to the
 * window's o_s. Returns the status; *ball says which fit. */
static enum skel_status fit_window(const struct skel_solve3d *s, enum skel_joint_kind kind, const double *a, int t,
				   const struct skel_factor_config *fcfg, double qrel[3], struct skel_hinge *hinge,
				   struct skel_ball *ball_fit, int *ball)
{
	enum skel_status st = SKEL_NO_MOTION;

	*ball = 0;
	if (kind != SKEL_KIND_BALL) {
		int r = skel_factor_hinge(a, 5, t, qrel, fcfg, hinge, NULL);
		st = hinge->status;
		if (!r && hinge->confidence >= s->cfg.min_confidence) {
			memcpy(qrel, hinge->q, sizeof(double) * 3);
			return SKEL_SOLVED;
		}
		if (!r)
			st = SKEL_IMPLAUSIBLE;
	}
	if (kind == SKEL_KIND_HINGE || (kind == SKEL_KIND_AUTO && st != SKEL_IMPLAUSIBLE))
		return st;
	/* an AUTO joint falls back on the ball centre only where the pairs turned about axes far
	 * enough apart to fix it (measured on the CMU renders: the knees' badly followed pairs
	 * gave centres 20-60 px off through the ball fit at conditioning under 0.02) */
	if (skel_ball_center(a, t, qrel, ball_fit) == 0 &&
	    (kind == SKEL_KIND_BALL || ball_fit->conditioning >= s->cfg.min_conditioning)) {
		memcpy(qrel, ball_fit->q, sizeof(double) * 3);
		*ball = 1;
		return SKEL_SOLVED;
	}
	return ball_fit->status == SKEL_SOLVED ? SKEL_IMPLAUSIBLE : ball_fit->status;
}

int skel_solve3d_solve(struct skel_solve3d *s, const struct frame *const *frames, int n_frames,
		       const struct mo_motion *skel, const double *values0, const struct trk_camera *cam,
		       const struct trk_capsule *caps, int n_caps, struct skel_joint3d *fits,
		       struct mo_motion **out)
{
	if (!s || !frames || !skel || !values0 || !cam || !caps || !fits || n_caps < 1 || n_caps > 254) {
		log_write(LOG_LEVEL_ERROR, TAG, "3D solve: missing input");
		return -EINVAL;
	}
	if (n_frames < 2) {
		log_write(LOG_LEVEL_ERROR, TAG, "3D solve: %d frames; at least 2 (1 frame pair)", n_frames);
		return -EINVAL;
	}
	for (int j = 0; j < n_frames; j++)
		if (!frames[j] || frames[j]->width != s->cfg.width || frames[j]->height != s->cfg.height) {
			log_write(LOG_LEVEL_ERROR, TAG, "3D solve: frame %d is not %ux%u", j, s->cfg.width,
				  s->cfg.height);
			return -EINVAL;
		}
	int nj = skel->n_joints, t = n_frames - 1, n_solved = 0;
	struct mo_xform *world = xcalloc((size_t)nj, sizeof(*world));
	struct seg3 *segs = xcalloc((size_t)nj, sizeof(*segs));
	struct rigid3 *mot = xcalloc((size_t)nj * (size_t)n_frames, sizeof(*mot));
	double (*excl)[3] = xcalloc((size_t)nj, sizeof(*excl));
	double (*pp)[3] = xcalloc((size_t)nj, sizeof(*pp)); /* prior joints in P */
	double *rms = xcalloc((size_t)nj, sizeof(double));
	int *ok = xcalloc((size_t)nj, sizeof(int)), *lost = xcalloc((size_t)nj, sizeof(int));
	double *a = xmalloc(sizeof(double) * 5 * (size_t)t);
	struct skel_factor_config fcfg = { .min_rotation_rad = s->cfg.min_rotation_deg * M_PI / 180 };

	mo_fk(skel, values0, world);
	for (int k = 0; k < nj; k++) {
		memset(&fits[k], 0, sizeof(fits[k]));
		fits[k].joint = k;
		fits[k].parent_segment = -1;
		fits[k].status = SKEL_NO_MOTION;
		memcpy(fits[k].pos, world[k].t, sizeof(fits[k].pos));
		memcpy(fits[k].prior_pos, world[k].t, sizeof(fits[k].pos));
		world_to_p(cam, world[k].t, pp[k]);
	}
	trk_pyramid_build(s->p0, frames[0]->luma, frames[0]->stride, 1);
	trk_pyramid_build(s->pf, frames[0]->luma, frames[0]->stride, 1);
	trk_support_render(caps, n_caps, world, cam, s->cfg.width, s->cfg.height, s->labels, s->depth);
	for (int k = 0; k < nj; k++) {
		int p = skel->joints[k].parent;
		if (p < 0 || skel->joints[k].end_site || !(s->cfg.joint_margin > 0))
			continue;
		excl[k][0] = pp[k][0];
		excl[k][1] = pp[k][1];
		excl[k][2] = s->cfg.joint_margin * hypot(pp[k][0] - pp[p][0], pp[k][1] - pp[p][1]);
	}
	gather(s, caps, nj, segs, excl);
	for (int k = 0; k < nj; k++) {
		ok[k] = segs[k].n[0] >= s->cfg.min_pixels;
		for (int j = 0; j < n_frames; j++)
			r3_identity(&mot[(size_t)k * n_frames + j]);
	}

	/* p0 holds frame j-1 during the loop: frame 0 at the start */
	for (int j = 1; j < n_frames; j++) {
		trk_pyramid_build(s->p1, frames[j]->luma, frames[j]->stride, 1);
		for (int k = 0; k < nj; k++) {
			if (!ok[k])
				continue;
			struct rigid3 *mk = &mot[(size_t)k * n_frames], pred, inv, d;
			int p = skel->joints[k].parent;
			while (p >= 0 && !ok[p])
				p = skel->joints[p].parent;
			if (p >= 0) {
				/* the segment rides on its parent (followed already: parents come
				 * first) with the relative motion of the previous frame */
				const struct rigid3 *mp = &mot[(size_t)p * n_frames];
				struct rigid3 rel;
				r3_invert(&mp[j - 1], &inv);
				r3_compose(&inv, &mk[j - 1], &rel);
				r3_compose(&mp[j], &rel, &pred);
			} else if (j >= 2) { /* constant velocity */
				r3_invert(&mk[j - 2], &inv);
				r3_compose(&mk[j - 1], &inv, &pred);
				r3_compose(&pred, &mk[j - 1], &pred);
			} else {
				pred = mk[j - 1];
			}
			r3_invert(&mk[j - 1], &inv);
			r3_compose(&pred, &inv, &d);
			carry(s, s->p0, &segs[k], &mk[j - 1]);
			if (p >= 0) {
				/* the joint's prior place carried into frame j-1 */
				double jq[3];
				r3_apply(&mk[j - 1], pp[k], jq);
				search_start(s, &d, jq);
			} else {
				search_start(s, &d, NULL);
			}
			double r = track_step(s, &d, -1);
			/* a pair the fit could not follow (too few pixels inside, no texture there) keeps
			 * the prediction; a segment that loses more than a quarter of them is dropped */
			r3_compose(&d, &mk[j - 1], &mk[j]);
			if (r >= 0 && s->cfg.pair0 > 0) {
				/* then the pair (0, j) itself from there: the composed steps drift (a
				 * fraction of a pixel a pair, a limb turned by tens of degrees over
				 * 100 frames), frame 0's template does not */
				struct rigid3 id, d0 = mk[j];
				r3_identity(&id);
				carry(s, s->pf, &segs[k], &id);
				double r0 = track_step(s, &d0, 0);
				if (r0 >= 0 && r0 < 2 * r + 2)
					mk[j] = d0;
			}
			if (r < 0) {
				if (++lost[k] * 4 > t)
					ok[k] = 0;
				continue;
			}
			rms[k] += r / t;
		}
		struct trk_pyramid *tmp = s->p0;
		s->p0 = s->p1;
		s->p1 = tmp;
	}

	for (int k = 0; k < nj; k++) {
		struct skel_joint3d *f = &fits[k];
		const struct mo_joint *jt = &skel->joints[k];
		enum skel_joint_kind kind = s->cfg.kinds ? s->cfg.kinds[k] : SKEL_KIND_AUTO;
		f->pixels = segs[k].n[0];
		f->rms_residual = rms[k];
		if (jt->parent < 0 || jt->end_site || !has_rotation(jt) || !ok[k])
			continue;
		int p = jt->parent;
		while (p >= 0 && !ok[p])
			p = skel->joints[p].parent;
		if (p < 0)
			continue;
		f->parent_segment = p;
		const struct rigid3 *mp = &mot[(size_t)p * n_frames], *mk = &mot[(size_t)k * n_frames];
		double q[3], qrel[3] = { 0, 0, 0 };
		enum skel_status st = SKEL_NO_MOTION;
		int win = s->cfg.window ? (int)s->cfg.window : n_frames;
		memcpy(q, pp[k], sizeof(q));
		for (unsigned round = 0; round < s->cfg.refine; round++) {
			/* windows of `window` frames sharing their end frames; each window's fit taken
			 * back to frame 0 through the parent's motion, the windows that pass averaged,
			 * weighted by s1 (how far they turned) */
			double acc[3] = { 0, 0, 0 }, wsum = 0, best_w = -1;
			int n_win = 0, n_fail = 0;
			enum skel_status last = SKEL_NO_MOTION;
			for (int s0 = 0; s0 + 1 < n_frames; s0 += win - 1) {
				int s1 = s0 + win - 1 < n_frames - 1 ? s0 + win - 1 : n_frames - 1;
				if (s0 > 0 && s1 - s0 < 2)
					break; /* a tail too short to check a rank */
				int tw = s1 - s0, ball;
				double os[3], qw[3], rt[9], d[3];
				struct skel_hinge hw;
				struct skel_ball bw;
				joint_columns(mp, mk, s0, s1, pp[k], q, a, os);
				/* the current estimate in the window's frame: R_p,s0 (q - o) */
				for (int i = 0; i < 3; i++)
					d[i] = q[i] - pp[k][i];
				mo_mat_vec(mp[s0].r, d, qw);
				memset(&bw, 0, sizeof(bw));
				enum skel_status ws = fit_window(s, kind, a, tw, &fcfg, qw, &hw, &bw, &ball);
				if (ws != SKEL_SOLVED) {
					if (ws == SKEL_IMPLAUSIBLE)
						n_fail++;
					last = ws;
					continue;
				}
				/* back to frame 0: o + R_p,s0^T qw (the segments' unseen depths cancel) */
				mo_mat_transpose(mp[s0].r, rt);
				mo_mat_vec(rt, qw, d);
				/* weight: s1 for a hinge; a ball's total turn in the window */
				double w = hw.sigma[0];
				if (ball) {
					w = 0;
					for (int c = 0; c < tw; c++)
						w += sqrt(a[c] * a[c] + a[tw + c] * a[tw + c] + a[2 * tw + c] * a[2 * tw + c]);
				}
				for (int i = 0; i < 3; i++)
					acc[i] += w * d[i];
				wsum += w;
				if (w > best_w) {
					best_w = w;
					f->ball = ball;
					f->hinge = hw;
					f->ball_fit = bw;
					/* the hinge's axis in frame 0's camera coordinates */
					mo_mat_vec(rt, hw.omega, f->hinge.omega);
				}
				n_win++;
			}
			if (!n_win) {
				st = n_fail ? SKEL_IMPLAUSIBLE : last;
				break;
			}
			st = SKEL_SOLVED;
			for (int i = 0; i < 3; i++) {
				qrel[i] = acc[i] / wsum;
				q[i] = pp[k][i] + qrel[i];
			}
		}
		memcpy(f->hinge.q, qrel, sizeof(qrel));
		if (st == SKEL_SOLVED) {
			double bone = sqrt((pp[k][0] - pp[jt->parent][0]) * (pp[k][0] - pp[jt->parent][0]) +
					   (pp[k][1] - pp[jt->parent][1]) * (pp[k][1] - pp[jt->parent][1]) +
					   (pp[k][2] - pp[jt->parent][2]) * (pp[k][2] - pp[jt->parent][2]));
			double move = sqrt(qrel[0] * qrel[0] + qrel[1] * qrel[1] + qrel[2] * qrel[2]);
			if (!isfinite(move) || move > s->cfg.max_move * bone + 3)
				st = SKEL_IMPLAUSIBLE;
		}
		f->status = st;
		if (st != SKEL_SOLVED)
			continue;
		p_to_world(cam, q, f->pos);
		if (!f->ball) {
			double rt[9];
			mo_mat_transpose(cam->r, rt);
			mo_mat_vec(rt, f->hinge.omega, f->axis);
		}
		n_solved++;
	}

	if (n_solved && out) {
		struct mo_motion *cur = mo_motion_clone(skel);
		double (*pos)[3] = xcalloc((size_t)nj, sizeof(*pos));
		for (int k = 0; k < nj; k++) {
			struct mo_joint *jt = &cur->joints[k];
			int p = jt->parent;
			double d[3], rt[9];
			if (p < 0) {
				memcpy(pos[k], world[k].t, sizeof(pos[k]));
				continue;
			}
			if (fits[k].status != SKEL_SOLVED) {
				mo_mat_vec(world[p].r, jt->offset, d);
				for (int i = 0; i < 3; i++)
					pos[k][i] = pos[p][i] + d[i];
				continue;
			}
			memcpy(pos[k], fits[k].pos, sizeof(pos[k]));
			for (int i = 0; i < 3; i++)
				d[i] = pos[k][i] - pos[p][i];
			mo_mat_transpose(world[p].r, rt);
			mo_mat_vec(rt, d, jt->offset);
		}
		free(pos);
		*out = cur;
	}
	free_segs(segs, nj);
	free(segs);
	free(world);
	free(mot);
	free(excl);
	free(pp);
	free(rms);
	free(ok);
	free(lost);
	free(a);
	if (!n_solved) {
		log_write(LOG_LEVEL_WARN, TAG, "3D solve: no joint could be solved");
		return -ENODATA;
	}
	return 0;
}
