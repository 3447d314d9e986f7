/* SPDX-License-Identifier: MIT */
/* skel_private: helpers the planar and the 3D image sides of skeleton_solve share. */
#pragma once
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "common/frame.h"
#include "skeleton_solve/skeleton_solve.h"
#include "tracker/tracker.h"

/* Chamfer (3-4) distance of every pixel to the nearest pixel of another segment (the
 * background and the image border count): how far inside its own segment a pixel is. */
void skel_distance_map(const uint8_t *seg, unsigned w, unsigned h, float *d);
/* Zeroes d (a w x h distance map) inside every disc discs[k] = (x, y, radius), k < n (a
 * radius of 0 or NaN: none): around a joint the prior's labels are least sure (a bone 20 %
 * off moves the border between parent and child), so no segment takes pixels there. */
void skel_clear_discs(float *d, unsigned w, unsigned h, const double (*discs)[3], int n);

/* Solves the n x n system a x = b in place (Gaussian elimination, partial pivoting).
 * Returns 0 or -1 if singular. */
int skel_solve_small(double *a, double *b, int n);
/* Jacobi eigen-decomposition of a symmetric 3x3 matrix (skel_factor.c): a_in's eigenvalues
 * in lam, its eigenvectors as the columns of v (the ball centre and the chain's offsets). */
void skel_eigen3(const double a_in[9], double lam[3], double v[9]);

/* Gauss-Newton (Levenberg-Marquardt damped, Tukey-weighted with cut-off robust_k) refinement
 * of one hinge (skel_refine.c): the joint location q (image pixels at frame 0) and the angles
 * theta[1..n_frames) (theta[0] = 0) that make the segment's frame-0 pixels px (n_px points
 * of x, y, frame 0's raw luma there, px_stride floats apart), turned by theta_j about q and
 * then moved by the parent segment's motion parent[j] (frame 0 -> j, held fixed), match
 * frame j's raw luma, with a brightness offset per frame. q and theta hold the start (the
 * SVD solution) and get the result; cost[0], cost[1] the mean Tukey cost before and after.
 * Returns 0 or -EINVAL. */
int skel_refine_hinge(const struct frame *const *frames, int n_frames, const float *px, size_t n_px,
		      size_t px_stride, const struct skel_rigid2 *parent, double q[2], double *theta,
		      unsigned iterations, double robust_k, double cost[2]);

/* Bilinear sample of im at (x, y); 0 outside the outer pixel centres. */
static inline int skel_sample(const struct trk_image *im, double x, double y, double *v)
{
	if (!(x >= 0 && y >= 0 && x <= im->width - 1 && y <= im->height - 1))
		return 0;
	int x0 = (int)x, y0 = (int)y;
	if (x0 > (int)im->width - 2)
		x0 = (int)im->width - 2;
	if (y0 > (int)im->height - 2)
		y0 = (int)im->height - 2;
	double fx = x - x0, fy = y - y0;
	const float *r0 = im->data + (size_t)y0 * im->stride + x0, *r1 = r0 + im->stride;
	*v = (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
	return 1;
}

/* The image and trk_gradient's central differences at (x, y), bilinear: the differences of
 * bilinear samples one pixel apart are the bilinear samples of the differences (exactly,
 * away from the border, where the differences turn one-sided). Computed here at the
 * segments' pixels only, instead of gradient images of every level of every frame. */
static inline int skel_sample_grad(const struct trk_image *im, double x, double y, double *v, double *gx,
				       double *gy)
{
	double a = 0, b = 0;
	double xl = x - 1 >= 0 ? x - 1 : 0, xr = x + 1 <= im->width - 1 ? x + 1 : im->width - 1;
	double yu = y - 1 >= 0 ? y - 1 : 0, yd = y + 1 <= im->height - 1 ? y + 1 : im->height - 1;

	if (!skel_sample(im, x, y, v) || !(xr > xl) || !(yd > yu))
		return 0;
	skel_sample(im, xr, y, &a);
	skel_sample(im, xl, y, &b);
	*gx = (a - b) / (xr - xl);
	skel_sample(im, x, yd, &a);
	skel_sample(im, x, yu, &b);
	*gy = (a - b) / (yd - yu);
	return 1;
}

/* Four floats (GCC/Clang vector extension; SSE, so the same code in both target clones of
 * the per-pixel loops): the planar side's loops run four pixels a step in float. */
typedef float skel_v4f __attribute__((vector_size(16)));
typedef int32_t skel_v4i __attribute__((vector_size(16)));

static inline skel_v4f skel_ld4(const float *p)
{
	skel_v4f v;
	memcpy(&v, p, sizeof(v));
	return v;
}

/* Bilinear samples of im at four points, as skel_sample (float): *in gets -1 in the lanes
 * inside the outer pixel centres, 0 (and value 0) outside. */
static inline skel_v4f skel_sample4(const struct trk_image *im, skel_v4f wx, skel_v4f wy, skel_v4i *in)
{
	const skel_v4f zero = { 0, 0, 0, 0 }, one = zero + 1;
	const skel_v4f wmax = zero + (float)(im->width - 1), hmax = zero + (float)(im->height - 1);
	const skel_v4i izero = { 0, 0, 0, 0 };
	const skel_v4i xm = izero + ((int32_t)im->width - 2), ym = izero + ((int32_t)im->height - 2);
	const int32_t stride = (int32_t)im->stride;
	skel_v4i ok = (wx >= zero) & (wy >= zero) & (wx <= wmax) & (wy <= hmax);

	wx = (skel_v4f)((skel_v4i)wx & ok);
	wy = (skel_v4f)((skel_v4i)wy & ok);
	skel_v4i x0 = __builtin_convertvector(wx, skel_v4i), y0 = __builtin_convertvector(wy, skel_v4i);
	skel_v4i mx = x0 > xm, my = y0 > ym;
	x0 = (x0 & ~mx) | (xm & mx);
	y0 = (y0 & ~my) | (ym & my);
	skel_v4f fx = wx - __builtin_convertvector(x0, skel_v4f);
	skel_v4f fy = wy - __builtin_convertvector(y0, skel_v4f);
	skel_v4i idx = y0 * stride + x0;
	skel_v4f a00, a01, a10, a11;
	for (int k = 0; k < 4; k++) {
		const float *r0 = im->data + idx[k];
		a00[k] = r0[0];
		a01[k] = r0[1];
		a10[k] = r0[stride];
		a11[k] = r0[stride + 1];
	}
	*in = ok;
	return (skel_v4f)((skel_v4i)((one - fy) * ((one - fx) * a00 + fx * a01) + fy * ((one - fx) * a10 + fx * a11)) & ok);
}

/* The value and trk_gradient's central differences at (x, y) as skel_sample_grad gives them
 * (in float), for points at least one pixel inside the border, where no sample is clamped:
 * the five bilinear samples from one 4x4 patch. Returns 0 (nothing set) elsewhere. */
static inline int skel_sample_grad_inner(const struct trk_image *im, double x, double y, float *v, float *gx,
					 float *gy)
{
	if (!(x >= 1 && y >= 1 && x < (double)im->width - 3 && y < (double)im->height - 3))
		return 0;
	int x0 = (int)x, y0 = (int)y;
	float fx = (float)(x - x0), fy = (float)(y - y0), ex = 1 - fx, ey = 1 - fy;
	size_t st = im->stride;
	const float *r = im->data + (size_t)(y0 - 1) * st + (size_t)(x0 - 1);
	float row[4][3]; /* rows y0-1..y0+2 blended across x at columns x0-1, x0, x0+1 */
	for (int q = 0; q < 4; q++)
		for (int e = 0; e < 3; e++)
			row[q][e] = ex * r[(size_t)q * st + (size_t)e] + fx * r[(size_t)q * st + (size_t)e + 1];
	*v = ey * row[1][1] + fy * row[2][1];
	*gx = 0.5f * ((ey * row[1][2] + fy * row[2][2]) - (ey * row[1][0] + fy * row[2][0]));
	*gy = 0.5f * ((ey * row[2][1] + fy * row[3][1]) - (ey * row[0][1] + fy * row[1][1]));
	return 1;
}
