/* SPDX-License-Identifier: MIT */
/* trk_track: the image-driven kinematic-chain tracker, frame t to frame t+1 (thesis 2.2.4).
 *
 * Frame t's support pixels (from the capsules at frame t's pose) are fixed points on their
 * segments: each keeps its point in its joint's frame and its intensity I(t). For a pose
 * estimate of frame t+1 each point is moved rigidly with its joint and projected, frame t+1
 * is sampled there (bilinear, with its gradients), It = I(t) - I(t+1)(moved), and the rows of
 * eq 2.23-2.26 (trk_chain_add, linearized at the estimate) give an update: Gauss-Newton on the
 * brightness constancy of eq 2.1 with the warp of the whole body. Coarse to fine over the
 * pyramid: the level camera is the full one with scale (or focal) and centre halved per
 * level. Every buffer is made in trk_track_create; a step allocates nothing. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/rot.h"
#include "tracker/trk_private.h"

struct level_support {
	unsigned w, h;
	uint8_t *labels;
	float *depth;
	size_t n;        /* support pixels kept */
	float *p;        /* 3 per pixel: the point in its joint's frame */
	int *joint;
	int *cap;        /* the capsule seen there */
	float *i0;       /* I(t) at the pixel */
	size_t *count;   /* support pixels per joint */
	size_t nb;       /* outline pixels (a 4-neighbour is background), for the silhouette rows */
	float *bp;       /* 3 per outline pixel: the point in its joint's frame */
	int *bjoint;
};

/* The appearance anchor (cfg.reference): the support pixels of the reference frame (the
 * start), each with its point and outward surface normal in its joint's frame, its brightness
 * there and the normal in camera coordinates at the reference pose. */
struct ref_support {
	size_t n;
	float *p, *nj, *nc; /* 3 per pixel */
	int *joint;
	float *i0;
	uint8_t *use;       /* per step: still seen (same segment, not turned away) at frame t */
};

/* A reference bank's entry (cfg.reference_bank): a bounded copy of one good frame's support
 * per level, sorted by joint, with the frame's pose and how the camera saw each segment. */
struct bank_level {
	size_t n;
	float *p, *nj, *nc;    /* 3 per point: point and outward normal in the joint's frame,
				* the normal in camera coordinates at the entry's pose */
	float *i0;
	int *joint;
	uint8_t *use;          /* per step: still seen as it was (bank_visibility) */
	size_t *first, *count; /* per joint: its points are [first, first + count) */
	double wscale;         /* support pixels per stored point: each row stands for that many */
};

struct bank_entry {
	double *values;        /* the entry's pose */
	double (*view)[9];     /* per joint: its rotation relative to the camera's ray to it */
	struct bank_level lev[TRK_MAX_LEVELS];
};

/* Bank defaults (see tracker.h): novelty that adds an entry, the finest level's store, the
 * least quality and IoU of a frame that gives one, the start frame's preference. */
#define BANK_ADD_DEG 20.0
#define BANK_POINTS 8192
#define BANK_MIN_QUALITY 0.5
#define BANK_MIN_IOU 0.8
#define BANK_PREFER_DEG 10.0

/* Reference rows: Tukey cut-off (grey levels) when robust_k is not set, as the affine
 * tracker's for real frames; a point whose normal turned more than acos(REF_MIN_COS) from
 * the reference's is dropped (its shading and foreshortening changed). */
#define REF_TUKEY_K 20.0
#define REF_MIN_COS 0.7
/* Occlusion: the point's depth at frame t must be within this share of its capsule's radius
 * of the support map's front surface there. */
#define REF_DEPTH_TOL 0.25

/* A segment with fewer support pixels at a level (a hand at the coarsest) does not vote
 * there: a few pixels cannot fix its DOFs and only add noise. */
#define TRK_MIN_SEGMENT_PIXELS 12

struct trk_track {
	struct trk_track_config cfg;
	const struct trk_body *body;
	const struct trk_capsule *caps;
	int n_caps, n_joints, n_dofs;
	unsigned levels;
	struct trk_pyramid *pyr[2]; /* [cur]: frame t */
	int cur, started, have_prev, have_guess;
	struct trk_image gx[TRK_MAX_LEVELS], gy[TRK_MAX_LEVELS]; /* of frame t+1 */
	struct level_support sup[TRK_MAX_LEVELS];
	struct trk_chain *chain;
	double *values, *prev_values, *est, *best, *phi, *guess;
	struct trk_camera cam, prev_cam, guess_cam;
	struct mo_xform *world;
	double (*m)[12];            /* per joint: image-scaled camera from joint frame */
	struct trk_bg *bg;          /* borrowed: the silhouette's background, or NULL */
	uint8_t *fg;                /* frame t+1's foreground mask */

	struct trk_image sd, sdx, sdy; /* its signed distance map and gradients, level 0 */
	/* Coverage: foreground pixels of frame t+1 the model misses, each paired with the
	 * model's nearest outline pixel (level 0) that should move onto it. */
	uint8_t *osite;             /* level-0 outline pixels of the model at frame t */
	int32_t *oidx, *near;       /* per pixel: outline point index or -1; nearest site */
	float *cov;                 /* 4 per pair: foreground x, y, unit direction */
	int32_t *cov_b;             /* outline point of the pair */
	size_t ncov;
	/* Loss detection and recovery (needs the foreground). */
	size_t *seg_pixels, *seg_fg; /* per joint, at the last frame */
	double *good, fg_cx, fg_cy, good_cx, good_cy;
	struct trk_camera good_cam;
	int have_good;
	double (*twist)[6];
	double *start;              /* the pose given to trk_track_start (the anchor's target) */
	double *pw, *poff;          /* per unknown: the prior's weight and offset */
	struct ref_support ref[TRK_MAX_LEVELS];
	double *ref_values;         /* the reference's pose */
	/* The reference bank (cfg.reference_bank >= 2; then ref[] is not used). */
	struct bank_entry *bank;
	unsigned n_bank, bank_max;
	size_t bank_cap[TRK_MAX_LEVELS]; /* points per entry and level at most */
	int *bank_sel;              /* per joint: the entry its rows come from this step, or -1 */
	uint8_t *owns, *bank_ok;    /* per joint: owns a capsule; may be stored now */
	size_t *bank_pick, *bank_cursor; /* scratch: chosen support indices, per joint cursors */
	struct trk_limb *limb;      /* cfg.limb_search: per-limb re-detection, or NULL */
	double *joint_speed;        /* cfg.fast_predict: per joint, its largest rotation change */
};

/* The joint limits: v clamped into [lo, hi] per DOF. */
static void clamp_limits(const struct trk_track *t, double *v)
{
	if (!t->cfg.lo || !t->cfg.hi)
		return;
	for (int k = 0; k < t->n_dofs; k++)
		v[k] = fmin(fmax(v[k], t->cfg.lo[k]), t->cfg.hi[k]);
}

/* The pyramid level the limb search's appearance is read at: 1 (smoothed twice, so a
 * hypothesis a pixel or two off still compares), or the coarsest there is. */
static unsigned limb_app_level(const struct trk_track *t)
{
	return t->levels > 1 ? 1 : 0;
}

static struct trk_camera level_camera(const struct trk_camera *cam, unsigned l)
{
	struct trk_camera c = *cam;
	double f = ldexp(1.0, -(int)l);

	c.scale *= f;
	c.focal *= f; /* perspective: focal and centre halve, as the pixels do */
	c.cx *= f;
	c.cy *= f;
	return c;
}

/* Per joint, the map from its frame to camera coordinates times the level's scale (the
 * camera coordinates themselves under perspective: project_point divides), for the joints'
 * world transforms `world`. */
static void joint_maps_of(struct trk_track *t, const struct mo_xform *world, const struct trk_camera *c)
{
	for (int j = 0; j < t->n_joints; j++) {
		double r[9], tt[3];

		mo_mat_mul(c->r, world[j].r, r);
		mo_mat_vec(c->r, world[j].t, tt);
		double sc = c->focal > 0 ? 1 : c->scale;

		for (int i = 0; i < 9; i++)
			t->m[j][i] = sc * r[i];
		for (int i = 0; i < 3; i++)
			t->m[j][9 + i] = sc * (tt[i] + c->t[i]);
	}
}

/* The same for the chain's current linearization point. */
static void joint_maps(struct trk_track *t, const struct trk_camera *c)
{
	joint_maps_of(t, trk_chain_world(t->chain), c);
}

/* A point of a joint's frame to the image through that joint's map (joint_maps): the pixel
 * and the depth trk_chain_add takes. */
static inline void project_point(const double *m, const float *p, const struct trk_camera *c, double img[2],
				 double *z)
{
	*z = m[6] * p[0] + m[7] * p[1] + m[8] * p[2] + m[11];
	if (c->focal > 0) {
		double x = m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[9];
		double y = m[3] * p[0] + m[4] * p[1] + m[5] * p[2] + m[10];

		img[0] = c->focal * x / *z + c->cx;
		img[1] = c->focal * y / *z + c->cy;
	} else {
		/* The expressions as they were: the build reassociates sums, and a rounding change
		 * moves a chaotic track by pixels. */
		img[0] = m[0] * p[0] + m[1] * p[1] + m[2] * p[2] + m[9] + c->cx;
		img[1] = m[3] * p[0] + m[4] * p[1] + m[5] * p[2] + m[10] + c->cy;
	}
}

/* Pixels per world unit of a motion across the camera axis at world point x: the scale, or
 * under perspective focal / depth. */
static double px_per_unit(const struct trk_camera *c, const double x[3])
{
	if (!(c->focal > 0))
		return c->scale;
	double z = c->r[6] * x[0] + c->r[7] * x[1] + c->r[8] * x[2] + c->t[2];

	return c->focal / (z > 1e-9 ? z : 1e-9);
}

/* Bilinear sample; 0 if (x, y) is outside the outer pixel centres. */
static int sample3(const struct trk_image *a, const struct trk_image *b, const struct trk_image *c,
		   double x, double y, float out[3])
{
	if (!(x >= 0 && y >= 0 && x <= a->width - 1.0 && y <= a->height - 1.0))
		return 0;
	unsigned x0 = (unsigned)x, y0 = (unsigned)y;

	if (x0 >= a->width - 1)
		x0 = a->width - 2;
	if (y0 >= a->height - 1)
		y0 = a->height - 2;
	float fx = (float)(x - x0), fy = (float)(y - y0);
	size_t k = (size_t)y0 * a->stride + x0;
	const struct trk_image *im[3] = { a, b, c };

	for (int i = 0; i < 3; i++) {
		const float *d = im[i]->data + k;
		float top = d[0] + fx * (d[1] - d[0]);
		float bot = d[a->stride] + fx * (d[a->stride + 1] - d[a->stride]);

		out[i] = top + fy * (bot - top);
	}
	return 1;
}

/* A coarser level's support map from level 0's: pixel x of level l is pixel 2^l x of level 0
 * under the halved camera (level_camera). Every quantity of the ray cast (trk_support_render)
 * is then 2^-l times level 0's (ray offsets, capsule ends and radius, its box), which scales
 * every rounding exactly, so the labels are the same and the depth is 2^-l times level 0's
 * (scaled orthographic; under perspective the rays are the same rays, and so is the depth):
 * the same maps as casting the level, at a copy's cost. */
static void subsample_support(const struct level_support *s0, struct level_support *s, unsigned l, int persp)
{
	float f = persp ? 1.0f : ldexpf(1.0f, -(int)l);

	for (unsigned y = 0; y < s->h; y++) {
		const uint8_t *lab0 = s0->labels + ((size_t)y << l) * s0->w;
		const float *dep0 = s0->depth + ((size_t)y << l) * s0->w;
		uint8_t *lab = s->labels + (size_t)y * s->w;
		float *dep = s->depth + (size_t)y * s->w;

		for (unsigned x = 0; x < s->w; x++) {
			lab[x] = lab0[(size_t)x << l];
			dep[x] = dep0[(size_t)x << l] * f;
		}
	}
}

/* Rebuilds every level's support pixels for frame t (pyr[cur]) at pose (values, cam). */
static void build_support(struct trk_track *t)
{
	trk_body_pose(t->body, t->values, t->world);
	for (unsigned l = 0; l < t->levels; l++) {
		struct level_support *s = &t->sup[l];
		struct trk_camera c = level_camera(&t->cam, l);
		const struct trk_image *img = trk_pyramid_level(t->pyr[t->cur], l);

		if (l == 0)
			trk_support_render(t->caps, t->n_caps, t->world, &c, s->w, s->h, s->labels, s->depth);
		else
			subsample_support(&t->sup[0], s, l, c.focal > 0);
		if (l == 0) {
			memset(t->osite, 0, (size_t)s->w * s->h);
			for (size_t k = 0; k < (size_t)s->w * s->h; k++)
				t->oidx[k] = -1;
		}
		s->n = 0;
		s->nb = 0;
		memset(s->count, 0, (size_t)t->n_joints * sizeof(size_t));
		for (unsigned y = 1; y + 1 < s->h; y++)
			for (unsigned x = 1; x + 1 < s->w; x++) {
				size_t k = (size_t)y * s->w + x;
				uint8_t lab = s->labels[k], nb[4] = { s->labels[k - 1], s->labels[k + 1],
								      s->labels[k - s->w], s->labels[k + s->w] };
				int ambiguous = 0;

				if (!lab || lab == 255)
					continue;
				/* Boundary pixels are dropped: next to another segment the owner is
				 * uncertain (joints overlap, occlusion edges move with the occluder),
				 * and next to the background the pixel mixes both and its gradient is
				 * the outline's, which the background does not follow. Keeping the
				 * outline measured a 1-3 % bias in the recovered motion of a
				 * textured leg (tests/unit/test_tracker_track.c). */
				int outline = 0;

				for (int i = 0; i < 4; i++) {
					ambiguous |= nb[i] != lab;
					outline |= nb[i] == 0;
				}
				if (ambiguous && !outline)
					continue;
				const struct trk_capsule *cp = &t->caps[lab - 1];
				const struct mo_xform *w = &t->world[cp->joint];
				double q[3] = { (x - c.cx) / c.scale - c.t[0], (y - c.cy) / c.scale - c.t[1],
						s->depth[k] / c.scale - c.t[2] };
				double wx[3], d[3], p[3];

				if (c.focal > 0) {
					/* The point on the pixel's ray at its depth. */
					double z = s->depth[k];

					q[0] = (x - c.cx) * z / c.focal - c.t[0];
					q[1] = (y - c.cy) * z / c.focal - c.t[1];
					q[2] = z - c.t[2];
				}

				/* camera -> world (R^T), world -> joint (Rw^T (X - tw)) */
				for (int i = 0; i < 3; i++)
					wx[i] = c.r[i] * q[0] + c.r[3 + i] * q[1] + c.r[6 + i] * q[2];
				for (int i = 0; i < 3; i++)
					d[i] = wx[i] - w->t[i];
				for (int i = 0; i < 3; i++)
					p[i] = w->r[i] * d[0] + w->r[3 + i] * d[1] + w->r[6 + i] * d[2];
				if (outline && l == 0) {
					t->osite[k] = 1;
					t->oidx[k] = (int32_t)s->nb;
				}
				if (outline) {
					/* Outline pixels feed the silhouette rows only. */
					for (int i = 0; i < 3; i++)
						s->bp[3 * s->nb + i] = (float)p[i];
					s->bjoint[s->nb++] = cp->joint;
					continue;
				}
				for (int i = 0; i < 3; i++)
					s->p[3 * s->n + i] = (float)p[i];
				s->joint[s->n] = cp->joint;
				s->cap[s->n] = lab - 1;
				s->count[cp->joint]++;
				s->i0[s->n] = img->data[(size_t)y * img->stride + x];
				s->n++;
			}
		size_t kept = 0, least = l > 0 && t->cfg.coarse_min_pixels ? t->cfg.coarse_min_pixels : TRK_MIN_SEGMENT_PIXELS;

		for (size_t i = 0; i < s->n; i++)
			if (s->count[s->joint[i]] >= least) {
				memmove(s->p + 3 * kept, s->p + 3 * i, 3 * sizeof(float));
				s->joint[kept] = s->joint[i];
				s->cap[kept] = s->cap[i];
				s->i0[kept++] = s->i0[i];
			}
		s->n = kept;
	}
}

/* A direction of joint j's frame in camera coordinates at the world transforms `world`. */
static void to_camera(const struct trk_camera *c, const struct mo_xform *world, int j, const float *v, float out[3])
{
	double r[9];

	mo_mat_mul(c->r, world[j].r, r);
	for (int i = 0; i < 3; i++)
		out[i] = (float)(r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2]);
}

/* The outward normal of the capsule's surface at p (its joint's frame): from the nearest
 * point of the capsule's axis. */
static void capsule_normal(const struct trk_capsule *cp, const float *p, float *n)
{
	double ab[3], ap[3], ab2 = 0, u = 0, d[3], len = 0;

	for (int k = 0; k < 3; k++) {
		ab[k] = cp->b[k] - cp->a[k];
		ap[k] = p[k] - cp->a[k];
		ab2 += ab[k] * ab[k];
		u += ab[k] * ap[k];
	}
	u = ab2 > 0 ? fmin(fmax(u / ab2, 0), 1) : 0;
	for (int k = 0; k < 3; k++) {
		d[k] = ap[k] - u * ab[k];
		len += d[k] * d[k];
	}
	len = len > 0 ? sqrt(len) : 1;
	for (int k = 0; k < 3; k++)
		n[k] = (float)(d[k] / len);
}

/* Keeps frame t's support pixels (pyr[cur], sup, world at its pose) as the reference. */
static void capture_reference(struct trk_track *t)
{
	memcpy(t->ref_values, t->values, (size_t)t->n_dofs * sizeof(double));
	for (unsigned l = 0; l < t->levels; l++) {
		const struct level_support *s = &t->sup[l];
		struct ref_support *r = &t->ref[l];

		r->n = s->n;
		memcpy(r->p, s->p, 3 * s->n * sizeof(float));
		memcpy(r->joint, s->joint, s->n * sizeof(int));
		memcpy(r->i0, s->i0, s->n * sizeof(float));
		for (size_t i = 0; i < s->n; i++) {
			const struct trk_capsule *cp = &t->caps[s->cap[i]];
			const float *p = s->p + 3 * i;

			capsule_normal(cp, p, r->nj + 3 * i);
			to_camera(&t->cam, t->world, r->joint[i], r->nj + 3 * i, r->nc + 3 * i);
		}
	}
}

/* Which reference points frame t still shows as they were: projected at frame t's pose onto
 * its support map, the pixel must show the point's own segment at the point's depth (not
 * occluded, not on the far side), and the normal must not have turned far from the
 * reference's. Once per step: frame t's pose is fixed during it. */
static void reference_visibility(struct trk_track *t)
{
	for (unsigned l = 0; l < t->levels; l++) {
		const struct level_support *s = &t->sup[l];
		struct ref_support *r = &t->ref[l];
		struct trk_camera c = level_camera(&t->cam, l);

		joint_maps_of(t, t->world, &c);
		for (size_t i = 0; i < r->n; i++) {
			double img[2], z;
			float n[3];

			r->use[i] = 0;
			project_point(t->m[r->joint[i]], r->p + 3 * i, &c, img, &z);
			long x = lround(img[0]), y = lround(img[1]);

			if (x < 0 || y < 0 || x >= (long)s->w || y >= (long)s->h)
				continue;
			size_t k = (size_t)y * s->w + (size_t)x;
			uint8_t lab = s->labels[k];

			if (!lab || lab == 255 || t->caps[lab - 1].joint != r->joint[i])
				continue;
			double tol = REF_DEPTH_TOL * t->caps[lab - 1].radius * (c.focal > 0 ? 1 : c.scale);

			if (!(fabs(z - s->depth[k]) < tol))
				continue;
			to_camera(&t->cam, t->world, r->joint[i], r->nj + 3 * i, n);
			if (n[0] * r->nc[3 * i] + n[1] * r->nc[3 * i + 1] + n[2] * r->nc[3 * i + 2] < REF_MIN_COS)
				continue;
			r->use[i] = 1;
		}
	}
}

/* ---- the reference bank (cfg.reference_bank >= 2) ---- */

/* How the camera sees joint j's segment: its rotation in camera coordinates, turned (under
 * perspective) by the rotation that takes the ray to the joint onto the camera axis, so a
 * segment that only crosses the image keeps its view. Row-major 3x3. */
static void segment_view(const struct trk_camera *c, const struct mo_xform *w, double v[9])
{
	double r[9], p[3], len, s, co, kx, ky, q[9];

	mo_mat_mul(c->r, w->r, r);
	memcpy(v, r, sizeof(r));
	if (!(c->focal > 0))
		return;
	mo_mat_vec(c->r, w->t, p);
	for (int i = 0; i < 3; i++)
		p[i] += c->t[i];
	len = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
	if (!(len > 0))
		return;
	/* Rodrigues about k = u x z / |u x z| (u = p / len), by the angle between u and z. */
	s = hypot(p[0], p[1]) / len;
	co = p[2] / len;
	if (!(s > 1e-12))
		return;
	kx = p[1] / (s * len);
	ky = -p[0] / (s * len);
	q[0] = co + (1 - co) * kx * kx;
	q[1] = (1 - co) * kx * ky;
	q[2] = s * ky;
	q[3] = q[1];
	q[4] = co + (1 - co) * ky * ky;
	q[5] = -s * kx;
	q[6] = -s * ky;
	q[7] = s * kx;
	q[8] = co;
	mo_mat_mul(q, r, v);
}

/* The angle (degrees) between two views (rotations). */
static double view_angle(const double a[9], const double b[9])
{
	double tr = 0;

	for (int i = 0; i < 9; i++)
		tr += a[i] * b[i];
	return acos(fmin(fmax((tr - 1) / 2, -1), 1)) * 180 / M_PI;
}

/* Makes bank entry e from frame t's support (sup, world and cam at frame t's pose): at each
 * level at most bank_cap points spread evenly over the support, of the joints bank_ok allows,
 * sorted by joint. */
static void bank_capture(struct trk_track *t, unsigned e)
{
	struct bank_entry *b = &t->bank[e];

	memcpy(b->values, t->values, (size_t)t->n_dofs * sizeof(double));
	for (int j = 0; j < t->n_joints; j++)
		segment_view(&t->cam, &t->world[j], b->view[j]);
	for (unsigned l = 0; l < t->levels; l++) {
		const struct level_support *s = &t->sup[l];
		struct bank_level *bl = &b->lev[l];
		size_t n = 0, m = s->n < t->bank_cap[l] ? s->n : t->bank_cap[l];

		memset(bl->count, 0, (size_t)t->n_joints * sizeof(size_t));
		for (size_t k = 0; k < m; k++) {
			size_t i = k * s->n / m;

			if (!t->bank_ok[s->joint[i]])
				continue;
			t->bank_pick[n++] = i;
			bl->count[s->joint[i]]++;
		}
		/* A thinned support keeps its weight: the anchor pulls as the whole support would. */
		bl->wscale = m ? (double)s->n / (double)m : 1;
		size_t f = 0;

		for (int j = 0; j < t->n_joints; j++) {
			bl->first[j] = f;
			t->bank_cursor[j] = f;
			f += bl->count[j];
		}
		for (size_t k = 0; k < n; k++) {
			size_t i = t->bank_pick[k], o = t->bank_cursor[s->joint[i]]++;
			const struct trk_capsule *cp = &t->caps[s->cap[i]];
			const float *p = s->p + 3 * i;

			memcpy(bl->p + 3 * o, p, 3 * sizeof(float));
			bl->joint[o] = s->joint[i];
			bl->i0[o] = s->i0[i];
			capsule_normal(cp, p, bl->nj + 3 * o);
			to_camera(&t->cam, t->world, s->joint[i], bl->nj + 3 * o, bl->nc + 3 * o);
		}
		bl->n = n;
	}
}

/* Per segment, the entry whose view of it is nearest frame t's (world, cam), the start frame
 * when it is within reference_prefer degrees of that; -1 where no entry holds the segment. */
static void bank_select(struct trk_track *t)
{
	for (int j = 0; j < t->n_joints; j++) {
		double v[9], best = INFINITY, d0 = INFINITY;
		int sel = -1;

		t->bank_sel[j] = -1;
		if (!t->owns[j])
			continue;
		segment_view(&t->cam, &t->world[j], v);
		for (unsigned e = 0; e < t->n_bank; e++) {
			if (!t->bank[e].lev[0].count[j])
				continue;
			double d = view_angle(v, t->bank[e].view[j]);

			if (e == 0)
				d0 = d;
			if (d < best) {
				best = d;
				sel = (int)e;
			}
		}
		if (t->cfg.reference_prefer >= 0 && d0 <= best + t->cfg.reference_prefer)
			sel = 0;
		t->bank_sel[j] = sel;
	}
}

/* reference_visibility for the selected entries' points. */
static void bank_visibility(struct trk_track *t)
{
	for (unsigned l = 0; l < t->levels; l++) {
		const struct level_support *s = &t->sup[l];
		struct trk_camera c = level_camera(&t->cam, l);

		joint_maps_of(t, t->world, &c);
		for (int j = 0; j < t->n_joints; j++) {
			if (t->bank_sel[j] < 0)
				continue;
			struct bank_level *bl = &t->bank[t->bank_sel[j]].lev[l];

			for (size_t i = bl->first[j]; i < bl->first[j] + bl->count[j]; i++) {
				double img[2], z;
				float n[3];

				bl->use[i] = 0;
				project_point(t->m[j], bl->p + 3 * i, &c, img, &z);
				long x = lround(img[0]), y = lround(img[1]);

				if (x < 0 || y < 0 || x >= (long)s->w || y >= (long)s->h)
					continue;
				size_t k = (size_t)y * s->w + (size_t)x;
				uint8_t lab = s->labels[k];

				if (!lab || lab == 255 || t->caps[lab - 1].joint != j)
					continue;
				double tol = REF_DEPTH_TOL * t->caps[lab - 1].radius * (c.focal > 0 ? 1 : c.scale);

				if (!(fabs(z - s->depth[k]) < tol))
					continue;
				to_camera(&t->cam, t->world, j, bl->nj + 3 * i, n);
				if (n[0] * bl->nc[3 * i] + n[1] * bl->nc[3 * i + 1] + n[2] * bl->nc[3 * i + 2] < REF_MIN_COS)
					continue;
				bl->use[i] = 1;
			}
		}
	}
}

/* After a step (frame t+1 is now frame t): adds frame t to the bank if it is good and some
 * segment it may store is turned more than reference_refresh degrees from its view in every
 * entry. Returns 1 if it did. */
static int bank_consider(struct trk_track *t, const struct trk_track_result *res, int sil)
{
	double novelty = 0;

	/* The bank's own rows must agree with the estimate too (their quality, like the frame's):
	 * a track that jumped to a wrong pose (the sign of an out-of-plane turn) would otherwise be
	 * kept for good in the entry. */
	if (t->n_bank >= t->bank_max || res->recovered || res->lost || res->quality < t->cfg.reference_quality ||
	    (res->reference_quality >= 0 && res->reference_quality < t->cfg.reference_quality) ||
	    !(res->status == TRK_CONVERGED || res->status == TRK_MAX_ITERATIONS) ||
	    (sil && res->iou < t->cfg.reference_iou))
		return 0;
	for (int j = 0; j < t->n_joints; j++) {
		double v[9], near = INFINITY;

		/* A segment is stored when it has enough pixels and, with the silhouette, most of
		 * them are foreground (its own quality). */
		t->bank_ok[j] = t->owns[j] && t->sup[0].count[j] >= TRK_MIN_SEGMENT_PIXELS &&
				(!sil || trk_track_segment_quality(t, j) >= t->cfg.reference_iou);
		if (!t->bank_ok[j])
			continue;
		segment_view(&t->cam, &t->world[j], v);
		for (unsigned e = 0; e < t->n_bank; e++)
			if (t->bank[e].lev[0].count[j])
				near = fmin(near, view_angle(v, t->bank[e].view[j]));
		novelty = fmax(novelty, near);
	}
	if (!(novelty > t->cfg.reference_refresh))
		return 0;
	bank_capture(t, t->n_bank++);
	return 1;
}

/* The bank's buffers, all made here: entries of bank_cap points per level (the finest level's
 * reference_points, a quarter per coarser level, at least 64, at most the level's pixels). */
static void bank_create(struct trk_track *t)
{
	size_t pick = 0;

	t->bank_max = t->cfg.reference_bank < TRK_REF_BANK_MAX ? t->cfg.reference_bank : TRK_REF_BANK_MAX;
	if (!(t->cfg.reference_refresh > 0))
		t->cfg.reference_refresh = BANK_ADD_DEG;
	if (!t->cfg.reference_points)
		t->cfg.reference_points = BANK_POINTS;
	if (!(t->cfg.reference_quality > 0))
		t->cfg.reference_quality = BANK_MIN_QUALITY;
	if (!(t->cfg.reference_iou > 0))
		t->cfg.reference_iou = BANK_MIN_IOU;
	if (t->cfg.reference_prefer == 0)
		t->cfg.reference_prefer = BANK_PREFER_DEG;
	for (unsigned l = 0; l < t->levels; l++) {
		size_t cap = t->cfg.reference_points >> (2 * l), px = (size_t)t->sup[l].w * t->sup[l].h;

		cap = cap < 64 ? 64 : cap;
		t->bank_cap[l] = cap < px ? cap : px;
		pick = t->bank_cap[l] > pick ? t->bank_cap[l] : pick;
	}
	t->bank = xcalloc(t->bank_max, sizeof(*t->bank));
	for (unsigned e = 0; e < t->bank_max; e++) {
		struct bank_entry *b = &t->bank[e];

		b->values = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
		b->view = xcalloc((size_t)t->n_joints, sizeof(*b->view));
		for (unsigned l = 0; l < t->levels; l++) {
			struct bank_level *bl = &b->lev[l];
			size_t cap = t->bank_cap[l];

			bl->p = xcalloc(3 * cap, sizeof(float));
			bl->nj = xcalloc(3 * cap, sizeof(float));
			bl->nc = xcalloc(3 * cap, sizeof(float));
			bl->i0 = xcalloc(cap, sizeof(float));
			bl->joint = xcalloc(cap, sizeof(int));
			bl->use = xcalloc(cap, 1);
			bl->first = xcalloc((size_t)t->n_joints, sizeof(size_t));
			bl->count = xcalloc((size_t)t->n_joints, sizeof(size_t));
		}
	}
	t->bank_sel = xcalloc((size_t)t->n_joints, sizeof(int));
	t->owns = xcalloc((size_t)t->n_joints, 1);
	t->bank_ok = xcalloc((size_t)t->n_joints, 1);
	t->bank_pick = xcalloc(pick, sizeof(size_t));
	t->bank_cursor = xcalloc((size_t)t->n_joints, sizeof(size_t));
	for (int c = 0; c < t->n_caps; c++)
		t->owns[t->caps[c].joint] = 1;
}

static void bank_destroy(struct trk_track *t)
{
	for (unsigned e = 0; t->bank && e < t->bank_max; e++) {
		struct bank_entry *b = &t->bank[e];

		free(b->values);
		free(b->view);
		for (unsigned l = 0; l < TRK_MAX_LEVELS; l++) {
			free(b->lev[l].p);
			free(b->lev[l].nj);
			free(b->lev[l].nc);
			free(b->lev[l].i0);
			free(b->lev[l].joint);
			free(b->lev[l].use);
			free(b->lev[l].first);
			free(b->lev[l].count);
		}
	}
	free(t->bank);
	free(t->bank_sel);
	free(t->owns);
	free(t->bank_ok);
	free(t->bank_pick);
	free(t->bank_cursor);
}

int trk_track_create(const struct trk_track_config *cfg, const struct trk_body *body,
		     const struct trk_capsule *caps, int n_caps, struct trk_track **out)
{
	struct trk_track *t;
	int nj = trk_body_n_joints(body);

	if (n_caps <= 0 || n_caps > 254) {
		log_error("tracker: %d capsules (1-254 supported)", n_caps);
		return -EINVAL;
	}
	for (int c = 0; c < n_caps; c++)
		if (caps[c].joint < 0 || caps[c].joint >= nj || !(caps[c].radius > 0)) {
			log_error("tracker: capsule %d: joint %d of %d, radius %g", c, caps[c].joint, nj,
				  caps[c].radius);
			return -EINVAL;
		}
	t = xcalloc(1, sizeof(*t));
	t->cfg = *cfg;
	if (!t->cfg.iterations)
		t->cfg.iterations = 8;
	if (!(t->cfg.damping > 0))
		t->cfg.damping = 1e-3;
	if (!(t->cfg.min_step_deg > 0))
		t->cfg.min_step_deg = 0.01;
	t->body = body;
	t->caps = caps;
	t->n_caps = n_caps;
	t->n_joints = nj;
	t->n_dofs = trk_body_n_dofs(body);
	for (int i = 0; i < 2; i++) {
		int rc = trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &t->pyr[i]);

		if (rc) {
			log_error("tracker: cannot make a pyramid for %ux%u frames", cfg->width, cfg->height);
			trk_track_destroy(t);
			return rc;
		}
	}
	t->levels = trk_pyramid_levels(t->pyr[0]);
	for (unsigned l = 0; l < t->levels; l++) {
		const struct trk_image *img = trk_pyramid_level(t->pyr[0], l);
		struct level_support *s = &t->sup[l];
		size_t n = (size_t)img->width * img->height;

		trk_image_create(&t->gx[l], img->width, img->height);
		trk_image_create(&t->gy[l], img->width, img->height);
		s->w = img->width;
		s->h = img->height;
		s->labels = xcalloc(n, 1);
		s->depth = xcalloc(n, sizeof(float));
		s->p = xcalloc(3 * n, sizeof(float));
		s->joint = xcalloc(n, sizeof(int));
		s->cap = xcalloc(n, sizeof(int));
		s->i0 = xcalloc(n, sizeof(float));
		if (cfg->reference > 0 && cfg->reference_bank < 2) {
			struct ref_support *r = &t->ref[l];

			r->p = xcalloc(3 * n, sizeof(float));
			r->nj = xcalloc(3 * n, sizeof(float));
			r->nc = xcalloc(3 * n, sizeof(float));
			r->joint = xcalloc(n, sizeof(int));
			r->i0 = xcalloc(n, sizeof(float));
			r->use = xcalloc(n, 1);
		}
		s->count = xcalloc((size_t)nj, sizeof(size_t));
		s->bp = xcalloc(3 * n, sizeof(float));
		s->bjoint = xcalloc(n, sizeof(int));
	}
	t->fg = xcalloc((size_t)cfg->width * cfg->height, 1);
	t->osite = xcalloc((size_t)cfg->width * cfg->height, 1);
	t->oidx = xcalloc((size_t)cfg->width * cfg->height, sizeof(int32_t));
	t->near = xcalloc((size_t)cfg->width * cfg->height, sizeof(int32_t));
	t->cov = xcalloc(4 * (size_t)cfg->width * cfg->height, sizeof(float));
	t->cov_b = xcalloc((size_t)cfg->width * cfg->height, sizeof(int32_t));
	/* Written by every step over the whole frame (fg) or wherever the foreground is (near):
	 * mapped now, not by the first step (trk_prefault). */
	trk_prefault(t->fg, (size_t)cfg->width * cfg->height);
	trk_prefault(t->near, (size_t)cfg->width * cfg->height * sizeof(int32_t));
	t->seg_pixels = xcalloc((size_t)nj, sizeof(size_t));
	t->seg_fg = xcalloc((size_t)nj, sizeof(size_t));
	t->good = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->twist = xcalloc((size_t)t->n_dofs + 1, sizeof(*t->twist));
	if (!(t->cfg.lost_iou > 0))
		t->cfg.lost_iou = 0.5;
	if (!(t->cfg.good_iou > 0))
		t->cfg.good_iou = 0.7;
	trk_image_create(&t->sd, cfg->width, cfg->height);
	trk_image_create(&t->sdx, cfg->width, cfg->height);
	trk_image_create(&t->sdy, cfg->width, cfg->height);
	if (!(t->cfg.fg_threshold > 0))
		t->cfg.fg_threshold = 10;
	if (!(t->cfg.sil_cutoff > 0))
		t->cfg.sil_cutoff = 4;
	trk_chain_create(body, &t->chain);
	t->values = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->prev_values = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->est = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->best = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->guess = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->phi = xcalloc((size_t)t->n_dofs + 2, sizeof(double));
	t->start = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->pw = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->poff = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->ref_values = xcalloc((size_t)t->n_dofs + 1, sizeof(double));
	t->world = xcalloc((size_t)nj, sizeof(*t->world));
	t->m = xcalloc((size_t)nj, sizeof(*t->m));
	t->joint_speed = xcalloc((size_t)nj, sizeof(double));
	if (cfg->reference > 0 && cfg->reference_bank >= 2)
		bank_create(t);
	if (cfg->limb_search)
		t->limb = trk_limb_create(body, caps, n_caps, cfg->limb_lost, cfg->limb_range, cfg->limb_margin,
					  cfg->limb_appearance, cfg->limb_appearance_lost);
	*out = t;
	return 0;
}

void trk_track_destroy(struct trk_track *t)
{
	if (!t)
		return;
	for (int i = 0; i < 2; i++)
		trk_pyramid_destroy(t->pyr[i]);
	for (unsigned l = 0; l < t->levels; l++) {
		trk_image_destroy(&t->gx[l]);
		trk_image_destroy(&t->gy[l]);
		free(t->sup[l].labels);
		free(t->sup[l].depth);
		free(t->sup[l].p);
		free(t->sup[l].joint);
		free(t->sup[l].cap);
		free(t->sup[l].i0);
		free(t->ref[l].p);
		free(t->ref[l].nj);
		free(t->ref[l].nc);
		free(t->ref[l].joint);
		free(t->ref[l].i0);
		free(t->ref[l].use);
		free(t->sup[l].count);
		free(t->sup[l].bp);
		free(t->sup[l].bjoint);
	}
	free(t->fg);
	free(t->osite);
	free(t->oidx);
	free(t->near);
	free(t->cov);
	free(t->cov_b);
	free(t->seg_pixels);
	free(t->seg_fg);
	free(t->good);
	free(t->twist);
	trk_image_destroy(&t->sd);
	trk_image_destroy(&t->sdx);
	trk_image_destroy(&t->sdy);
	trk_chain_destroy(t->chain);
	free(t->values);
	free(t->prev_values);
	free(t->est);
	free(t->best);
	free(t->guess);
	free(t->phi);
	free(t->start);
	free(t->pw);
	free(t->poff);
	free(t->ref_values);
	free(t->world);
	free(t->m);
	bank_destroy(t);
	trk_limb_destroy(t->limb);
	free(t->joint_speed);
	free(t);
}

static int check_frame(const struct trk_track *t, const struct frame *f)
{
	if (f->width != t->cfg.width || f->height != t->cfg.height) {
		log_error("tracker: frame is %ux%u, the tracker was made for %ux%u", f->width, f->height,
			  t->cfg.width, t->cfg.height);
		return -EINVAL;
	}
	return 0;
}

int trk_track_start(struct trk_track *t, const struct frame *f0, const double *values,
		    const struct trk_camera *cam)
{
	int rc = check_frame(t, f0);

	if (rc)
		return rc;
	trk_pyramid_build(t->pyr[t->cur], f0->luma, f0->stride, !t->cfg.no_smoothing);
	memcpy(t->values, values, (size_t)t->n_dofs * sizeof(double));
	memcpy(t->start, values, (size_t)t->n_dofs * sizeof(double));
	t->cam = *cam;
	t->started = 1;
	t->have_prev = 0;
	t->have_guess = 0;
	t->have_good = 0;
	if (t->limb)
		trk_limb_reset(t->limb);
	build_support(t);
	if (t->limb && t->cfg.limb_appearance > 0) {
		const struct level_support *s0 = &t->sup[0];
		struct trk_limb_frame fr = {
			.cam = &t->cam, .width = s0->w, .height = s0->h, .labels = s0->labels, .depth = s0->depth,
			.img = trk_pyramid_level(t->pyr[t->cur], limb_app_level(t)), .img_level = limb_app_level(t),
		};

		trk_limb_capture(t->limb, &fr, t->values);
	}
	if (t->bank) {
		/* Entry 0, the start frame: every segment it shows. */
		for (int j = 0; j < t->n_joints; j++)
			t->bank_ok[j] = t->owns[j];
		bank_capture(t, 0);
		t->n_bank = 1;
	} else if (t->cfg.reference > 0) {
		capture_reference(t);
	}
	return 0;
}

int trk_track_bank_add(struct trk_track *t, const double *values)
{
	if (!t->started || !t->bank)
		return -ENODATA;
	if (t->n_bank >= t->bank_max)
		return -ENOSPC;
	/* Frame t at the given pose: its support made there, kept, then made again at the
	 * track's own pose. */
	memcpy(t->est, t->values, (size_t)t->n_dofs * sizeof(double));
	memcpy(t->values, values, (size_t)t->n_dofs * sizeof(double));
	build_support(t);
	for (int j = 0; j < t->n_joints; j++)
		t->bank_ok[j] = t->owns[j] && t->sup[0].count[j] >= TRK_MIN_SEGMENT_PIXELS;
	bank_capture(t, t->n_bank++);
	memcpy(t->values, t->est, (size_t)t->n_dofs * sizeof(double));
	build_support(t);
	return 0;
}

/* Overall and per-segment agreement of the model (level-0 support at the new pose) with the
 * foreground of frame t+1: intersection over union, and per joint the share of its pixels that
 * are foreground. Remembers the pose as the last good one, or flags the frame lost. */
static void check_track(struct trk_track *t, struct trk_track_result *res)
{
	const struct level_support *s0 = &t->sup[0];
	size_t both = 0, either = 0, n = (size_t)s0->w * s0->h;
	double sx = 0, sy = 0;
	size_t nf = 0;

	memset(t->seg_pixels, 0, (size_t)t->n_joints * sizeof(size_t));
	memset(t->seg_fg, 0, (size_t)t->n_joints * sizeof(size_t));
	for (size_t k = 0; k < n; k++) {
		uint8_t lab = s0->labels[k];

		both += lab && t->fg[k];
		either += lab || t->fg[k];
		if (t->fg[k]) {
			sx += (double)(k % s0->w);
			sy += (double)(k / s0->w);
			nf++;
		}
		if (lab && lab != 255) {
			int j = t->caps[lab - 1].joint;

			t->seg_pixels[j]++;
			t->seg_fg[j] += t->fg[k];
		}
	}
	res->iou = either ? (double)both / (double)either : 0;
	res->lost = res->iou < t->cfg.lost_iou;
	t->fg_cx = nf ? sx / (double)nf : 0;
	t->fg_cy = nf ? sy / (double)nf : 0;
	if (res->iou >= t->cfg.good_iou && nf) {
		memcpy(t->good, t->values, (size_t)t->n_dofs * sizeof(double));
		t->good_cam = t->cam;
		t->good_cx = t->fg_cx;
		t->good_cy = t->fg_cy;
		t->have_good = 1;
	}
}

static void recover(struct trk_track *t)
{
	double d[3] = { (t->fg_cx - t->good_cx) / t->good_cam.scale, (t->fg_cy - t->good_cy) / t->good_cam.scale, 0 };
	double dw[3];

	memcpy(t->values, t->good, (size_t)t->n_dofs * sizeof(double));
	t->cam = t->good_cam;
	trk_body_twists(t->body, t->values, t->world, t->twist);
	if (t->cam.focal > 0) {
		/* Perspective: the shift at the root's depth. */
		double ppu = px_per_unit(&t->cam, t->world[0].t);

		d[0] = (t->fg_cx - t->good_cx) / ppu;
		d[1] = (t->fg_cy - t->good_cy) / ppu;
	}
	/* Image shift -> world shift (camera to world is r^T), onto the root's position axes. */
	for (int i = 0; i < 3; i++)
		dw[i] = t->cam.r[i] * d[0] + t->cam.r[3 + i] * d[1] + t->cam.r[6 + i] * d[2];
	for (int k = 0; k < t->n_dofs; k++)
		if (trk_body_dof_joint(t->body, k) == 0 && !trk_body_dof_rotation(t->body, k))
			t->values[k] += t->twist[k][0] * dw[0] + t->twist[k][1] * dw[1] + t->twist[k][2] * dw[2];
	t->have_prev = 0; /* no velocity across a recovery */
}

double trk_track_segment_quality(const struct trk_track *t, int joint)
{
	if (joint < 0 || joint >= t->n_joints || !t->seg_pixels[joint])
		return -1;
	return (double)t->seg_fg[joint] / (double)t->seg_pixels[joint];
}

int trk_track_set_background(struct trk_track *t, struct trk_bg *bg)
{
	if (bg) {
		unsigned w, h;

		trk_bg_size(bg, &w, &h);
		if (w != t->cfg.width || h != t->cfg.height || !trk_bg_frames(bg)) {
			log_error("background model of %ux%u pixels and %zu frames for %ux%u frames",
				  w, h, trk_bg_frames(bg), t->cfg.width, t->cfg.height);
			return -EINVAL;
		}
	}
	t->bg = bg;
	return 0;
}

int trk_track_guess(struct trk_track *t, const double *values, const struct trk_camera *cam)
{
	if (!t->started)
		return -ENODATA;
	memcpy(t->guess, values, (size_t)t->n_dofs * sizeof(double));
	t->guess_cam = *cam;
	t->have_guess = 1;
	return 0;
}

/* Per-limb re-detection (cfg.limb_search) after check_track: limbs whose segments slid off the
 * foreground are searched with the rest of the body held. A moved limb changes the pose of
 * frame t+1, so its support and the frame's check are made again; a frame the search makes
 * good is then not lost, and only a frame still lost falls back to the whole-body recovery. */
static void limb_search(struct trk_track *t, struct trk_track_result *res)
{
	const struct level_support *s0 = &t->sup[0];
	unsigned al = limb_app_level(t);
	struct trk_limb_frame fr = {
		.cam = &t->cam, .width = s0->w, .height = s0->h, .labels = s0->labels, .fg = t->fg,
		.seg_pixels = t->seg_pixels, .seg_fg = t->seg_fg, .prev = t->prev_values,
		.lo = t->cfg.lo, .hi = t->cfg.hi, .depth = s0->depth,
		.img = t->cfg.limb_appearance > 0 ? trk_pyramid_level(t->pyr[t->cur], al) : NULL, .img_level = al,
	};
	int flagged = 0, moved = trk_limb_search(t->limb, &fr, t->values, &flagged);

	res->limbs_lost = (unsigned)flagged;
	res->limbs_redetected = (unsigned)moved;
	if (moved) {
		/* No velocity for the moved limb: its jump is a correction, not motion. */
		t->have_prev = 0;
		build_support(t);
		check_track(t, res);
	}
	/* The unflagged limbs of a good frame keep its appearance (the support map is the
	 * pose's own again after a move). */
	if (t->cfg.limb_appearance_refresh && fr.img && !res->lost && res->iou >= t->cfg.good_iou)
		trk_limb_refresh(t->limb, &fr, t->values);
}

int trk_track_step(struct trk_track *t, const struct frame *f1, double *values, struct trk_camera *cam,
		   struct trk_track_result *res)
{
	int nxt = !t->cur, rc = check_frame(t, f1);
	struct trk_camera est_cam = t->cam;
	double k2 = t->cfg.robust_k * t->cfg.robust_k;

	if (rc)
		return rc;
	if (!t->started)
		return -ENODATA;
	memset(res, 0, sizeof(*res));
	res->status = TRK_MAX_ITERATIONS;
	trk_pyramid_build(t->pyr[nxt], f1->luma, f1->stride, !t->cfg.no_smoothing);
	for (unsigned l = 0; l < t->levels; l++)
		trk_gradient(trk_pyramid_level(t->pyr[nxt], l), &t->gx[l], &t->gy[l]);
	int sil = t->bg && t->cfg.silhouette > 0;

	if (sil) {
		rc = trk_bg_foreground(t->bg, f1, t->cfg.fg_threshold, t->fg);
		if (rc < 0)
			return rc;
		res->foreground = (size_t)rc;
		trk_signed_distance(t->bg, t->fg, &t->sd);
		trk_gradient(&t->sd, &t->sdx, &t->sdy);
		t->ncov = 0;
		/* Only where the loop below reads it (foreground): a third of the full transform. */
		if (t->cfg.coverage > 0 && trk_nearest_site_in(t->bg, t->osite, t->fg, t->near) == 0) {
			const struct level_support *s0 = &t->sup[0];
			unsigned w = s0->w;

			for (size_t k = 0; k < (size_t)w * s0->h; k++) {
				if (!t->fg[k] || s0->labels[k])
					continue;
				int32_t site = t->near[k], b = site >= 0 ? t->oidx[site] : -1;
				double dx = (double)(k % w) - (double)(site % (int32_t)w);
				double dy = (double)(k / w) - (double)(site / (int32_t)w), d = hypot(dx, dy);

				if (b < 0 || !(d > 0))
					continue;
				float *cv = t->cov + 4 * t->ncov;

				cv[0] = (float)(k % w);
				cv[1] = (float)(k / w);
				cv[2] = (float)(dx / d);
				cv[3] = (float)(dy / d);
				t->cov_b[t->ncov++] = b;
			}
		}
	}
	memcpy(t->est, t->values, (size_t)t->n_dofs * sizeof(double));
	if (t->have_guess) {
		memcpy(t->est, t->guess, (size_t)t->n_dofs * sizeof(double));
		est_cam.scale = t->guess_cam.scale;
		t->have_guess = 0;
	} else if (t->cfg.predict && t->have_prev) {
		/* Constant velocity: the last frame's motion again. */
		for (int k = 0; k < t->n_dofs; k++)
			t->est[k] += t->values[k] - t->prev_values[k];
		if (!(t->cam.focal > 0))
			est_cam.scale *= t->cam.scale / t->prev_cam.scale;
	} else if (t->cfg.fast_predict > 0 && t->have_prev) {
		/* Constant velocity for the fast joints only: one whose rotation changed by more
		 * than fast_predict degrees in the last step (a swinging hand) starts where that
		 * motion goes on; the slow rest starts at frame t's pose, as without a prediction. */
		for (int j = 0; j < t->n_joints; j++)
			t->joint_speed[j] = 0;
		for (int k = 0; k < t->n_dofs; k++)
			if (trk_body_dof_rotation(t->body, k)) {
				int j = trk_body_dof_joint(t->body, k);

				t->joint_speed[j] = fmax(t->joint_speed[j], fabs(t->values[k] - t->prev_values[k]));
			}
		for (int k = 0; k < t->n_dofs; k++)
			if (trk_body_dof_rotation(t->body, k) && t->joint_speed[trk_body_dof_joint(t->body, k)] > t->cfg.fast_predict)
				t->est[k] += t->values[k] - t->prev_values[k];
	}
	clamp_limits(t, t->est);
	int use_bank = t->bank != NULL, use_ref = t->cfg.reference > 0 && !use_bank;
	double rk = t->cfg.reference_cutoff > 0 ? t->cfg.reference_cutoff
		    : t->cfg.robust_k > 0   ? t->cfg.robust_k
					    : REF_TUKEY_K;
	double rk2 = rk * rk;

	if (use_ref)
		reference_visibility(t);
	if (use_bank) {
		bank_select(t);
		bank_visibility(t);
	}
	for (int l = (int)t->levels - 1; l >= 0; l--) {
		const struct level_support *s = &t->sup[l];
		const struct trk_image *i1 = trk_pyramid_level(t->pyr[nxt], (unsigned)l);
		struct trk_camera c = level_camera(&est_cam, (unsigned)l), best_cam = c;
		double lambda = t->cfg.damping, best_cost = INFINITY, wsil = -1;
		double lscale = ldexp(1.0, l), cut = t->cfg.sil_cutoff, cut2 = cut * cut;
		int done = 0, retry = 0;

		memcpy(t->best, t->est, (size_t)t->n_dofs * sizeof(double));

		for (unsigned it = 0; it < t->cfg.iterations && !done; it++) {
			size_t inside = 0, good = 0;
			double ss = 0, step = 0, cost, g2 = 0, ssb = 0, ssr = 0;

			trk_chain_begin(t->chain, &c, t->est);
			joint_maps(t, &c);
			for (size_t i = 0; i < s->n; i++) {
				const double *m = t->m[s->joint[i]];
				const float *p = s->p + 3 * i;
				double img[2], z;
				float v[3];

				project_point(m, p, &c, img, &z);
				if (!sample3(i1, &t->gx[l], &t->gy[l], img[0], img[1], v))
					continue;
				double r = s->i0[i] - v[0], w = 1;

				inside++;
				ss += r * r;
				g2 += (double)v[1] * v[1] + (double)v[2] * v[2];
				good += fabs(r) < 10;
				if (k2 > 0) {
					double u = r * r / k2;

					if (u >= 1)
						continue;
					w = (1 - u) * (1 - u);
				}
				trk_chain_add(t->chain, s->joint[i], img, z, v[1], v[2], r, w);
			}
			/* Reference rows: the same rows against the reference frame's brightness,
			 * It = I_ref(x_ref) - I(t+1)(W(x_ref)), with frame t+1's gradients at the
			 * warped point; Tukey-weighted, only for points frame t still shows as they
			 * were (reference_visibility). They tie the track to fixed appearance, so
			 * frame-to-frame errors do not add up. */
			if (use_ref) {
				const struct ref_support *rs = &t->ref[l];

				for (size_t i = 0; i < rs->n; i++) {
					if (!rs->use[i])
						continue;
					double img[2], z;
					float v[3];

					project_point(t->m[rs->joint[i]], rs->p + 3 * i, &c, img, &z);
					if (!sample3(i1, &t->gx[l], &t->gy[l], img[0], img[1], v))
						continue;
					double r = rs->i0[i] - v[0], u = r * r / rk2;

					if (u >= 1) {
						ssr += rk2 / 3;
						continue;
					}
					ssr += rk2 / 3 * (1 - (1 - u) * (1 - u) * (1 - u));
					trk_chain_add(t->chain, rs->joint[i], img, z, v[1], v[2], r,
						      t->cfg.reference * (1 - u) * (1 - u));
				}
				ssr *= t->cfg.reference;
			}
			/* The bank's rows: the same, each segment against its selected entry. */
			if (use_bank) {
				size_t bn = 0, bgood = 0;

				for (int j = 0; j < t->n_joints; j++) {
					if (t->bank_sel[j] < 0)
						continue;
					const struct bank_level *bl = &t->bank[t->bank_sel[j]].lev[l];
					double ws = bl->wscale;

					for (size_t i = bl->first[j]; i < bl->first[j] + bl->count[j]; i++) {
						if (!bl->use[i])
							continue;
						double img[2], z;
						float v[3];

						project_point(t->m[j], bl->p + 3 * i, &c, img, &z);
						if (!sample3(i1, &t->gx[l], &t->gy[l], img[0], img[1], v))
							continue;
						double r = bl->i0[i] - v[0], u = r * r / rk2;

						bn++;
						bgood += fabs(r) < 10;
						if (u >= 1) {
							ssr += ws * rk2 / 3;
							continue;
						}
						ssr += ws * rk2 / 3 * (1 - (1 - u) * (1 - u) * (1 - u));
						trk_chain_add(t->chain, j, img, z, v[1], v[2], r,
							      ws * t->cfg.reference * (1 - u) * (1 - u));
					}
				}
				ssr *= t->cfg.reference;
				if (l == 0)
					res->reference_quality = bn ? (double)bgood / (double)bn : -1;
			}
			/* Silhouette rows: each model outline pixel, moved with its joint, should land
			 * on the foreground's outline pixels (signed distance -0.5 there, at this
			 * level's pixel size). Weighted like a textured pixel (the level's mean
			 * squared gradient, fixed at its first iteration so the cost stays one
			 * function), Tukey above the cut-off: a far outline is another limb's. */
			if (sil && inside) {
				if (wsil < 0)
					wsil = t->cfg.silhouette * g2 / (double)inside;
				for (size_t i = 0; i < s->nb; i++) {
					const double *m = t->m[s->bjoint[i]];
					const float *p = s->bp + 3 * i;
					double img[2], z;
					float v[3];

					project_point(m, p, &c, img, &z);
					if (!sample3(&t->sd, &t->sdx, &t->sdy, img[0] * lscale, img[1] * lscale, v))
						continue;
					double r = (-0.5 * lscale - v[0]) / lscale, u = r * r / cut2;

					if (u >= 1) {
						ssb += cut2 / 3;
						continue;
					}
					ssb += cut2 / 3 * (1 - (1 - u) * (1 - u) * (1 - u));
					trk_chain_add(t->chain, s->bjoint[i], img, z, v[1], v[2], r,
						      wsil * (1 - u) * (1 - u));
				}
				/* Coverage rows: a foreground pixel the model misses pulls the model's
				 * nearest outline pixel towards it, along the line between them, so a
				 * limb that slid off its image comes back (the rows above only pull
				 * outline pixels onto some outline, and a model limb has none where it
				 * is absent). */
				const struct level_support *s0 = &t->sup[0];
				/* Multiplications by exact inverses (2^-l always, 1 / cc2 at the default
				 * cut-off 4): three divisions per pair and iteration were a third of this. */
				double cc = 2 * cut, cc2 = cc * cc, il = 1 / lscale, icc2 = 1 / cc2;

				/* Consecutive pairs of one outline point (runs of 4-5 in raster order)
				 * share its projection, and their rows differ only in (ix, iy) = d, their
				 * direction, which the row's features take linearly (f = A d). So a run's
				 * sum of w f f^T and w f r is A S A^T and A beta (S = sum w d d^T,
				 * beta = sum w r d): two rows, d_k the columns of S = L L^T (pivoted on the
				 * larger diagonal) and r = L^-1 beta, instead of one per pair. */
				for (size_t i = 0, e; i < t->ncov; i = e) {
					int32_t b = t->cov_b[i];
					const double *m = t->m[s0->bjoint[b]];
					const float *p = s0->bp + 3 * b;
					double img[2], z, sxx = 0, sxy = 0, syy = 0, bx = 0, by = 0;

					project_point(m, p, &c, img, &z);
					for (e = i; e < t->ncov && t->cov_b[e] == b; e++) {
						const float *cv = t->cov + 4 * e;
						double r = cv[2] * (cv[0] * il - img[0]) + cv[3] * (cv[1] * il - img[1]);
						double u = r * r * icc2, w;

						if (u >= 1) {
							ssb += t->cfg.coverage * cc2 / 3;
							continue;
						}
						ssb += t->cfg.coverage * cc2 / 3 * (1 - (1 - u) * (1 - u) * (1 - u));
						w = t->cfg.coverage * wsil * (1 - u) * (1 - u);
						if (e + 1 == i + 1 && (e + 1 == t->ncov || t->cov_b[e + 1] != b)) {
							trk_chain_add(t->chain, s0->bjoint[b], img, z, cv[2], cv[3], r, w);
							continue; /* a run of one: its own row, as is */
						}
						sxx += w * cv[2] * cv[2];
						sxy += w * cv[2] * cv[3];
						syy += w * cv[3] * cv[3];
						bx += w * r * cv[2];
						by += w * r * cv[3];
					}
					if (!(sxx + syy > 0))
						continue;
					int sw = syy > sxx; /* pivot: (a, c) = (y, x) */
					double l0 = sqrt(sw ? syy : sxx), l1 = sxy / l0, l2 = (sw ? sxx : syy) - l1 * l1;
					double r0 = (sw ? by : bx) / l0, d0[2] = { sw ? l1 : l0, sw ? l0 : l1 };

					trk_chain_add(t->chain, s0->bjoint[b], img, z, d0[0], d0[1], r0, 1);
					if (l2 > 0) { /* rank 2 (a single direction leaves rounding here) */
						l2 = sqrt(l2);
						trk_chain_add(t->chain, s0->bjoint[b], img, z, sw ? l2 : 0, sw ? 0 : l2,
							      ((sw ? bx : by) - l1 * r0) / l2, 1);
					}
				}
				ssb *= wsil;
			}
			if (l == 0) {
				res->pixels = inside;
				res->rms_residual = inside ? sqrt(ss / (double)inside) : 0;
				res->quality = s->n ? (double)good / (double)s->n : 0;
			}
			/* A level with too few pixels to fix anything (a small body at the
			 * coarsest) is skipped; the finer levels take over. */
			if (l > 0 && inside < 50)
				break;
			if (inside * 4 < s->n || !inside) {
				res->status = inside ? TRK_OUT_OF_VIEW : TRK_DEGENERATE;
				goto out;
			}
			/* Levenberg-Marquardt: an update that raised the mean squared It is undone
			 * and retried with more damping (the step is re-solved at the best point). */
			cost = (ss + ssb + ssr) / (double)inside;
			if (cost > best_cost * (1 + 1e-4)) {
				memcpy(t->est, t->best, (size_t)t->n_dofs * sizeof(double));
				c = best_cam;
				lambda *= 10;
				retry = 1;
				res->iterations++;
				if (lambda > 1e6)
					break;
				continue;
			}
			/* The last step was good: less damping. Not after a retry, which only
			 * re-formed the equations at the best point: lowering the damping there
			 * undid the raise, and the same rejected step came back forever. */
			if (!retry && best_cost < INFINITY)
				lambda = fmax(lambda / 10, t->cfg.damping);
			retry = 0;
			memcpy(t->best, t->est, (size_t)t->n_dofs * sizeof(double));
			best_cam = c;
			best_cost = cost;
			if (t->cfg.prior > 0 || t->cfg.scale_prior > 0 || t->cfg.anchor) {
				/* Two pulls on a DOF, w1 towards frame t's pose and w2 towards the
				 * start (anchor), are one of weight w1 + w2 towards their weighted
				 * mean: w1 (x - a)^2 + w2 (x - b)^2 differs from (w1 + w2) (x - m)^2 by
				 * a constant. */
				/* Under perspective there is no scale unknown to hold. */
				t->pw[0] = c.focal > 0 ? 0 : t->cfg.scale_prior;
				t->poff[0] = c.focal > 0 ? 0 : ldexp(c.scale, l) / t->cam.scale - 1;
				for (int k = 0; k < t->n_dofs; k++) {
					double w1 = t->cfg.prior * (t->cfg.dof_prior ? t->cfg.dof_prior[k] : 1);
					double w2 = t->cfg.anchor ? t->cfg.anchor[k] : 0, w = w1 + w2;

					t->pw[1 + k] = w;
					/* Without an anchor exactly the old offset: the tracks are chaotic,
					 * a rounding change moves them by several pixels. */
					t->poff[1 + k] = !(w2 > 0) ? t->est[k] - t->values[k]
						       : (w1 * (t->est[k] - t->values[k]) + w2 * (t->est[k] - t->start[k])) / w;
				}
				trk_chain_prior_dofs(t->chain, t->pw, t->poff);
			}
			if (trk_chain_solve(t->chain, lambda, t->phi)) {
				res->status = TRK_DEGENERATE;
				goto out;
			}
			trk_chain_apply(t->chain, t->phi, t->est, &c);
			clamp_limits(t, t->est);
			res->iterations++;
			double ppu = c.focal > 0 ? px_per_unit(&c, trk_chain_world(t->chain)[0].t) : c.scale;

			for (int k = 0; k < t->n_dofs; k++) {
				double d = fabs(t->phi[1 + k]);

				/* A DOF held at its limit keeps proposing the same step: count what moved. */
				if (t->cfg.lo && t->cfg.hi)
					d = fabs(t->est[k] - t->best[k]) *
					    (trk_body_dof_rotation(t->body, k) ? M_PI / 180 : 1.0);
				/* Positions as the pixels they move, against 0.01 px. */
				step = fmax(step, trk_body_dof_rotation(t->body, k) ? d * 180 / M_PI
										 : d * ppu * t->cfg.min_step_deg / 0.01);
			}
			res->last_step_deg = step;
			done = step < t->cfg.min_step_deg;
		}
		if (!done) {
			/* Leave the level at its best point, not at an untested last step. */
			memcpy(t->est, t->best, (size_t)t->n_dofs * sizeof(double));
			c = best_cam;
		}
		est_cam.scale = ldexp(c.scale, l);
		if (l == 0 && done)
			res->status = TRK_CONVERGED;
	}
out:
	memcpy(t->prev_values, t->values, (size_t)t->n_dofs * sizeof(double));
	t->prev_cam = t->cam;
	t->have_prev = 1;
	if (res->status == TRK_CONVERGED || res->status == TRK_MAX_ITERATIONS) {
		memcpy(t->values, t->est, (size_t)t->n_dofs * sizeof(double));
		t->cam = est_cam;
	}
	t->cur = nxt;
	build_support(t);
	if (sil) {
		check_track(t, res);
		if (t->limb)
			limb_search(t, res);
		if (res->lost && t->have_good) {
			/* Recovery without a restart: the last good pose, moved by the shift of the
			 * foreground's centroid since then, becomes frame t+1's pose, and the next
			 * step starts from it. */
			recover(t);
			build_support(t);
			res->recovered = 1;
		}
	}
	if (use_bank) {
		res->keyframe = bank_consider(t, res, sil);
		res->bank_entries = t->n_bank;
	} else if (t->cfg.reference > 0 && t->cfg.reference_refresh > 0 && !res->recovered && !res->lost &&
	    res->quality >= 0.5 && (res->status == TRK_CONVERGED || res->status == TRK_MAX_ITERATIONS)) {
		double far = 0;

		for (int k = 0; k < t->n_dofs; k++)
			if (trk_body_dof_rotation(t->body, k))
				far = fmax(far, fabs(t->values[k] - t->ref_values[k]));
		if (far > t->cfg.reference_refresh) {
			capture_reference(t);
			res->keyframe = 1;
		}
	}
	memcpy(values, t->values, (size_t)t->n_dofs * sizeof(double));
	*cam = t->cam;
	return 0;
}
