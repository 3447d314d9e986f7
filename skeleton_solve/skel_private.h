/* SPDX-License-Identifier: MIT */
/* skel_private: helpers the planar and the 3D image sides of skeleton_solve share. */
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "tracker/tracker.h"

/* Chamfer (3-4) distance of every pixel to the nearest pixel of another segment (the
 * background and the image border count): how far inside its own segment a pixel is. */
void skel_distance_map(const uint8_t *seg, unsigned w, unsigned h, float *d);

/* Solves the n x n system a x = b in place (Gaussian elimination, partial pivoting).
 * Returns 0 or -1 if singular. */
int skel_solve_small(double *a, double *b, int n);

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
