// SPDX-License-Identifier: MIT
// trk_cv: the one C++ file that talks to OpenCV; plain C entry points, every exception caught.
#include "tracker/trk_cv.h"

#include <cerrno>
#include <exception>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#define LOG_TAG "tracker"
extern "C" { // common/log.h has no C++ guard of its own
#include "common/log.h"
}

namespace {

// Wraps a frame's luma without copying; OpenCV only reads it.
cv::Mat luma_mat(const struct frame *f)
{
	return cv::Mat((int)f->height, (int)f->width, CV_8UC1, const_cast<uint8_t *>(f->luma), f->stride);
}

void phi_to_warp(const double phi[6], cv::Mat &warp)
{
	warp = (cv::Mat_<float>(2, 3) << 1 + phi[0], phi[1], phi[4], phi[2], 1 + phi[3], phi[5]);
}

void warp_to_phi(const cv::Mat &warp64, double phi[6])
{
	cv::Mat w;
	warp64.convertTo(w, CV_64F);
	phi[0] = w.at<double>(0, 0) - 1;
	phi[1] = w.at<double>(0, 1);
	phi[4] = w.at<double>(0, 2);
	phi[2] = w.at<double>(1, 0);
	phi[3] = w.at<double>(1, 1) - 1;
	phi[5] = w.at<double>(1, 2);
}

} // namespace

extern "C" const char *trk_cv_version(void)
{
	return CV_VERSION;
}

extern "C" void trk_cv_set_threads(int n)
{
	try {
		cv::setNumThreads(n);
	} catch (...) {
		log_warn("setNumThreads(%d) failed", n);
	}
}

extern "C" int trk_cv_ecc_affine(const struct frame *f0, const struct frame *f1, const uint8_t *mask,
				 size_t mask_stride, int max_iterations, double eps,
				 int gauss_filter_size, double phi[6])
{
	try {
		cv::Mat warp, m;
		phi_to_warp(phi, warp);
		if (mask)
			m = cv::Mat((int)f0->height, (int)f0->width, CV_8UC1, const_cast<uint8_t *>(mask),
				    mask_stride);
		cv::TermCriteria crit(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, max_iterations, eps);
		cv::findTransformECC(luma_mat(f0), luma_mat(f1), warp, cv::MOTION_AFFINE, crit, m,
				     gauss_filter_size);
		warp_to_phi(warp, phi);
		return 0;
	} catch (const std::exception &e) {
		log_warn("findTransformECC: %s", e.what());
		return -EIO;
	} catch (...) {
		log_warn("findTransformECC: unknown exception");
		return -EIO;
	}
}

extern "C" int trk_cv_lk_affine(const struct frame *f0, const struct frame *f1, int max_corners,
				int levels, double phi[6], unsigned *n_tracked)
{
	if (n_tracked)
		*n_tracked = 0;
	try {
		cv::Mat a = luma_mat(f0), b = luma_mat(f1);
		std::vector<cv::Point2f> p0, p1, g0, g1;
		std::vector<unsigned char> status;
		std::vector<float> err;

		cv::goodFeaturesToTrack(a, p0, max_corners, 0.01, 8);
		if (p0.size() < 3) {
			log_warn("LK: only %zu corners in frame t", p0.size());
			return -EIO;
		}
		cv::calcOpticalFlowPyrLK(a, b, p0, p1, status, err, cv::Size(21, 21), levels - 1);
		for (size_t i = 0; i < p0.size(); i++)
			if (status[i]) {
				g0.push_back(p0[i]);
				g1.push_back(p1[i]);
			}
		if (g0.size() < 3) {
			log_warn("LK: only %zu points tracked", g0.size());
			return -EIO;
		}
		cv::Mat warp = cv::estimateAffine2D(g0, g1);
		if (warp.empty()) {
			log_warn("estimateAffine2D found no model");
			return -EIO;
		}
		warp_to_phi(warp, phi);
		if (n_tracked)
			*n_tracked = (unsigned)g0.size();
		return 0;
	} catch (const std::exception &e) {
		log_warn("LK: %s", e.what());
		return -EIO;
	} catch (...) {
		log_warn("LK: unknown exception");
		return -EIO;
	}
}
