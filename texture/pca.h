/* SPDX-License-Identifier: MIT */
/* pca: the principal-components synthesis of thesis chapter 4, the baseline the
 * fragment method (texture.h) is judged against, on the same problem and selectors.
 *
 * Per band and per synthesized channel c, the data vectors x(t) = [matching channels,
 * c] (eq 4.7) give a covariance whose n_match largest eigenvectors are kept; their
 * truncation to the matching components and the sketch's matching band y(t) give the
 * coefficients, and the full eigenvectors give c (eq 4.2, 4.8). The bands are summed
 * (4.3). Textured channels get their bands texture_lo..texture_hi this way and keep
 * the sketch's others. */
#pragma once
#include "texture/texture.h"

/* TEX_PCA_SOLVE: the coefficients solve z~ a = y - mean in the least-squares sense,
 * regularized by the eigenvalues as probabilistic PCA does (prior a_k ~ N(0, l_k), the
 * dropped eigenvalue as noise), so the solve is exact when the dropped direction has no
 * variance (the channel is a linear function of the matching ones) and stays bounded
 * when the truncated vectors are nearly dependent. The thesis's a_i = z~_i^T y (eq 4.8,
 * TEX_PCA_PROJECT) is exact only when the truncated vectors happen to be orthonormal. */
enum tex_pca_coef { TEX_PCA_SOLVE, TEX_PCA_PROJECT };

struct tex_pca_options {
	enum tex_pca_coef coef;   /* default TEX_PCA_SOLVE */
	int window;               /* 0: global (4.3). K > 0: the sliding window of 4.4,
				   * PCA at frame t over the data frames t-K..t+K of the
				   * time-aligned data (sketch frame t = data frame t) */
};
void tex_pca_options_default(struct tex_pca_options *po);

/* Synthesizes one motion on the sketch's skeleton from the first data take of pb (the
 * others are pooled into the covariance). o supplies n_bands and texture_lo/hi; po may
 * be NULL for the defaults. Returns 0 and sets *out (free with mo_motion_destroy), or
 * -EINVAL (logged, naming the channel) when the problem cannot be used. */
int tex_pca_run(const struct tex_problem *pb, const struct tex_options *o,
		const struct tex_pca_options *po, struct mo_motion **out);

/* Symmetric eigen decomposition by cyclic Jacobi rotations (the matrices here are
 * (n_match + 1)^2, too small for LAPACK to pay). a (n x n, row-major) is destroyed;
 * eigenvalues descending in w, eigenvector k in column k of v. */
void tex_sym_eigen(double *a, int n, double *w, double *v);
