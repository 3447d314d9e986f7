/* SPDX-License-Identifier: MIT */
/* PCA synthesis: the Jacobi eigen solver on a known matrix, and a synthesized channel
 * that is an exact linear function of the matching channels recovered on a new sketch. */
#include <errno.h>
#include <math.h>
#include <stdlib.h>

#include "tests/check.h"
#include "texture/pca.h"

static struct mo_motion *two_joints(size_t n)
{
	struct mo_motion *m = mo_motion_create();
	const uint8_t root_ch[6] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_XROT, MO_YROT };
	const uint8_t rot_ch[3] = { MO_ZROT, MO_XROT, MO_YROT };
	const double o0[3] = { 0, 0, 0 }, o1[3] = { 0, 1, 0 }, o2[3] = { 0, 1, 0 };
	mo_motion_add_joint(m, "root", -1, o0, root_ch, 6, false);
	mo_motion_add_joint(m, "arm", 0, o1, rot_ch, 3, false);
	mo_motion_add_joint(m, "arm_End", 1, o2, NULL, 0, true);
	m->frame_time = 1.0 / 30;
	mo_motion_set_frames(m, n);
	return m;
}

/* Deterministic noise in [-1, 1]. */
static double noise(unsigned *s)
{
	*s = *s * 1103515245u + 12345u;
	return ((*s >> 8) & 0xffff) / 32767.5 - 1;
}

static void check_eigen(void)
{
	/* A = Q diag(5, 2, -1) Q^T with Q a rotation: the eigenvalues are known. */
	double q[9], a[9], w[3], v[9];
	const double axis[3] = { 1, 2, 3 }, lam[3] = { 5, 2, -1 };
	mo_axis_angle_to_mat(axis, 0.7, q);
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			a[i * 3 + j] = 0;
			for (int k = 0; k < 3; k++)
				a[i * 3 + j] += q[i * 3 + k] * lam[k] * q[j * 3 + k];
		}
	double a0[9];
	for (int i = 0; i < 9; i++)
		a0[i] = a[i];
	tex_sym_eigen(a, 3, w, v);
	for (int k = 0; k < 3; k++) {
		/* 1e-10: Jacobi converges to rounding; the matrix entries are O(5). */
		CHECK_NEAR(w[k], lam[k], 1e-10);
		for (int i = 0; i < 3; i++) {
			double av = 0;
			for (int j = 0; j < 3; j++)
				av += a0[i * 3 + j] * v[j * 3 + k];
			CHECK_NEAR(av, w[k] * v[i * 3 + k], 1e-10);
		}
	}
}

/* Fills root Zrot (A) and Xrot (B) with independent walks-like curves and arm Xrot with
 * 2A - 0.5B + 3 when truth is set. */
static void fill(struct mo_motion *m, double f1, double f2, unsigned seed, bool truth)
{
	unsigned s = seed;
	for (size_t t = 0; t < m->n_frames; t++) {
		double *v = mo_frame(m, t);
		double a = 20 * sin(f1 * (double)t) + 3 * noise(&s);
		double b = 15 * cos(f2 * (double)t + 0.3) + 2 * noise(&s) + 5 * sin(0.013 * (double)t);
		v[3] = a;
		v[4] = b;
		v[7] = truth ? 2 * a - 0.5 * b + 3 : 0;
	}
}

int main(void)
{
	check_eigen();

	struct mo_motion *data = two_joints(300), *sketch = two_joints(180);
	fill(data, 0.21, 0.37, 7, true);
	fill(sketch, 0.17, 0.29, 99, false);
	const struct mo_motion *takes[1] = { data };
	int map[9];
	for (int c = 0; c < 9; c++)
		map[c] = c;
	const int *maps[1] = { map };
	const int match[2] = { 3, 4 };
	enum tex_role role[9] = { 0 };
	role[7] = TEX_SYNTHESIZED;
	struct tex_problem pb = { .sketch = sketch, .n_data = 1, .data = takes, .map = maps,
				  .match = match, .n_match = 2, .role = role };
	struct tex_options o;
	tex_options_default(&o);
	struct mo_motion *out = NULL;
	CHECK(tex_pca_run(&pb, &o, NULL, &out) == 0);
	CHECK(out->n_frames == sketch->n_frames);
	double worst = 0;
	for (size_t t = 0; t < out->n_frames; t++) {
		const double *sv = mo_frame(sketch, t), *ov = mo_frame(out, t);
		double want = 2 * sv[3] - 0.5 * sv[4] + 3;
		worst = fmax(worst, fabs(ov[7] - want));
		CHECK(ov[3] == sv[3] && ov[4] == sv[4] && ov[6] == sv[6]);   /* untouched */
	}
	/* 1e-6 degrees: the relation is exact, so only rounding in the covariance and the
	 * 3x3 eigen problem remains (values O(50)). */
	CHECK_NEAR(worst, 0, 1e-6);
	mo_motion_destroy(out);

	/* The thesis's projection a = z~^T y is not exact here (the truncated vectors are
	 * not orthonormal), so it must be measurably off: the solve is what makes it exact. */
	struct tex_pca_options po;
	tex_pca_options_default(&po);
	po.coef = TEX_PCA_PROJECT;
	CHECK(tex_pca_run(&pb, &o, &po, &out) == 0);
	double worst_p = 0;
	for (size_t t = 0; t < out->n_frames; t++) {
		const double *sv = mo_frame(sketch, t), *ov = mo_frame(out, t);
		worst_p = fmax(worst_p, fabs(mo_frame(out, t)[7] - (2 * sv[3] - 0.5 * sv[4] + 3)));
		(void)ov;
	}
	CHECK(worst_p > 0.1);
	mo_motion_destroy(out);

	/* Sliding window over the time-aligned data: the relation holds in every window. */
	po.coef = TEX_PCA_SOLVE;
	po.window = 20;
	CHECK(tex_pca_run(&pb, &o, &po, &out) == 0);
	worst = 0;
	for (size_t t = 0; t < out->n_frames; t++) {
		const double *sv = mo_frame(sketch, t);
		worst = fmax(worst, fabs(mo_frame(out, t)[7] - (2 * sv[3] - 0.5 * sv[4] + 3)));
	}
	CHECK_NEAR(worst, 0, 1e-5);   /* 1e-5: 41-sample covariances, still exact rank 2 */
	mo_motion_destroy(out);

	/* A channel the data does not pair is refused. */
	map[7] = -1;
	CHECK(tex_pca_run(&pb, &o, NULL, &out) == -EINVAL);

	mo_motion_destroy(data);
	mo_motion_destroy(sketch);
	return 0;
}
