/* SPDX-License-Identifier: MIT */
/* trk_cv_none: the OpenCV seam when the build found no OpenCV; every call says so with -ENOTSUP. */
#include "tracker/trk_cv.h"

#include <errno.h>

const char *trk_cv_version(void)
{
	return NULL;
}

void trk_cv_set_threads(int n)
{
	(void)n;
}

int trk_cv_ecc_affine(const struct frame *f0, const struct frame *f1, const uint8_t *mask,
		      size_t mask_stride, int max_iterations, double eps, int gauss_filter_size,
		      double phi[6])
{
	(void)f0, (void)f1, (void)mask, (void)mask_stride, (void)max_iterations, (void)eps;
	(void)gauss_filter_size, (void)phi;
	return -ENOTSUP;
}

int trk_cv_lk_affine(const struct frame *f0, const struct frame *f1, int max_corners, int levels,
		     double phi[6], unsigned *n_tracked)
{
	(void)f0, (void)f1, (void)max_corners, (void)levels, (void)phi;
	if (n_tracked)
		*n_tracked = 0;
	return -ENOTSUP;
}
