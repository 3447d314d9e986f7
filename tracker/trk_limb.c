/* SPDX-License-Identifier: MIT */
/* trk_limb: per-limb loss detection and re-detection from the foreground mask, with the rest of
 * the body held (trk_track_config.limb_search).
 *
 * A limb is the chain below a joint whose rotation DOFs move at most LIMB_MAX_SEGMENTS of the
 * body's segments and that is not the root: an upper arm with its forearm and hand, a thigh
 * with its shin and foot. Its search DOFs are the rotations of that joint (shoulder, hip) and of
 * the next joint down its chain (elbow, knee). A limb is flagged when one of its segments with
 * enough support pixels at the estimate has under limb_lost of them on foreground (the per-segment
 * quality check_track measures). Its joint angles are then searched: the current ones, frame
 * t's, a fixed number of random hypotheses in a box around the current ones, then a coordinate
 * descent with halving steps from the best. Each hypothesis is scored by sample points inside
 * the limb's capsules, projected into the frame: +1 on foreground the rest of the body does not
 * claim (the support map at the estimate), 0 on foreground it claims, -1 on background or
 * outside the image, each weighted by its capsule's size, less a small pull towards the current
 * angles. The best hypothesis replaces the limb's angles only if it scores higher and covers
 * more unclaimed foreground than the current one, by a margin of the limb's area.
 *
 * With limb_appearance, the surface points of each capsule the start frame shows keep their
 * brightness there; a hypothesis also pays for how unlike that frame t+1 looks at its pose
 * (normalized correlation along each line of a capsule, which a distant light's shading of a
 * turned segment does not change), a move must not look less like the limb, and a limb that
 * looks unlike itself is flagged even on foreground: the mask cannot tell whose pixels a limb
 * lies on, its texture can. Every buffer
 * is made in trk_limb_create; a search allocates nothing and draws its random hypotheses from
 * a generator reset at each start, so tracks are repeatable. */
#include "tracker/trk_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"

/* A limb's proximal joint moves at most this many segment-owning joints (a CMU arm moves 6 with
 * its fingers, a leg 4, the spine above them 13 or more). */
#define LIMB_MAX_SEGMENTS 8
/* Joints searched per limb, from its proximal one down (shoulder, elbow). */
#ifndef LIMB_JOINTS
#define LIMB_JOINTS 2
#endif
#define LIMB_MAX_DOFS (3 * LIMB_JOINTS)
/* A segment votes for its limb's loss only with this many support pixels at level 0: a hand of
 * a few pixels has a noisy share. */
#define LIMB_MIN_PIXELS 16
/* Samples per capsule: axial stations times the cross (centre and four points at 0.6 radii). */
#define LIMB_AXIAL 7
#define LIMB_CROSS 5
#define LIMB_SAMPLES (LIMB_AXIAL * LIMB_CROSS)
#define LIMB_RANDOM 64 /* random hypotheses per flagged limb */
#define LIMB_PASSES 4  /* coordinate-descent passes per step size at most */
#define LIMB_PULL 0.1  /* see try_hypothesis */
/* Appearance (limb_appearance). Surface points per capsule: stations from end to end times
 * directions round the axis. A point is compared only while it faces the camera (cosine to the
 * ray at least LIMB_APP_FACING) and that cosine stays within LIMB_APP_TURN of the start frame's
 * (foreshortening and shading changed; a turn about the ray changes neither); a point shown at
 * the start but not compared costs LIMB_APP_UNSEEN, as does a line with under LIMB_APP_MIN_LINE
 * compared points. */
#define LIMB_APP_AXIAL 9
#define LIMB_APP_RING 12
#define LIMB_APP_POINTS (LIMB_APP_AXIAL * LIMB_APP_RING)
#define LIMB_APP_TURN 0.3
#define LIMB_APP_FACING 0.3
#define LIMB_APP_UNSEEN 0.5
#define LIMB_APP_MIN_LINE 4
#define LIMB_APP_FLAT 2.0   /* grey levels of spread under which a line's brightness is flat */
#define LIMB_STARTS 4       /* random hypotheses descended with the appearance (see search_limb) */
#define LIMB_APP_MIN_SEEN 12 /* a segment flags its limb with this many points seen at the start */
#define LIMB_APP_MARGIN 0.15 /* least gain in likeness that makes a move (see search_limb) */
#define LIMB_APP_DEPTH_TOL 0.5 /* radii: a non-limb surface nearer than this hides a point */

struct limb {
	int root;                 /* proximal joint */
	int n_dofs, dof[LIMB_MAX_DOFS];
	int n_caps, first_cap;    /* its capsules: cap_list[first_cap ..] */
	double weight;            /* sum of its samples' weights */
};

struct trk_limb {
	const struct trk_body *body;
	const struct trk_capsule *caps;
	int n_caps, n_joints, n_dofs;
	double lost, range, margin;
	int n_limbs;
	struct limb *limb;
	int *joint_limb;          /* per joint: the limb it flags, or -1 */
	uint8_t *member;          /* n_limbs x n_joints: joint moves with the limb */
	int *cap_list;
	float (*sample)[3];       /* per capsule LIMB_SAMPLES points in its joint's frame */
	double *sample_w;         /* per capsule: one sample's weight */
	double *hyp, *best;
	struct mo_xform *world;
	uint64_t rng;
	/* Appearance at the start frame (limb_appearance > 0): per capsule LIMB_APP_POINTS surface
	 * points and outward normals in its joint's frame, and for those the start frame showed
	 * (app_seen), their brightness (app_i, pyramid level img_level) and cosine to the ray
	 * (app_c) there. */
	double app_w, app_lost, app_margin;
	float (*app_p)[3], (*app_n)[3];
	float *app_c;             /* the seen points' cosine to the ray at the start */
	/* search_limb's best random hypotheses (limb DOFs) and scores, and the best descended */
	double start_v[LIMB_STARTS][LIMB_MAX_DOFS], start_s[LIMB_STARTS], gbest[LIMB_MAX_DOFS];
	float *app_i;
	uint8_t *app_seen;
	uint8_t last_flag[64];    /* the last search's flags (trk_limb_refresh) */
};

static uint64_t next_random(uint64_t *s)
{
	/* xorshift64*: fast, and the same sequence on every platform. */
	*s ^= *s >> 12;
	*s ^= *s << 25;
	*s ^= *s >> 27;
	return *s * 2685821657736338717ull;
}

static double uniform(uint64_t *s) /* in [-1, 1) */
{
	return (double)(next_random(s) >> 11) * 0x1p-52 - 1.0;
}

/* First rotation DOF of joint j, or -1. */
static int first_rotation(const struct trk_body *b, int j)
{
	for (int k = 0; k < trk_body_n_dofs(b); k++)
		if (trk_body_dof_joint(b, k) == j && trk_body_dof_rotation(b, k))
			return k;
	return -1;
}

/* Segment-owning joints that joint a's DOFs move (a itself included). */
static int moved_segments(const struct trk_body *b, const uint8_t *owns, int a)
{
	int k = first_rotation(b, a), n = 0;

	for (int j = 0; k >= 0 && j < trk_body_n_joints(b); j++)
		n += owns[j] && trk_body_dof_moves(b, k, j);
	return n;
}

/* A capsule's axis frame: u along a -> b (x if the capsule is a sphere, len 0), e1 and e2
 * across it (the axis crossed with the coordinate axis least along it, then u x e1); returns
 * the length a -> b. */
static double capsule_frame(const struct trk_capsule *c, double u[3], double e1[3], double e2[3])
{
	double len;

	for (int i = 0; i < 3; i++)
		u[i] = c->b[i] - c->a[i];
	len = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
	if (len > 1e-9)
		for (int i = 0; i < 3; i++)
			u[i] /= len;
	else
		u[0] = 1, u[1] = u[2] = 0, len = 0;
	int m = fabs(u[0]) < fabs(u[1]) ? (fabs(u[0]) < fabs(u[2]) ? 0 : 2) : (fabs(u[1]) < fabs(u[2]) ? 1 : 2);
	double x[3] = { m == 0, m == 1, m == 2 };

	e1[0] = u[1] * x[2] - u[2] * x[1];
	e1[1] = u[2] * x[0] - u[0] * x[2];
	e1[2] = u[0] * x[1] - u[1] * x[0];
	double n1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);

	for (int i = 0; i < 3; i++)
		e1[i] /= n1;
	e2[0] = u[1] * e1[2] - u[2] * e1[1];
	e2[1] = u[2] * e1[0] - u[0] * e1[2];
	e2[2] = u[0] * e1[1] - u[1] * e1[0];
	return len;
}

static void capsule_samples(const struct trk_capsule *c, float (*out)[3], double *w)
{
	double u[3], e1[3], e2[3], r = c->radius;
	double len = capsule_frame(c, u, e1, e2);

	/* Stations from half a radius before a to half a radius past b: all inside the solid, and
	 * the cross's points at 0.6 radii stay inside the end spheres there (0.78 radii out). */
	static const double cross[LIMB_CROSS][2] = { { 0, 0 }, { 0.6, 0 }, { -0.6, 0 }, { 0, 0.6 }, { 0, -0.6 } };

	for (int s = 0; s < LIMB_AXIAL; s++) {
		double along = -0.5 * r + (len + r) * s / (LIMB_AXIAL - 1);

		for (int q = 0; q < LIMB_CROSS; q++)
			for (int i = 0; i < 3; i++)
				out[s * LIMB_CROSS + q][i] = (float)(c->a[i] + along * u[i] + r * (cross[q][0] * e1[i] +
													cross[q][1] * e2[i]));
	}
	/* The capsule's outline area in the image is about (len + 2 r) 2 r world units squared. */
	*w = (len + 2 * r) * 2 * r / LIMB_SAMPLES;
}

/* Surface points of a capsule's cylinder (stations a..b, LIMB_APP_RING directions round the
 * axis) and their outward normals, in its joint's frame. */
static void capsule_surface(const struct trk_capsule *c, float (*p)[3], float (*n)[3])
{
	double u[3], e1[3], e2[3], r = c->radius;
	double len = capsule_frame(c, u, e1, e2);

	for (int s = 0; s < LIMB_APP_AXIAL; s++) {
		double along = len * s / (LIMB_APP_AXIAL - 1);

		for (int q = 0; q < LIMB_APP_RING; q++) {
			double a = 2 * M_PI * q / LIMB_APP_RING, ca = cos(a), sa = sin(a);

			for (int i = 0; i < 3; i++) {
				double d = ca * e1[i] + sa * e2[i];

				n[s * LIMB_APP_RING + q][i] = (float)d;
				p[s * LIMB_APP_RING + q][i] = (float)(c->a[i] + along * u[i] + r * d);
			}
		}
	}
}

struct trk_limb *trk_limb_create(const struct trk_body *body, const struct trk_capsule *caps, int n_caps,
				 double lost, double range_deg, double margin, double appearance,
				 double appearance_lost)
{
	struct trk_limb *ls = xcalloc(1, sizeof(*ls));
	int nj = trk_body_n_joints(body), nd = trk_body_n_dofs(body);
	uint8_t *owns = xcalloc((size_t)nj, 1);
	int *count = xcalloc((size_t)nj, sizeof(int)), *root_limb = xcalloc((size_t)nj, sizeof(int));

	ls->body = body;
	ls->caps = caps;
	ls->n_caps = n_caps;
	ls->n_joints = nj;
	ls->n_dofs = nd;
	ls->lost = lost > 0 ? lost : 0.3;
	ls->range = range_deg > 0 ? range_deg : 40;
	ls->margin = margin > 0 ? margin : 0.3;
	ls->limb = xcalloc((size_t)nj, sizeof(*ls->limb));
	ls->joint_limb = xcalloc((size_t)nj, sizeof(int));
	ls->member = xcalloc((size_t)nj * (size_t)nj, 1);
	ls->cap_list = xcalloc((size_t)n_caps * (size_t)nj, sizeof(int));
	ls->sample = xcalloc((size_t)n_caps * LIMB_SAMPLES, sizeof(*ls->sample));
	ls->sample_w = xcalloc((size_t)n_caps, sizeof(double));
	ls->hyp = xcalloc((size_t)nd + 1, sizeof(double));
	ls->best = xcalloc((size_t)nd + 1, sizeof(double));
	ls->world = xcalloc((size_t)nj, sizeof(*ls->world));
	ls->app_w = appearance > 0 ? appearance : 0;
	ls->app_lost = appearance_lost > 0 ? appearance_lost : 0.3;
	ls->app_margin = LIMB_APP_MARGIN;
	if (ls->app_w > 0) {
		size_t np = (size_t)n_caps * LIMB_APP_POINTS;

		ls->app_p = xcalloc(np, sizeof(*ls->app_p));
		ls->app_n = xcalloc(np, sizeof(*ls->app_n));
		ls->app_c = xcalloc(np, sizeof(float));
		ls->app_i = xcalloc(np, sizeof(float));
		ls->app_seen = xcalloc(np, 1);
		for (int c = 0; c < n_caps; c++)
			capsule_surface(&caps[c], ls->app_p + (size_t)c * LIMB_APP_POINTS,
					ls->app_n + (size_t)c * LIMB_APP_POINTS);
	}
	for (int c = 0; c < n_caps; c++) {
		owns[caps[c].joint] = 1;
		capsule_samples(&caps[c], ls->sample + (size_t)c * LIMB_SAMPLES, &ls->sample_w[c]);
	}
	for (int j = 0; j < nj; j++) {
		count[j] = first_rotation(body, j) >= 0 ? moved_segments(body, owns, j) : 0;
		root_limb[j] = -1;
	}
	int n_caps_listed = 0;

	for (int j = 0; j < nj; j++) {
		int r = -1;

		ls->joint_limb[j] = -1;
		if (!owns[j])
			continue;
		/* The most proximal limb joint above (or at) j: the one moving the most segments. */
		for (int a = 1; a < nj; a++)
			if (count[a] > 0 && count[a] <= LIMB_MAX_SEGMENTS &&
			    trk_body_dof_moves(body, first_rotation(body, a), j) && (r < 0 || count[a] > count[r]))
				r = a;
		if (r < 0)
			continue;
		if (root_limb[r] < 0) {
			struct limb *L = &ls->limb[ls->n_limbs];
			int kr = first_rotation(body, r), chain[LIMB_JOINTS];

			for (int i = 0; i < LIMB_JOINTS; i++)
				chain[i] = i ? -1 : r;
			root_limb[r] = ls->n_limbs++;
			L->root = r;
			/* The next joints down: each moved by the one above, the most segments below its
			 * count (the elbow under the shoulder, the wrist under the elbow). */
			for (int i = 1; i < LIMB_JOINTS; i++) {
				int up = chain[i - 1], ku = first_rotation(body, up), next = -1;

				for (int b = 0; b < nj; b++)
					if (b != up && count[b] > 0 && count[b] < count[up] && trk_body_dof_moves(body, ku, b) &&
					    (next < 0 || count[b] > count[next]))
						next = b;
				chain[i] = next;
				if (next < 0)
					break;
			}
			for (int k = 0; k < nd && L->n_dofs < LIMB_MAX_DOFS; k++) {
				int dj = trk_body_dof_joint(body, k), in = 0;

				for (int i = 0; i < LIMB_JOINTS; i++)
					in |= chain[i] >= 0 && dj == chain[i];
				if (trk_body_dof_rotation(body, k) && in)
					L->dof[L->n_dofs++] = k;
			}
			L->first_cap = n_caps_listed;
			for (int b = 0; b < nj; b++)
				ls->member[(size_t)root_limb[r] * nj + b] = (uint8_t)trk_body_dof_moves(body, kr, b);
			for (int c = 0; c < n_caps; c++)
				if (ls->member[(size_t)root_limb[r] * nj + caps[c].joint]) {
					ls->cap_list[n_caps_listed++] = c;
					L->weight += ls->sample_w[c] * LIMB_SAMPLES;
				}
			L->n_caps = n_caps_listed - L->first_cap;
		}
		ls->joint_limb[j] = root_limb[r];
	}
	free(owns);
	free(count);
	free(root_limb);
	trk_limb_reset(ls);
	return ls;
}

void trk_limb_destroy(struct trk_limb *ls)
{
	if (!ls)
		return;
	free(ls->limb);
	free(ls->joint_limb);
	free(ls->member);
	free(ls->cap_list);
	free(ls->sample);
	free(ls->sample_w);
	free(ls->hyp);
	free(ls->best);
	free(ls->world);
	free(ls->app_p);
	free(ls->app_n);
	free(ls->app_c);
	free(ls->app_i);
	free(ls->app_seen);
	free(ls);
}

void trk_limb_reset(struct trk_limb *ls)
{
	ls->rng = 0x9e3779b97f4a7c15ull;
}

int trk_limb_count(const struct trk_limb *ls)
{
	return ls->n_limbs;
}

/* The limb's cover of the frame at pose v (see the file's note); *unclaimed gets the part of it
 * on foreground the rest of the body does not claim. */
static double limb_score(struct trk_limb *ls, const struct limb *L, const uint8_t *member, const double *v,
			 const struct trk_limb_frame *fr, double *unclaimed)
{
	double score = 0, u = 0;

	trk_body_pose(ls->body, v, ls->world);
	for (int i = 0; i < L->n_caps; i++) {
		int c = ls->cap_list[L->first_cap + i];
		const struct mo_xform *w = &ls->world[ls->caps[c].joint];
		const float(*p)[3] = ls->sample + (size_t)c * LIMB_SAMPLES;
		double sw = ls->sample_w[c];

		for (int s = 0; s < LIMB_SAMPLES; s++) {
			double x[3], img[2], z;

			for (int a = 0; a < 3; a++)
				x[a] = w->r[3 * a] * p[s][0] + w->r[3 * a + 1] * p[s][1] + w->r[3 * a + 2] * p[s][2] + w->t[a];
			trk_camera_project(fr->cam, x, img, &z);
			double fx = floor(img[0] + 0.5), fy = floor(img[1] + 0.5);

			if ((fr->cam->focal > 0 && !(z > 0)) || !(fx >= 0 && fy >= 0 && fx < fr->width && fy < fr->height)) {
				score -= sw;
				continue;
			}
			size_t k = (size_t)fy * fr->width + (size_t)fx;
			uint8_t lab = fr->labels[k];

			if (!fr->fg[k])
				score -= sw;
			else if (!lab || lab == 255 || member[ls->caps[lab - 1].joint])
				score += sw, u += sw;
		}
	}
	*unclaimed = u;
	return score;
}

/* Bilinear sample of im at (x, y); 0 outside its outer pixel centres. */
static int sample_at(const struct trk_image *im, double x, double y, float *out)
{
	return trk_warp_row(im, x, y, 0, 0, 1, out, 0) == 0;
}

/* Surface point i of capsule c at the world transforms ls->world: where trk_camera_project
 * puts it (pixel and depth), and the cosine between its normal and the ray to the camera
 * (> 0: it faces the camera; -1 behind the camera). */
static double surface_point(const struct trk_limb *ls, const struct trk_camera *cam, int c, size_t i, double img[2],
			    double *z)
{
	const struct mo_xform *w = &ls->world[ls->caps[c].joint];
	const float *p = ls->app_p[i], *n = ls->app_n[i];
	double x[3], nw[3], nc[3], q[3];

	for (int a = 0; a < 3; a++) {
		x[a] = w->r[3 * a] * p[0] + w->r[3 * a + 1] * p[1] + w->r[3 * a + 2] * p[2] + w->t[a];
		nw[a] = w->r[3 * a] * n[0] + w->r[3 * a + 1] * n[1] + w->r[3 * a + 2] * n[2];
	}
	mo_mat_vec(cam->r, nw, nc);
	trk_camera_project(cam, x, img, z);
	if (cam->focal > 0) {
		mo_mat_vec(cam->r, x, q);
		for (int a = 0; a < 3; a++)
			q[a] += cam->t[a];
		double ql = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);

		return *z > 0 && ql > 0 ? -(nc[0] * q[0] + nc[1] * q[1] + nc[2] * q[2]) / ql : -1;
	}
	return -nc[2];
}

/* The pixel (level 0) a projected point falls on, or -1 outside. */
static long pixel_of(const struct trk_limb_frame *fr, const double img[2])
{
	double fx = floor(img[0] + 0.5), fy = floor(img[1] + 0.5);

	if (!(fx >= 0 && fy >= 0 && fx < fr->width && fy < fr->height))
		return -1;
	return (long)((size_t)fy * fr->width + (size_t)fx);
}

/* Keeps capsule c's surface points the frame shows at ls->world (posed by the caller). */
static void capture_capsule(struct trk_limb *ls, const struct trk_limb_frame *fr, int c)
{
	double lf = ldexp(1.0, -(int)fr->img_level), unit = fr->cam->focal > 0 ? 1 : fr->cam->scale;
	double tol = LIMB_APP_DEPTH_TOL * ls->caps[c].radius * unit;

	for (size_t i = (size_t)c * LIMB_APP_POINTS; i < (size_t)(c + 1) * LIMB_APP_POINTS; i++) {
		double img[2], z, cf = surface_point(ls, fr->cam, c, i, img, &z);
		long k;
		float v;

		ls->app_seen[i] = 0;
		/* Seen: facing the camera, the capsule's own front surface at its pixel. */
		if (!(cf >= LIMB_APP_FACING) || (k = pixel_of(fr, img)) < 0 || fr->labels[k] != c + 1 ||
		    !(fabs(z - fr->depth[k]) < tol) || !sample_at(fr->img, img[0] * lf, img[1] * lf, &v))
			continue;
		ls->app_seen[i] = 1;
		ls->app_i[i] = v;
		ls->app_c[i] = (float)cf;
	}
}

void trk_limb_capture(struct trk_limb *ls, const struct trk_limb_frame *fr, const double *values)
{
	if (!(ls->app_w > 0))
		return;
	trk_body_pose(ls->body, values, ls->world);
	for (int c = 0; c < ls->n_caps; c++)
		capture_capsule(ls, fr, c);
}

void trk_limb_refresh(struct trk_limb *ls, const struct trk_limb_frame *fr, const double *values)
{
	if (!(ls->app_w > 0))
		return;
	trk_body_pose(ls->body, values, ls->world);
	for (int li = 0; li < ls->n_limbs && li < 64; li++)
		if (!ls->last_flag[li])
			for (int i = 0; i < ls->limb[li].n_caps; i++)
				capture_capsule(ls, fr, ls->cap_list[ls->limb[li].first_cap + i]);
}

/* How unlike the start frame the limb looks at the pose of ls->world (posed by the caller), in
 * [0, 1]: per capsule, the start frame's points it still shows (normal near the start's, not
 * hidden by a nearer segment outside the limb) are read in the frame, their residuals less the
 * capsule's mean (its shading changed), each costing min(r^2 / k^2, 1); a point no longer shown
 * costs LIMB_APP_UNSEEN. Capsules weigh as their areas. *worst (may be NULL) gets the largest
 * share of one capsule with at least LIMB_APP_MIN_SEEN points. */
static double limb_unlike(struct trk_limb *ls, const struct limb *L, const uint8_t *member,
			  const struct trk_limb_frame *fr, double *worst)
{
	double lf = ldexp(1.0, -(int)fr->img_level), unit = fr->cam->focal > 0 ? 1 : fr->cam->scale;
	double cost = 0, wsum = 0;

	if (worst)
		*worst = 0;

	for (int ci = 0; ci < L->n_caps; ci++) {
		int c = ls->cap_list[L->first_cap + ci];
		double tol = LIMB_APP_DEPTH_TOL * ls->caps[c].radius * unit, cc = 0;
		/* Per line of the surface along the axis (one direction round it): the points'
		 * count and sums of the start's brightness r, the frame's v, r^2, v^2, r v. */
		double acc[LIMB_APP_RING][6] = { { 0 } };
		int n_seen = 0, n_cmp = 0;

		for (size_t i = (size_t)c * LIMB_APP_POINTS; i < (size_t)(c + 1) * LIMB_APP_POINTS; i++) {
			double img[2], z, cf;
			long k;
			float v;

			if (!ls->app_seen[i])
				continue;
			n_seen++;
			cf = surface_point(ls, fr->cam, c, i, img, &z);
			if (!(cf >= LIMB_APP_FACING) || fabs(cf - ls->app_c[i]) > LIMB_APP_TURN || (k = pixel_of(fr, img)) < 0)
				continue;
			uint8_t lab = fr->labels[k];

			if (lab && lab != 255 && !member[ls->caps[lab - 1].joint] && fr->depth[k] < z - tol)
				continue;
			if (!sample_at(fr->img, img[0] * lf, img[1] * lf, &v))
				continue;
			double *q = acc[(i - (size_t)c * LIMB_APP_POINTS) % LIMB_APP_RING], r = ls->app_i[i];

			q[0]++, q[1] += r, q[2] += v, q[3] += r * r, q[4] += (double)v * v, q[5] += r * v;
		}
		if (!n_seen)
			continue;
		/* Zero-mean normalized cross-correlation of the start's and the frame's brightness
		 * along each line: under a distant light a line's points share one normal, so a
		 * turned segment's shading scales and shifts each line's texture as a whole. */
		for (int q = 0; q < LIMB_APP_RING; q++) {
			double n = acc[q][0];

			if (n < LIMB_APP_MIN_LINE)
				continue; /* a point or two say nothing: they count as not seen */
			double srr = acc[q][3] - acc[q][1] * acc[q][1] / n, svv = acc[q][4] - acc[q][2] * acc[q][2] / n;
			double srv = acc[q][5] - acc[q][1] * acc[q][2] / n;
			/* Flat brightness (under LIMB_APP_FLAT grey levels of spread) correlates with
			 * nothing. */
			double f2 = LIMB_APP_FLAT * LIMB_APP_FLAT * n, den = sqrt(fmax(srr, f2) * fmax(svv, f2));

			cc += n * (1 - srv / den) / 2;
			n_cmp += (int)n;
		}
		cc += LIMB_APP_UNSEEN * (n_seen - n_cmp);
		cost += ls->sample_w[c] * cc / n_seen;
		if (worst && n_seen >= LIMB_APP_MIN_SEEN)
			*worst = fmax(*worst, cc / n_seen);
		wsum += ls->sample_w[c];
	}
	return wsum > 0 ? cost / wsum : LIMB_APP_UNSEEN;
}

/* The score a hypothesis is ranked by: its cover of the frame (limb_score), less, with
 * limb_appearance, that weight times the limb's area times how unlike the start frame it looks
 * (*unlike gets that share, 0 without). */
static double hyp_score(struct trk_limb *ls, const struct limb *L, const uint8_t *member, const double *v,
			const struct trk_limb_frame *fr, double *unclaimed, double *unlike)
{
	double s = limb_score(ls, L, member, v, fr, unclaimed);

	*unlike = 0;
	if (ls->app_w > 0 && fr->img) {
		*unlike = limb_unlike(ls, L, member, fr, NULL);
		s -= ls->app_w * L->weight * *unlike;
	}
	return s;
}

static void clamp_dofs(const struct limb *L, const struct trk_limb_frame *fr, double *v)
{
	if (!fr->lo || !fr->hi)
		return;
	for (int i = 0; i < L->n_dofs; i++) {
		int k = L->dof[i];

		v[k] = fmin(fmax(v[k], fr->lo[k]), fr->hi[k]);
	}
}

/* Tries hypothesis hyp (limb DOFs set, clamped here) against the current values cur: keeps it in
 * best if it scores higher. Over foreground the rest of the body claims (a limb in front of the
 * torso) every place scores alike, so a small pull towards the current angles (LIMB_PULL of the
 * limb's area per range of RMS change) picks the nearest of equals. */
static int try_hypothesis(struct trk_limb *ls, const struct limb *L, const uint8_t *member,
			  const struct trk_limb_frame *fr, const double *cur, double *best_score, double *best_u,
			  double *best_a, double *score)
{
	double d2 = 0, u, a;

	clamp_dofs(L, fr, ls->hyp);
	for (int i = 0; i < L->n_dofs; i++)
		d2 += (ls->hyp[L->dof[i]] - cur[L->dof[i]]) * (ls->hyp[L->dof[i]] - cur[L->dof[i]]);
	double s = hyp_score(ls, L, member, ls->hyp, fr, &u, &a) - LIMB_PULL * L->weight * sqrt(d2 / L->n_dofs) / ls->range;

	if (score)
		*score = s;
	if (!(s > *best_score))
		return 0;
	*best_score = s;
	*best_u = u;
	*best_a = a;
	for (int i = 0; i < L->n_dofs; i++)
		ls->best[L->dof[i]] = ls->hyp[L->dof[i]];
	return 1;
}

/* Coordinate descent from ls->best with halving steps. */
static void descend(struct trk_limb *ls, const struct limb *L, const uint8_t *member, const struct trk_limb_frame *fr,
		    const double *values, double *best, double *best_u, double *best_a)
{
	size_t nv = (size_t)ls->n_dofs * sizeof(double);

	for (double step = ls->range / 4; step >= ls->range / 32; step /= 2)
		for (int pass = 0, better = 1; better && pass < LIMB_PASSES; pass++) {
			better = 0;
			for (int i = 0; i < L->n_dofs; i++)
				for (int sgn = -1; sgn <= 1; sgn += 2) {
					memcpy(ls->hyp, ls->best, nv);
					ls->hyp[L->dof[i]] += sgn * step;
					better |= try_hypothesis(ls, L, member, fr, values, best, best_u, best_a, NULL);
				}
		}
}

static int search_limb(struct trk_limb *ls, int li, const struct trk_limb_frame *fr, double *values)
{
	const struct limb *L = &ls->limb[li];
	const uint8_t *member = ls->member + (size_t)li * ls->n_joints;
	size_t nv = (size_t)ls->n_dofs * sizeof(double);
	int app = ls->app_w > 0 && fr->img, n_starts = 0;

	memcpy(ls->hyp, values, nv);
	memcpy(ls->best, values, nv);
	double u0, a0, s0 = hyp_score(ls, L, member, values, fr, &u0, &a0), best = s0, best_u = u0, best_a = a0;

	if (fr->prev) {
		for (int i = 0; i < L->n_dofs; i++)
			ls->hyp[L->dof[i]] = fr->prev[L->dof[i]];
		try_hypothesis(ls, L, member, fr, values, &best, &best_u, &best_a, NULL);
	}
	for (int n = 0; n < LIMB_RANDOM; n++) {
		double sc;

		for (int i = 0; i < L->n_dofs; i++)
			ls->hyp[L->dof[i]] = values[L->dof[i]] + ls->range * uniform(&ls->rng);
		try_hypothesis(ls, L, member, fr, values, &best, &best_u, &best_a, app ? &sc : NULL);
		if (!app)
			continue;
		/* With the appearance the score is sharp near the limb's own pixels (its texture
		 * lines up only there): the best few random hypotheses are all descended, not only
		 * the best, whose cover may be another limb's. Kept sorted, best first. */
		int at = n_starts < LIMB_STARTS ? n_starts++ : LIMB_STARTS - 1;

		if (at == LIMB_STARTS - 1 && n_starts == LIMB_STARTS && !(sc > ls->start_s[at]))
			continue;
		for (; at > 0 && sc > ls->start_s[at - 1]; at--) {
			ls->start_s[at] = ls->start_s[at - 1];
			memcpy(ls->start_v[at], ls->start_v[at - 1], sizeof(ls->start_v[at]));
		}
		ls->start_s[at] = sc;
		for (int i = 0; i < L->n_dofs; i++)
			ls->start_v[at][i] = ls->hyp[L->dof[i]];
	}
	descend(ls, L, member, fr, values, &best, &best_u, &best_a);
	if (app) {
		double gb = best, gu = best_u, ga = best_a;

		for (int i = 0; i < L->n_dofs; i++)
			ls->gbest[i] = ls->best[L->dof[i]];
		for (int k = 0; k < n_starts; k++) {
			double b = ls->start_s[k], bu = 0, ba = 0;

			for (int i = 0; i < L->n_dofs; i++)
				ls->best[L->dof[i]] = ls->start_v[k][i];
			/* Its own cover and appearance, as the descent compares against them. */
			memcpy(ls->hyp, ls->best, nv);
			b = -INFINITY;
			try_hypothesis(ls, L, member, fr, values, &b, &bu, &ba, NULL);
			descend(ls, L, member, fr, values, &b, &bu, &ba);
			if (b > gb) {
				gb = b, gu = bu, ga = ba;
				for (int i = 0; i < L->n_dofs; i++)
					ls->gbest[i] = ls->best[L->dof[i]];
			}
		}
		best = gb, best_u = gu, best_a = ga;
		for (int i = 0; i < L->n_dofs; i++)
			ls->best[L->dof[i]] = ls->gbest[i];
	}
	/* Clearly better, and by covering more of the foreground nobody else explains: moving a
	 * limb off the background onto the torso's pixels is no re-detection. */
	if (ls->app_w > 0 && fr->img) {
		/* With the appearance: it must not look less like the limb than where it was, so a
		 * move onto another limb's pixels, which the mask cannot tell apart, is refused; and
		 * either it covers clearly more free foreground, or it looks clearly more like the
		 * limb (a limb taken off another limb's pixels covers less free foreground). */
		if (!(best > s0 && best_a <= a0 &&
		      (best_u > u0 + ls->margin * L->weight || best_a < a0 - ls->app_margin)))
			return 0;
	} else if (!(best > s0 && best_u > u0 + ls->margin * L->weight)) {
		return 0;
	}
	for (int i = 0; i < L->n_dofs; i++)
		values[L->dof[i]] = ls->best[L->dof[i]];
	return 1;
}

int trk_limb_search(struct trk_limb *ls, const struct trk_limb_frame *fr, double *values, int *flagged)
{
	int n_flag = 0, n_moved = 0;
	uint8_t flag[64] = { 0 }; /* limbs of a body: a handful (LIMB_MAX_SEGMENTS keeps them apart) */

	for (int j = 0; j < ls->n_joints; j++) {
		int li = ls->joint_limb[j];

		if (li < 0 || li >= 64 || fr->seg_pixels[j] < LIMB_MIN_PIXELS)
			continue;
		if ((double)fr->seg_fg[j] < ls->lost * (double)fr->seg_pixels[j])
			flag[li] = 1;
	}
	if (ls->app_w > 0 && fr->img) {
		/* A limb on foreground can still be on another limb's pixels (the step's coverage
		 * rows pull it onto the nearest foreground nobody claims): flagged as well when it
		 * looks unlike its start-frame self. */
		trk_body_pose(ls->body, values, ls->world);
		for (int li = 0; li < ls->n_limbs && li < 64; li++) {
			double a;

			limb_unlike(ls, &ls->limb[li], ls->member + (size_t)li * ls->n_joints, fr, &a);
			if (a > ls->app_lost)
				flag[li] = 1;
		}
	}
	memcpy(ls->last_flag, flag, sizeof(ls->last_flag));
	for (int li = 0; li < ls->n_limbs && li < 64; li++) {
		if (!flag[li] || !ls->limb[li].n_dofs)
			continue;
		n_flag++;
		n_moved += search_limb(ls, li, fr, values);
	}
	if (flagged)
		*flagged = n_flag;
	return n_moved;
}
