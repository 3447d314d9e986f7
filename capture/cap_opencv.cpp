/* SPDX-License-Identifier: MIT */
/* cap_opencv: the optional opencv:video.mp4 source, so phone videos (H.264, ...) can be
 * replayed through the pipeline; cv::VideoCapture behind the C ops table.
 *
 * Frames are decoded by OpenCV, converted to 8-bit gray (BT.601, as cv::cvtColor does)
 * into a buffer owned by the source and lent out until release. Timestamps are the
 * container's presentation times (CAP_PROP_POS_MSEC) on the monotonic clock of the
 * source's opening, so they are regular for a file whatever the decoding speed.
 * Every entry point catches exceptions and answers with a negative errno. */
#include "capture/cap_backend.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#define LOG_TAG "capture"
extern "C" {
#include "common/log.h" /* a C header without its own extern "C" */
}

namespace {

struct CvSource {
	struct cap_source base; /* first: the C side sees only this */
	cv::VideoCapture cap;
	cv::Mat decoded, gray;
	struct frame frame;
	uint64_t sequence = 0;
	int64_t opened_ns = 0;
	bool lent = false;
};

CvSource *from(struct cap_source *base)
{
	return reinterpret_cast<CvSource *>(base);
}

} // namespace

extern "C" const struct cap_backend_ops cap_opencv_ops;

static void cv_close(struct cap_source *base)
{
	if (!base)
		return;
	try {
		CvSource *s = from(base);
		if (s->lent)
			log_warn("opencv: closed with a frame still lent out");
		delete s;
	} catch (...) {
	}
}

static int cv_open(const struct cap_uri *uri, struct cap_source **out)
{
	CvSource *s = nullptr;

	try {
		/* OpenCV's own backends print pages of warnings for a missing file. */
		if (access(uri->path, R_OK) != 0) {
			int err = -errno;

			log_error("opencv:%s: %s", uri->path, strerror(-err));
			return err;
		}
		s = new CvSource();
		memset(&s->base, 0, sizeof(s->base));
		memset(&s->frame, 0, sizeof(s->frame));
		s->base.ops = &cap_opencv_ops;
		if (!s->cap.open(uri->path, cv::CAP_ANY) || !s->cap.isOpened()) {
			log_error("opencv:%s: cannot open (missing file, or no decoder for it)", uri->path);
			delete s;
			return -ENOENT;
		}
		double fps = s->cap.get(cv::CAP_PROP_FPS);
		if (!(fps > 0 && fps < 1000))
			fps = 30;
		s->base.fps_num = (unsigned)(fps * 1000 + 0.5);
		s->base.fps_den = 1000;
		s->base.live = false;
		s->opened_ns = cap_now_ns();
		snprintf(s->base.description, sizeof(s->base.description),
			 "opencv %s %dx%d %.3f fps (%s)", uri->path,
			 (int)s->cap.get(cv::CAP_PROP_FRAME_WIDTH),
			 (int)s->cap.get(cv::CAP_PROP_FRAME_HEIGHT), fps,
			 s->cap.getBackendName().c_str());
		*out = &s->base;
		return 0;
	} catch (const std::exception &e) {
		log_error("opencv:%s: %s", uri->path, e.what());
	} catch (...) {
		log_error("opencv:%s: unexpected exception", uri->path);
	}
	delete s;
	return -EIO;
}

static int cv_next(struct cap_source *base, int timeout_ms, const struct frame **out)
{
	(void)timeout_ms; /* a file is never late */
	try {
		CvSource *s = from(base);

		if (s->lent)
			return -EBUSY;
		if (!s->cap.read(s->decoded) || s->decoded.empty())
			return -ENODATA;
		if (s->decoded.channels() == 1)
			s->decoded.copyTo(s->gray);
		else if (s->decoded.channels() == 4)
			cv::cvtColor(s->decoded, s->gray, cv::COLOR_BGRA2GRAY);
		else
			cv::cvtColor(s->decoded, s->gray, cv::COLOR_BGR2GRAY);
		if (s->gray.depth() != CV_8U)
			s->gray.convertTo(s->gray, CV_8U);
		double ms = s->cap.get(cv::CAP_PROP_POS_MSEC);
		struct frame *f = &s->frame;
		f->luma = s->gray.data;
		f->width = (unsigned)s->gray.cols;
		f->height = (unsigned)s->gray.rows;
		f->stride = s->gray.step[0];
		f->timestamp_ns = s->opened_ns + (int64_t)(ms * 1e6);
		f->sequence = s->sequence++;
		f->dropped = 0;
		s->base.stats.frames++;
		s->lent = true;
		*out = f;
		return 0;
	} catch (const std::exception &e) {
		log_error("opencv: decoding: %s", e.what());
	} catch (...) {
		log_error("opencv: decoding: unexpected exception");
	}
	return -EIO;
}

static void cv_release(struct cap_source *base, const struct frame *frame)
{
	CvSource *s = from(base);

	if (frame == &s->frame)
		s->lent = false;
}

extern "C" const struct cap_backend_ops cap_opencv_ops = {
	"opencv", cv_open, cv_next, cv_release, cv_close, nullptr, nullptr, nullptr,
};
