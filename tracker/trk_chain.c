/* SPDX-License-Identifier: MIT */
/* trk_chain: the per-pixel rows of eq 2.23-2.26 and their normal equations, for a whole body.
 *
 * At the linearization point every DOF's twist is moved into the camera frame and scaled to
 * image units (v times the camera scale), so a pixel at image offset (x, y) from the camera
 * axis and depth z moves by P (w x q + v) per unit of that DOF (eq 2.18, 2.22), q = (x, y, z).
 *
 * Why this is cheap: a pixel's entry for DOF k, ix (w_y z - w_z y + v_x) + iy (w_z x - w_x z
 * + v_y), is the dot product of six numbers of the pixel, f = (ix x + iy y, ix, iy, -iy z,
 * ix z, iy x - ix y), with six numbers of the DOF, c_k = (0, v_x, v_y, w_x, w_y, w_z) (the
 * scale column has c = e_0). So every row is f^T C, and a segment's whole contribution to
 * B^T B is C^T (sum w f f^T) C: a pixel only adds to its joint's 6 x 6 moment matrix (and
 * sum w f it), whatever the chain's length, and the moments are folded into B^T B when the
 * prior or the solve needs it. A DOF pair (a, b) with a's joint an ancestor of (or equal to)
 * b's is seen by exactly the pixels of b's joint's subtree, so each entry is
 * c_a^T M_sub(b) c_b with M_sub the moments summed over that subtree. The same numbers as
 * adding the rows one by one (exact algebra, double throughout; the positions are taken
 * about the root joint so that the regrouping costs no precision, see trk_chain_begin), at
 * 12 vector multiply-adds per pixel instead of (chain length)^2 / 2 scalar ones.
 *
 * A perspective camera only changes the six numbers: a pixel at camera point P (world units)
 * has f = (g, P x g) with g = (fl / Z) (ix, iy, -(ix X + iy Y) / Z), the transpose of the
 * projection's Jacobian applied to the gradient, and c_k = (v, w) in the camera frame (all six
 * non-zero: v_z now moves pixels). Positions are again taken about the root. */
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

/* Per joint: row a of sum w f_a [f, it, 0] (6 rows of 8: the full 6 x 6 moment matrix, then
 * sum w f_a it). Full rows of 8 doubles rather than the 27 distinct sums: a pixel's update is
 * then 12 vector multiply-adds and stores (AVX2) instead of 27 scalar ones, the stores being
 * what bounds it. */
#define MOM_ROW 8
#define MOM_STRIDE (6 * MOM_ROW)

struct trk_chain {
	const struct trk_body *body;
	int n_dofs, n, n_joints; /* n = 1 + n_dofs unknowns */
	int *chain_start, *chain_len, *chain_dofs; /* per joint: the DOFs that move it */
	int *sub_start, *sub_len, *sub_joints;     /* per joint: the joints of its subtree */
	int *dof_joint;
	struct trk_camera cam;
	struct mo_xform *world;
	double (*twist)[6];     /* world frame, from trk_body_twists */
	double (*coef)[6];      /* per DOF: c_k, its twist in the camera frame, image units */
	double ref[3];          /* the features' origin, joint 0 (the root): x, y from the camera
				 * axis, depth */
	double coef_scale[6];   /* c of the scale column for that origin */
	double *mom;            /* n_joints x MOM_STRIDE, since the last fold (aligned) */
	double (*sub)[43];      /* per joint: scratch, its subtree's M (6 x 6 full), b (6), trace */
	int pending;            /* whether pixels were added since the last fold */
	double *btb, *btz;      /* n x n (upper triangle used), n */
	double *chol;           /* scratch: the factor U (n x n, only the structural entries) */
	/* Per unknown u: the unknowns before it that can couple with it (the scale, the DOFs of
	 * u's joint before u and those of its ancestors), and those after it (its descendants). */
	int *anc_start, *anc_len, *anc, *desc_start, *desc_len, *desc;
};

static void __attribute__((noinline)) project_persp(const struct trk_camera *cam, const double x[3], double img[2],
						     double *depth)
{
	double q[3];

	mo_mat_vec(cam->r, x, q);
	for (int i = 0; i < 3; i++)
		q[i] += cam->t[i];
	img[0] = cam->focal * q[0] / q[2] + cam->cx;
	img[1] = cam->focal * q[1] / q[2] + cam->cy;
	if (depth)
		*depth = q[2];
}

void trk_camera_project(const struct trk_camera *cam, const double x[3], double img[2], double *depth)
{
	double q[3];

	/* Out of line, so that the scaled orthographic path compiles (and rounds) as before. */
	if (cam->focal > 0) {
		project_persp(cam, x, img, depth);
		return;
	}
	mo_mat_vec(cam->r, x, q);
	for (int i = 0; i < 3; i++)
		q[i] += cam->t[i];
	img[0] = cam->scale * q[0] + cam->cx;
	img[1] = cam->scale * q[1] + cam->cy;
	if (depth)
		*depth = cam->scale * q[2];
}

int trk_chain_create(const struct trk_body *body, struct trk_chain **out)
{
	struct trk_chain *c = xcalloc(1, sizeof(*c));
	int nj = trk_body_n_joints(body), total = 0, subs = 0;

	c->body = body;
	c->n_dofs = trk_body_n_dofs(body);
	c->n = 1 + c->n_dofs;
	c->n_joints = nj;
	c->chain_start = xcalloc((size_t)nj, sizeof(int));
	c->chain_len = xcalloc((size_t)nj, sizeof(int));
	for (int j = 0; j < nj; j++)
		for (int k = 0; k < c->n_dofs; k++)
			total += trk_body_dof_moves(body, k, j);
	c->chain_dofs = xcalloc((size_t)total + 1, sizeof(int));
	total = 0;
	for (int j = 0; j < nj; j++) {
		c->chain_start[j] = total;
		for (int k = 0; k < c->n_dofs; k++)
			if (trk_body_dof_moves(body, k, j))
				c->chain_dofs[total++] = k;
		c->chain_len[j] = total - c->chain_start[j];
	}
	/* A joint's subtree = the joints its own DOFs move; only joints with DOFs need it. */
	c->dof_joint = xcalloc((size_t)c->n_dofs + 1, sizeof(int));
	for (int k = 0; k < c->n_dofs; k++)
		c->dof_joint[k] = trk_body_dof_joint(body, k);
	c->sub_start = xcalloc((size_t)nj, sizeof(int));
	c->sub_len = xcalloc((size_t)nj, sizeof(int));
	c->sub_joints = xcalloc((size_t)nj * nj + 1, sizeof(int));
	for (int k = 0; k < c->n_dofs; k++) {
		int owner = c->dof_joint[k];

		if (c->sub_len[owner])
			continue;
		c->sub_start[owner] = subs;
		for (int j = 0; j < nj; j++)
			if (trk_body_dof_moves(body, k, j))
				c->sub_joints[subs++] = j;
		c->sub_len[owner] = subs - c->sub_start[owner];
	}
	c->world = xcalloc((size_t)nj, sizeof(*c->world));
	c->twist = xcalloc((size_t)c->n_dofs + 1, sizeof(*c->twist));
	c->coef = xcalloc((size_t)c->n_dofs + 1, sizeof(*c->coef));
	c->mom = trk_alloc_aligned((size_t)nj * MOM_STRIDE * sizeof(double));
	memset(c->mom, 0, (size_t)nj * MOM_STRIDE * sizeof(double));
	c->sub = xcalloc((size_t)nj, sizeof(*c->sub));
	c->btb = xcalloc((size_t)c->n * c->n, sizeof(double));
	c->btz = xcalloc((size_t)c->n, sizeof(double));
	c->chol = xcalloc((size_t)c->n * c->n, sizeof(double));
	c->anc_start = xcalloc((size_t)c->n, sizeof(int));
	c->anc_len = xcalloc((size_t)c->n, sizeof(int));
	c->desc_start = xcalloc((size_t)c->n, sizeof(int));
	c->desc_len = xcalloc((size_t)c->n, sizeof(int));
	c->anc = xcalloc((size_t)c->n * c->n + 1, sizeof(int));
	c->desc = xcalloc((size_t)c->n * c->n + 1, sizeof(int));
	total = 0;
	for (int u = 1; u < c->n; u++) {
		int k = u - 1, J = c->dof_joint[k];

		c->anc_start[u] = total;
		c->anc[total++] = 0;
		for (int i = 0; i < c->chain_len[J]; i++)
			if (c->chain_dofs[c->chain_start[J] + i] < k)
				c->anc[total++] = 1 + c->chain_dofs[c->chain_start[J] + i];
		c->anc_len[u] = total - c->anc_start[u];
	}
	total = 0;
	for (int u = 0; u < c->n; u++) {
		c->desc_start[u] = total;
		for (int v = u + 1; v < c->n; v++)
			for (int i = 0; i < c->anc_len[v]; i++)
				if (c->anc[c->anc_start[v] + i] == u) {
					c->desc[total++] = v;
					break;
				}
		c->desc_len[u] = total - c->desc_start[u];
	}
	*out = c;
	return 0;
}

void trk_chain_destroy(struct trk_chain *c)
{
	if (!c)
		return;
	free(c->chain_start);
	free(c->chain_len);
	free(c->chain_dofs);
	free(c->dof_joint);
	free(c->sub_start);
	free(c->sub_len);
	free(c->sub_joints);
	free(c->world);
	free(c->twist);
	free(c->coef);
	free(c->mom);
	free(c->sub);
	free(c->btb);
	free(c->btz);
	free(c->chol);
	free(c->anc_start);
	free(c->anc_len);
	free(c->anc);
	free(c->desc_start);
	free(c->desc_len);
	free(c->desc);
	free(c);
}

int trk_chain_n_unknowns(const struct trk_chain *c)
{
	return c->n;
}

const struct mo_xform *trk_chain_world(const struct trk_chain *c)
{
	return c->world;
}

static void __attribute__((noinline)) begin_persp(struct trk_chain *c, const struct trk_camera *cam)
{
	memset(c->coef_scale, 0, sizeof(c->coef_scale));
	/* Perspective: the origin is the root's camera point P0 (world units), the pixel
	 * vector a = (g, d x g) with d = P - P0, and c_k = (v + w x P0, w) in the camera
	 * frame; the scale column stays zero (depth is the root's translation). */
	mo_mat_vec(cam->r, c->world[0].t, c->ref);
	for (int i = 0; i < 3; i++)
		c->ref[i] += cam->t[i];
	for (int k = 0; k < c->n_dofs; k++) {
		double rv[3], rw[3], vc[3], *out = c->coef[k];
		const double *q0 = c->ref, *t = cam->t;

		mo_mat_vec(cam->r, c->twist[k], rv);
		mo_mat_vec(cam->r, c->twist[k] + 3, rw);
		/* v_cam = R v + t x R w (the twist moved by the camera transform). */
		vc[0] = rv[0] + t[1] * rw[2] - t[2] * rw[1];
		vc[1] = rv[1] + t[2] * rw[0] - t[0] * rw[2];
		vc[2] = rv[2] + t[0] * rw[1] - t[1] * rw[0];
		out[0] = vc[0] + rw[1] * q0[2] - rw[2] * q0[1];
		out[1] = vc[1] + rw[2] * q0[0] - rw[0] * q0[2];
		out[2] = vc[2] + rw[0] * q0[1] - rw[1] * q0[0];
		out[3] = rw[0];
		out[4] = rw[1];
		out[5] = rw[2];
	}
}

void trk_chain_begin(struct trk_chain *c, const struct trk_camera *cam, const double *values)
{
	c->cam = *cam;
	memset(c->btb, 0, (size_t)c->n * c->n * sizeof(double));
	memset(c->btz, 0, (size_t)c->n * sizeof(double));
	memset(c->mom, 0, (size_t)c->n_joints * MOM_STRIDE * sizeof(double));
	c->pending = 0;
	trk_body_twists(c->body, values, c->world, c->twist);
	/* The features are taken about the root joint's image position and depth rather than
	 * about the camera (whose depth offset is the camera distance, far larger than the body):
	 * c_a^T M c_b then sums terms of the body's size, not of the camera distance, and keeps
	 * the entries of barely seen DOFs to their own precision. With q = q0 + d,
	 * w x q + v = w x d + (v + w x q0), and ix x + iy y = ix dx + iy dy + ix x0 + iy y0. */
	if (cam->focal > 0) {
		/* Out of line, so that the scaled orthographic path compiles (and rounds) as before. */
		begin_persp(c, cam);
		return;
	}
	trk_camera_project(cam, c->world[0].t, c->ref, &c->ref[2]);
	c->ref[0] -= cam->cx;
	c->ref[1] -= cam->cy;
	memset(c->coef_scale, 0, sizeof(c->coef_scale));
	c->coef_scale[0] = 1;
	c->coef_scale[1] = c->ref[0];
	c->coef_scale[2] = c->ref[1];
	for (int k = 0; k < c->n_dofs; k++) {
		const double *v = c->twist[k], *w = c->twist[k] + 3;
		double rv[3], rw[3], *out = c->coef[k];
		const double *q0 = c->ref;

		/* Ad of the camera transform, then v to image units; laid out as c_k (see the top):
		 * (0, v_x, v_y, w_x, w_y, w_z) with v moved to the origin q0. v_z moves no pixel
		 * under this camera. */
		mo_mat_vec(cam->r, v, rv);
		mo_mat_vec(cam->r, w, rw);
		out[0] = 0;
		out[1] = cam->scale * (rv[0] + cam->t[1] * rw[2] - cam->t[2] * rw[1]) + rw[1] * q0[2] - rw[2] * q0[1];
		out[2] = cam->scale * (rv[1] + cam->t[2] * rw[0] - cam->t[0] * rw[2]) + rw[2] * q0[0] - rw[0] * q0[2];
		out[3] = rw[0];
		out[4] = rw[1];
		out[5] = rw[2];
	}
}

/* Four doubles (GCC/clang vector extension): one AVX2 register, two SSE2 ones. */
typedef double v4d __attribute__((vector_size(32)));

/* trk_chain_add under perspective: a = (g, d x g), g = (fl / Z) (ix, iy, -(ix X + iy Y) / Z),
 * d = P - P0. */
static TRK_HOT void TRK_NOINLINE add_persp(struct trk_chain *c, int joint, const double img[2],
							double depth, double ix, double iy, double it, double w)
{
	double fl = c->cam.focal, Z = depth, X = (img[0] - c->cam.cx) * Z / fl;
	double Y = (img[1] - c->cam.cy) * Z / fl, s = fl / Z;
	double g[3] = { s * ix, s * iy, -s * (ix * X + iy * Y) / Z };
	double d[3] = { X - c->ref[0], Y - c->ref[1], Z - c->ref[2] };
	const double f[6] = { g[0], g[1], g[2], d[1] * g[2] - d[2] * g[1], d[2] * g[0] - d[0] * g[2],
			      d[0] * g[1] - d[1] * g[0] };
	const v4d g0 = { f[0], f[1], f[2], f[3] }, g1 = { f[4], f[5], it, 0 };
	v4d *m = (v4d *)(c->mom + (size_t)joint * MOM_STRIDE);

#pragma GCC unroll 6
	for (int a = 0; a < 6; a++) {
		double wa = w * f[a];
		v4d wv = { wa, wa, wa, wa };

		m[2 * a] += wv * g0;
		m[2 * a + 1] += wv * g1;
	}
	c->pending = 1;
}

/* trk_chain_add, scaled orthographic: its own function, compiled (and rounded: the build
 * reassociates sums) exactly as before the perspective camera; a rounding change moves a
 * chaotic track by pixels. */
static TRK_HOT void TRK_NOINLINE add_ortho(struct trk_chain *c, int joint, const double img[2],
							double depth, double ix, double iy, double it, double w)
{
	double x = img[0] - c->cam.cx - c->ref[0], y = img[1] - c->cam.cy - c->ref[1], z = depth - c->ref[2];
	/* The features eq 2.24's and eq 2.26's entries are combinations of (about c->ref). */
	const double f[6] = { ix * x + iy * y, ix, iy, -iy * z, ix * z, iy * x - ix * y };
	const v4d g0 = { f[0], f[1], f[2], f[3] }, g1 = { f[4], f[5], it, 0 };
	v4d *m = (v4d *)(c->mom + (size_t)joint * MOM_STRIDE); /* 64-byte aligned rows of 8 */

#pragma GCC unroll 6
	for (int a = 0; a < 6; a++) {
		double wa = w * f[a];
		v4d wv = { wa, wa, wa, wa };

		m[2 * a] += wv * g0;
		m[2 * a + 1] += wv * g1;
	}
	c->pending = 1;
}

TRK_HOT void trk_chain_add(struct trk_chain *c, int joint, const double img[2], double depth, double ix,
			   double iy, double it, double w)
{
	if (c->cam.focal > 0)
		add_persp(c, joint, img, depth, ix, iy, it, w);
	else
		add_ortho(c, joint, img, depth, ix, iy, it, w);
}

/* Adds the moments gathered since the last fold to B^T B and B^T z, and clears them (scaled
 * orthographic; its own function so that its arithmetic compiles exactly as before). */
/* Subtree sums of the per-joint moments: c->sub[J] gets M (6 x 6) in 0..35, b in 36..41,
 * and the trace in 42 (0: no pixel, or only pixels of weight 0, which add nothing), summed
 * over J's subtree, the pixels a DOF of J sees. Both cameras' folds start here. */
static void subtree_sums(struct trk_chain *c)
{
	for (int J = 0; J < c->n_joints; J++) {
		double *s = c->sub[J];

		if (!c->sub_len[J])
			continue;
		memset(s, 0, sizeof(c->sub[J]));
		for (int i = 0; i < c->sub_len[J]; i++) {
			const double *m = c->mom + (size_t)c->sub_joints[c->sub_start[J] + i] * MOM_STRIDE;

			for (int a = 0; a < 6; a++) {
				for (int b = 0; b < 6; b++)
					s[6 * a + b] += m[MOM_ROW * a + b];
				s[36 + a] += m[MOM_ROW * a + 6];
			}
		}
		s[42] = s[0] + s[7] + s[14] + s[21] + s[28] + s[35];
	}
}

static void fold_ortho(struct trk_chain *c)
{
	int n = c->n, nj = c->n_joints;
	double *btb = c->btb, tot[3][4] = { { 0 } }; /* all pixels: M's first 3 x 3, and b */
	const double *cs = c->coef_scale;

	if (!c->pending)
		return;
	for (int j = 0; j < nj; j++)
		for (int a = 0; a < 3; a++)
			for (int b = 0; b < 4; b++)
				tot[a][b] += c->mom[(size_t)j * MOM_STRIDE + MOM_ROW * a + (b < 3 ? b : 6)];
	subtree_sums(c);
	/* The scale column: c_s = (1, x0, y0, 0, 0, 0). */
	for (int a = 0; a < 3; a++) {
		c->btz[0] += cs[a] * tot[a][3];
		for (int b = 0; b < 3; b++)
			btb[0] += cs[a] * tot[a][b] * cs[b];
	}
	for (int kb = 0; kb < c->n_dofs; kb++) {
		int J = c->dof_joint[kb];
		const double *s = c->sub[J], *cb = c->coef[kb];
		const int *dofs = c->chain_dofs + c->chain_start[J];
		double mc[6], zb = 0;

		if (!(s[42] > 0))
			continue;
		/* mc = M_sub c_b; c_a^T mc is the (a, b) entry. */
		for (int a = 0; a < 6; a++) {
			double v = 0;

			for (int b = 1; b < 6; b++)
				v += s[6 * a + b] * cb[b];
			mc[a] = v;
			zb += s[36 + a] * cb[a];
		}
		c->btz[1 + kb] += zb;
		btb[1 + kb] += mc[0] + cs[1] * mc[1] + cs[2] * mc[2];
		for (int i = 0; i < c->chain_len[J]; i++) {
			int ka = dofs[i], lo, hi;
			const double *ca = c->coef[ka];
			double v = 0;

			/* Pairs within one joint once; DOFs of ancestors see b's subtree only. */
			if (c->dof_joint[ka] == J && ka > kb)
				continue;
			for (int a = 1; a < 6; a++)
				v += ca[a] * mc[a];
			lo = ka < kb ? ka : kb;
			hi = ka < kb ? kb : ka;
			btb[(size_t)(1 + lo) * n + 1 + hi] += v;
		}
	}
	memset(c->mom, 0, (size_t)nj * MOM_STRIDE * sizeof(double));
	c->pending = 0;
}

/* The same under perspective: c_k uses all six entries and there is no scale column. */
static void fold_persp(struct trk_chain *c)
{
	int n = c->n, nj = c->n_joints;
	double *btb = c->btb;

	if (!c->pending)
		return;
	subtree_sums(c);
	for (int kb = 0; kb < c->n_dofs; kb++) {
		int J = c->dof_joint[kb];
		const double *s = c->sub[J], *cb = c->coef[kb];
		const int *dofs = c->chain_dofs + c->chain_start[J];
		double mc[6], zb = 0;

		if (!(s[42] > 0))
			continue;
		/* mc = M_sub c_b; c_a^T mc is the (a, b) entry. */
		for (int a = 0; a < 6; a++) {
			double v = 0;

			for (int b = 0; b < 6; b++)
				v += s[6 * a + b] * cb[b];
			mc[a] = v;
			zb += s[36 + a] * cb[a];
		}
		c->btz[1 + kb] += zb;
		for (int i = 0; i < c->chain_len[J]; i++) {
			int ka = dofs[i], lo, hi;
			const double *ca = c->coef[ka];
			double v = 0;

			/* Pairs within one joint once; DOFs of ancestors see b's subtree only. */
			if (c->dof_joint[ka] == J && ka > kb)
				continue;
			for (int a = 0; a < 6; a++)
				v += ca[a] * mc[a];
			lo = ka < kb ? ka : kb;
			hi = ka < kb ? kb : ka;
			btb[(size_t)(1 + lo) * n + 1 + hi] += v;
		}
	}
	memset(c->mom, 0, (size_t)nj * MOM_STRIDE * sizeof(double));
	c->pending = 0;
}

static void fold(struct trk_chain *c)
{
	if (c->cam.focal > 0)
		fold_persp(c);
	else
		fold_ortho(c);
}

void trk_chain_prior(struct trk_chain *c, double weight, double scale_weight, const double *offset)
{
	double sum = 0;
	int used = 0;

	fold(c);
	for (int k = 1; k < c->n; k++)
		if (c->btb[(size_t)k * c->n + k] > 0) {
			sum += c->btb[(size_t)k * c->n + k];
			used++;
		}
	if (!used)
		return;
	for (int k = 0; k < c->n; k++) {
		double w = (k ? weight : scale_weight) * sum / used;
		double o = offset ? offset[k] : 0;

		if (!(w > 0))
			continue;
		if (k && trk_body_dof_rotation(c->body, k - 1))
			o *= M_PI / 180;
		c->btb[(size_t)k * c->n + k] += w;
		c->btz[k] -= w * o;
	}
}

void trk_chain_prior_dofs(struct trk_chain *c, const double *weight, const double *offset)
{
	double sum = 0;
	int used = 0;

	fold(c);
	for (int k = 1; k < c->n; k++)
		if (c->btb[(size_t)k * c->n + k] > 0) {
			sum += c->btb[(size_t)k * c->n + k];
			used++;
		}
	if (!used)
		return;
	for (int k = 0; k < c->n; k++) {
		double w = weight[k] * sum / used, o = offset ? offset[k] : 0;

		if (!(w > 0))
			continue;
		if (k && trk_body_dof_rotation(c->body, k - 1))
			o *= M_PI / 180;
		c->btb[(size_t)k * c->n + k] += w;
		c->btz[k] -= w * o;
	}
}

int trk_chain_solve(struct trk_chain *c, double damping, double *phi)
{
	int n = c->n;
	double *u = c->chol, *btb = c->btb, maxd = 0;

	fold(c);
	for (int i = 0; i < n; i++)
		maxd = fmax(maxd, btb[(size_t)i * n + i]);
	if (!(maxd > 0))
		return -EDOM;
	/* A = U U^T with U upper triangular: the Cholesky factor of A in reverse order,
	 * descendants before ancestors. In that order the kinematic tree causes no fill: the
	 * unknowns that couple with u are its ancestors and descendants, and any two ancestors
	 * of u couple with each other. So U_ju is non-zero only for j an ancestor of u, and the
	 * sums run over u's descendants only: about (chain length) x (subtree size) products per
	 * unknown instead of n^2 / 6 (97 unknowns: ~15 000 instead of ~150 000). A DOF no pixel
	 * sees (a row of zeros) gets a tiny positive diagonal and phi = 0. */
	for (int i = n - 1; i >= 0; i--) {
		const int *di = c->desc + c->desc_start[i], nd = c->desc_len[i];
		double v = btb[(size_t)i * n + i] * (1 + damping) + 1e-12 * maxd;

		for (int a = 0; a < nd; a++)
			v -= u[(size_t)i * n + di[a]] * u[(size_t)i * n + di[a]];
		if (!(v > 0))
			return -EDOM;
		u[(size_t)i * n + i] = sqrt(v);
		for (int b = 0; b < c->anc_len[i]; b++) {
			int j = c->anc[c->anc_start[i] + b];
			double w = btb[(size_t)j * n + i];

			for (int a = 0; a < nd; a++)
				w -= u[(size_t)j * n + di[a]] * u[(size_t)i * n + di[a]];
			u[(size_t)j * n + i] = w / u[(size_t)i * n + i];
		}
	}
	/* U y = B^T z (from the last unknown), then U^T phi = y (from the first). */
	for (int i = n - 1; i >= 0; i--) {
		const int *di = c->desc + c->desc_start[i];
		double v = c->btz[i];

		for (int a = 0; a < c->desc_len[i]; a++)
			v -= u[(size_t)i * n + di[a]] * phi[di[a]];
		phi[i] = v / u[(size_t)i * n + i];
	}
	for (int i = 0; i < n; i++) {
		const int *ai = c->anc + c->anc_start[i];
		double v = phi[i];

		for (int b = 0; b < c->anc_len[i]; b++)
			v -= u[(size_t)ai[b] * n + i] * phi[ai[b]];
		phi[i] = v / u[(size_t)i * n + i];
	}
	return 0;
}

void trk_chain_apply(const struct trk_chain *c, const double *phi, double *values,
		     struct trk_camera *cam)
{
	if (!(cam->focal > 0))
		cam->scale *= 1 + phi[0];
	for (int k = 0; k < c->n_dofs; k++)
		values[k] += phi[1 + k] * (trk_body_dof_rotation(c->body, k) ? 180 / M_PI : 1.0);
}

void trk_chain_normal(struct trk_chain *c, double *btb, double *btz)
{
	int n = c->n;

	fold(c);
	for (int i = 0; i < n; i++) {
		for (int j = i; j < n; j++)
			btb[(size_t)i * n + j] = btb[(size_t)j * n + i] = c->btb[(size_t)i * n + j];
		btz[i] = c->btz[i];
	}
}
