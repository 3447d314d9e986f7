/* SPDX-License-Identifier: MIT */
/* trk_chain: the per-pixel rows of eq 2.23-2.26 and their normal equations, for a whole body.
 *
 * At the linearization point every DOF's twist is moved into the camera frame and scaled to
 * image units (v times the camera scale), so a pixel at image offset (x, y) from the camera
 * axis and depth z moves by P (w x q + v) per unit of that DOF (eq 2.18, 2.22), q = (x, y, z).
 * A pixel's row has non-zeros only for the scale and the DOFs on its segment's chain, kept
 * per joint as a list, so adding a pixel costs (chain length)^2, not (all DOFs)^2. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/rot.h"

struct trk_chain {
	const struct trk_body *body;
	int n_dofs, n;          /* n = 1 + n_dofs unknowns */
	int *chain_start, *chain_len, *chain_dofs; /* per joint: the DOFs that move it */
	struct trk_camera cam;
	struct mo_xform *world;
	double (*twist)[6];     /* world frame, from trk_body_twists */
	double (*cam_twist)[6]; /* camera frame, image units */
	double *btb, *btz;      /* n x n (upper triangle used), n */
	double *row, *chol;     /* scratch: one row (chain length + 1), n x n */
	int *idx;               /* scratch: the row's unknown indices */
};

void trk_camera_project(const struct trk_camera *cam, const double x[3], double img[2], double *depth)
{
	double q[3];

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
	int nj = trk_body_n_joints(body), total = 0;

	c->body = body;
	c->n_dofs = trk_body_n_dofs(body);
	c->n = 1 + c->n_dofs;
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
	c->world = xcalloc((size_t)nj, sizeof(*c->world));
	c->twist = xcalloc((size_t)c->n_dofs + 1, sizeof(*c->twist));
	c->cam_twist = xcalloc((size_t)c->n_dofs + 1, sizeof(*c->cam_twist));
	c->btb = xcalloc((size_t)c->n * c->n, sizeof(double));
	c->btz = xcalloc((size_t)c->n, sizeof(double));
	c->chol = xcalloc((size_t)c->n * c->n, sizeof(double));
	c->row = xcalloc((size_t)c->n, sizeof(double));
	c->idx = xcalloc((size_t)c->n, sizeof(int));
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
	free(c->world);
	free(c->twist);
	free(c->cam_twist);
	free(c->btb);
	free(c->btz);
	free(c->chol);
	free(c->row);
	free(c->idx);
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

void trk_chain_begin(struct trk_chain *c, const struct trk_camera *cam, const double *values)
{
	c->cam = *cam;
	memset(c->btb, 0, (size_t)c->n * c->n * sizeof(double));
	memset(c->btz, 0, (size_t)c->n * sizeof(double));
	trk_body_twists(c->body, values, c->world, c->twist);
	for (int k = 0; k < c->n_dofs; k++) {
		const double *v = c->twist[k], *w = c->twist[k] + 3;
		double rv[3], rw[3], *out = c->cam_twist[k];

		/* Ad of the camera transform, then v to image units. */
		mo_mat_vec(cam->r, v, rv);
		mo_mat_vec(cam->r, w, rw);
		out[0] = cam->scale * (rv[0] + cam->t[1] * rw[2] - cam->t[2] * rw[1]);
		out[1] = cam->scale * (rv[1] + cam->t[2] * rw[0] - cam->t[0] * rw[2]);
		out[2] = cam->scale * (rv[2] + cam->t[0] * rw[1] - cam->t[1] * rw[0]);
		out[3] = rw[0];
		out[4] = rw[1];
		out[5] = rw[2];
	}
}

void trk_chain_add(struct trk_chain *c, int joint, const double img[2], double depth, double ix,
		   double iy, double it, double w)
{
	double x = img[0] - c->cam.cx, y = img[1] - c->cam.cy, z = depth;
	const int *dofs = c->chain_dofs + c->chain_start[joint];
	int len = c->chain_len[joint], m = 0;

	/* eq 2.24's scale column, then eq 2.26 for each DOF on the chain. */
	c->idx[m] = 0;
	c->row[m++] = ix * x + iy * y;
	for (int i = 0; i < len; i++) {
		const double *t = c->cam_twist[dofs[i]];

		c->idx[m] = 1 + dofs[i];
		c->row[m++] = ix * (t[4] * z - t[5] * y + t[0]) + iy * (t[5] * x - t[3] * z + t[1]);
	}
	for (int a = 0; a < m; a++) {
		double wa = w * c->row[a];
		double *line = c->btb + (size_t)c->idx[a] * c->n;

		c->btz[c->idx[a]] += wa * it;
		for (int b = a; b < m; b++)
			line[c->idx[b]] += wa * c->row[b];
	}
}

void trk_chain_prior(struct trk_chain *c, double weight, double scale_weight, const double *offset)
{
	double sum = 0;
	int used = 0;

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

int trk_chain_solve(struct trk_chain *c, double damping, double *phi)
{
	int n = c->n;
	double *l = c->chol, maxd = 0;

	/* Full symmetric matrix from the upper triangle (chain order keeps idx ascending). */
	for (int i = 0; i < n; i++)
		maxd = fmax(maxd, c->btb[(size_t)i * n + i]);
	if (!(maxd > 0))
		return -EDOM;
	for (int i = 0; i < n; i++)
		for (int j = 0; j <= i; j++) {
			double v = c->btb[(size_t)j * n + i];

			if (i == j)
				/* A DOF no pixel sees gets a tiny positive diagonal: phi = 0 for it. */
				v = v * (1 + damping) + 1e-12 * maxd;
			for (int k = 0; k < j; k++)
				v -= l[(size_t)i * n + k] * l[(size_t)j * n + k];
			if (i == j) {
				if (!(v > 0))
					return -EDOM;
				l[(size_t)i * n + i] = sqrt(v);
			} else {
				l[(size_t)i * n + j] = v / l[(size_t)j * n + j];
			}
		}
	for (int i = 0; i < n; i++) {
		double v = c->btz[i];

		for (int k = 0; k < i; k++)
			v -= l[(size_t)i * n + k] * phi[k];
		phi[i] = v / l[(size_t)i * n + i];
	}
	for (int i = n - 1; i >= 0; i--) {
		double v = phi[i];

		for (int k = i + 1; k < n; k++)
			v -= l[(size_t)k * n + i] * phi[k];
		phi[i] = v / l[(size_t)i * n + i];
	}
	return 0;
}

void trk_chain_apply(const struct trk_chain *c, const double *phi, double *values,
		     struct trk_camera *cam)
{
	cam->scale *= 1 + phi[0];
	for (int k = 0; k < c->n_dofs; k++)
		values[k] += phi[1 + k] * (trk_body_dof_rotation(c->body, k) ? 180 / M_PI : 1.0);
}
