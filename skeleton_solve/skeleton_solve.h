/* SPDX-License-Identifier: MIT */
/* skeleton_solve: joint axes and locations of the filmed body by multi-frame factorization
 * of its joints' twists (thesis 2.3, eq 2.27-2.40).
 *
 * Per frame pair j a joint k that rotates by theta_j about a fixed axis omega through a fixed
 * point q moves its segment (relative to its parent) by the twist theta_j (omega, v) with
 * v = -omega x q (eq 2.11-2.12). Stacking the t columns theta_j (omega; v) gives the matrix A
 * of eq 2.39, rank 1 for a revolute joint: its SVD gives omega and v up to one constant, which
 * |omega| = 1 fixes (eq 2.40), and the angles theta_j. Only v1, v2 are seen under scaled
 * orthographic projection (eq 2.27), so A has the 5 rows (omega; v1; v2), or 3 rows
 * (omega_z; v1; v2) for motion in the image plane (the thesis's planar experiment).
 *
 * Two layers: skel_factor_hinge works on A itself (any frame the caller chose); the planar
 * image side (skel_planar_*) builds A for every joint from frames and a prior pose. */
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "motion/motion.h"
#include "tracker/tracker.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the factorization (eq 2.39-2.40) ------------------------------------------------- */

enum skel_status {
	SKEL_SOLVED = 0,
	SKEL_TOO_FEW_FRAMES,  /* t < 2: one column is always "rank 1", nothing checks the fit */
	SKEL_NO_MOTION,       /* the joint never turned more than min_rotation_rad */
	SKEL_NOT_REVOLUTE,    /* the first singular vector has no rotation part: a translation */
	SKEL_BAD_INPUT,       /* NaN or infinite entries */
};
const char *skel_status_name(enum skel_status status);

struct skel_hinge {
	enum skel_status status;
	double omega[3];      /* unit axis; sign: along the prior axis if given, else +z (planar) */
	double v[2];          /* v1, v2 of -omega x q (the observed part) */
	double q[3];          /* joint location: the least-squares solution of v = -omega x q
			       * nearest q_prior (v fixes only the components across omega and,
			       * under orthography, across the viewing axis) */
	int q_free;           /* directions of q taken from the prior: 1 (along omega) normally,
			       * 2 when omega lies in the image plane (depth then hides one more) */
	double along;         /* (q - q_prior) . omega: 0, the component the hinge cannot fix */
	double sigma[2];      /* the two largest singular values of A */
	double confidence;    /* 1 - sigma[1] / sigma[0]: 1 for an exact rank-1 A */
	double max_rotation_rad; /* largest |theta_j| */
};

struct skel_factor_config {
	double min_rotation_rad; /* below this largest |theta_j| the joint counts as not moving,
				  * 0: 0.5 degree (the angle noise of a tracked frame pair) */
	const double *axis_prior; /* NULL or a direction the axis should point along (sign) */
};

/* Factors A (rows x t, row-major: a[r * t + j]; rows = 5 for (omega; v1; v2) or 3 for
 * (omega_z; v1; v2)) into the hinge (omega, q) and the angles theta[0..t) (may be NULL).
 * q_prior (3 values, NULL = origin) fills the components of q the motion cannot fix.
 * Returns 0 (out->status SKEL_SOLVED), -EDOM (out->status says why the joint cannot be
 * solved; out->q = q_prior, omega = the prior axis or z, theta = 0) or -EINVAL (bad rows/t,
 * NULL a or out). Does not allocate for t <= 256. */
int skel_factor_hinge(const double *a, int rows, int t, const double *q_prior,
		      const struct skel_factor_config *cfg, struct skel_hinge *out, double *theta);

/* ---- planar rigid motions (SE(2)) ----------------------------------------------------- */

/* A rigid map of the image plane, x' = R(angle) x + d (pixels; image y down, so a positive
 * angle turns +x towards +y). */
struct skel_rigid2 {
	double angle, d[2];
};
void skel_rigid2_apply(const struct skel_rigid2 *m, const double x[2], double out[2]);
/* out = a o b (b first). out may alias a or b. */
void skel_rigid2_compose(const struct skel_rigid2 *a, const struct skel_rigid2 *b, struct skel_rigid2 *out);
void skel_rigid2_invert(const struct skel_rigid2 *m, struct skel_rigid2 *out);
/* The twist of m seen from origin o (the exponential coordinates of SE(2)): col[0] = theta,
 * col[1..2] = theta v with v = -omega x (q - o) for a rotation about q: the column of A of
 * eq 2.39 in the planar case, exact for any angle (no first-order approximation). */
void skel_rigid2_log(const struct skel_rigid2 *m, const double o[2], double col[3]);

#ifdef __cplusplus
}
#endif
