/* SPDX-License-Identifier: MIT */
/* trk_cv: OpenCV's affine alignment behind plain C functions, the reference bench/affine_bench beats.
 *
 * Built from trk_cv.cpp when OpenCV is found (tracker/module.mk, WITH_OPENCV=auto|yes|no),
 * otherwise from trk_cv_none.c, whose functions return -ENOTSUP. Only benchmarks use this:
 * the product never depends on OpenCV. phi is the parameter vector of trk_affine_track
 * (tracker.h), frame t being the template. Thread: any (no shared state). */
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "common/frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/* OpenCV's version ("4.6.0"), or NULL when built without it. */
const char *trk_cv_version(void);
/* cv::setNumThreads(n): 1 for a one-core comparison, 0 for OpenCV's own choice. */
void trk_cv_set_threads(int n);

/* cv::findTransformECC(f0, f1, warp, MOTION_AFFINE, criteria(COUNT+EPS, max_iterations, eps),
 * mask, gauss_filter_size) with warp starting at phi; phi gets the result.
 * Returns 0, -ENOTSUP (no OpenCV), or -EIO (OpenCV threw, e.g. it did not converge; logged). */
int trk_cv_ecc_affine(const struct frame *f0, const struct frame *f1, const uint8_t *mask,
		      size_t mask_stride, int max_iterations, double eps, int gauss_filter_size,
		      double phi[6]);

/* Sparse pyramidal Lucas-Kanade: up to max_corners cv::goodFeaturesToTrack corners of f0,
 * cv::calcOpticalFlowPyrLK (21x21 window, levels pyramid levels), then cv::estimateAffine2D
 * (RANSAC) on the points tracked. *n_tracked (may be NULL) gets the number of points used.
 * Returns 0, -ENOTSUP, or -EIO (too few points, or OpenCV threw; logged). */
int trk_cv_lk_affine(const struct frame *f0, const struct frame *f1, int max_corners, int levels,
		     double phi[6], unsigned *n_tracked);

#ifdef __cplusplus
}
#endif
