/* SPDX-License-Identifier: MIT */
/* cap_v4l2: the "v4l2:" source: mmap streaming from a V4L2 capture device.
 *
 * Design: open -> QUERYCAP (capture + streaming) -> enumerate formats x sizes x intervals ->
 * pick the best match for what was asked -> S_FMT / S_PARM (accepting what the driver adjusts)
 * -> REQBUFS (a few buffers: latency, not throughput) -> QUERYBUF + mmap -> QBUF all ->
 * STREAMON. cap_next polls, DQBUFs, and turns the buffer into a luma frame: planar formats
 * are lent straight out of the mmap'ed buffer (requeued on release), packed and MJPEG frames
 * are converted into our own plane and the buffer is requeued at once. Every path requeues.
 *
 * When the device vanishes (ENODEV; or EIO / POLLERR that QUERYCAP confirms) the source
 * reports it once, tears the stream down, and then looks for the same camera (same bus_info
 * and card, at its old path or any /dev/videoN) every reconnect_ms while the caller keeps
 * calling cap_next; the first frame after it returns carries FRAME_GAP. Thread: one caller. */
#include "capture/cap_v4l2.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#define LOG_TAG "capture"
#include "capture/cap_backend.h"
#include "common/log.h"
#include "common/xalloc.h"

#define MAX_BUFFERS 8

struct mapped_buffer {
	void *data;
	size_t length;
};

struct v4l2_source {
	struct cap_source base;
	char path[256];         /* where the camera is now */
	struct cap_config cfg;
	char controls[512];
	int fd;
	bool streaming;
	char card[32], bus[32]; /* identity, to find the camera again after an unplug */
	/* what was negotiated */
	uint32_t fourcc;
	enum cap_pixfmt fmt;
	unsigned width, height; /* of the device's frames */
	size_t bytesperline, sizeimage;
	unsigned interval_num, interval_den;
	/* buffers */
	struct mapped_buffer bufs[MAX_BUFFERS];
	unsigned n_bufs;
	int lent_index;         /* buffer lent in place (planar formats), or -1 */
	bool out;
	/* our luma plane for converted formats */
	uint8_t *plane;
	size_t plane_cap;
	struct cap_mjpeg *jpeg;
	struct frame frame;
	/* sequence tracking */
	bool have_seq;
	uint32_t last_seq;
	uint64_t seq_base;      /* added to the driver's sequence: rises across reconnects */
	bool gap;
	/* unplug */
	bool lost, lost_reported;
	int64_t next_probe_ns;
	int last_err;
	/* exposure lock */
	int64_t first_frame_ns;
	bool locked;
	long locked_exposure, locked_wb;
	bool have_exposure, have_wb;
};

static void unmap_buffers(struct v4l2_source *s)
{
	for (unsigned i = 0; i < s->n_bufs; i++)
		if (s->bufs[i].data && s->bufs[i].data != MAP_FAILED)
			munmap(s->bufs[i].data, s->bufs[i].length);
	memset(s->bufs, 0, sizeof(s->bufs));
	s->n_bufs = 0;
}

/* Tears down the stream and the fd; safe on a half-built source. */
static void stop_device(struct v4l2_source *s)
{
	if (s->fd >= 0) {
		if (s->streaming) {
			enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
			v4l2_xioctl(s->fd, VIDIOC_STREAMOFF, &type);
		}
		unmap_buffers(s);
		if (!s->lost) {
			struct v4l2_requestbuffers rb = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE,
							  .memory = V4L2_MEMORY_MMAP };
			v4l2_xioctl(s->fd, VIDIOC_REQBUFS, &rb);
		}
		close(s->fd);
	}
	unmap_buffers(s);
	s->fd = -1;
	s->streaming = false;
	s->lent_index = -1;
}

static int fmt_rank(enum cap_pixfmt f)
{
	/* Uncompressed first (no decode cost, no artefacts), luma-only first of those. */
	switch (f) {
	case CAP_FMT_GREY: return 0;
	case CAP_FMT_YUYV: return 1;
	case CAP_FMT_UYVY: return 2;
	case CAP_FMT_NV12: return 3;
	case CAP_FMT_YU12: return 4;
	case CAP_FMT_MJPEG: return 5;
	default: return 9;
	}
}

/* Lower is better: size distance, then the frame-rate shortfall, then the format. */
static double mode_cost(const struct v4l2_mode *m, unsigned w, unsigned h, unsigned fps)
{
	double size = fabs((double)m->width - w) + fabs((double)m->height - h);
	double mfps = v4l2_mode_fps(m);
	double shortfall = mfps > 0 ? fmax(0, fps - mfps) : fps / 2.0;
	double excess = mfps > fps ? mfps - fps : 0;

	return size * 1e6 + shortfall * 1e3 + excess + fmt_rank(v4l2_fourcc_to_fmt(m->fourcc)) * 1e-3;
}

static int choose_mode(struct v4l2_source *s, struct v4l2_mode *chosen)
{
	struct v4l2_mode *modes;
	unsigned w = s->cfg.width ? s->cfg.width : 640, h = s->cfg.height ? s->cfg.height : 480;
	unsigned fps = s->cfg.fps ? s->cfg.fps : 30;
	int n = v4l2_enum_modes(s->fd, w, h, &modes);
	int best = -1;
	double best_cost = 0;

	if (n < 0) {
		log_error("%s: ENUM_FMT: %s", s->path, strerror(-n));
		return n;
	}
	for (int i = 0; i < n; i++) {
		double c;

		if (s->cfg.format != CAP_FMT_ANY && v4l2_fourcc_to_fmt(modes[i].fourcc) != s->cfg.format)
			continue;
		c = mode_cost(&modes[i], w, h, fps);
		if (best < 0 || c < best_cost) {
			best = i;
			best_cost = c;
		}
	}
	if (best < 0) {
		log_error("%s: offers no %s format capture can use (mocap devices lists what it has)",
			  s->path, s->cfg.format != CAP_FMT_ANY ? cap_pixfmt_name(s->cfg.format) : "");
		free(modes);
		return -EINVAL;
	}
	*chosen = modes[best];
	free(modes);
	return 0;
}

static int set_format(struct v4l2_source *s, const struct v4l2_mode *m)
{
	struct v4l2_format f = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE };
	struct v4l2_streamparm parm = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE };
	int err;

	f.fmt.pix.width = m->width;
	f.fmt.pix.height = m->height;
	f.fmt.pix.pixelformat = m->fourcc;
	f.fmt.pix.field = V4L2_FIELD_ANY;
	err = v4l2_xioctl(s->fd, VIDIOC_S_FMT, &f);
	if (err < 0) {
		log_error("%s: S_FMT %ux%u: %s", s->path, m->width, m->height, strerror(-err));
		return err;
	}
	/* The driver may adjust anything; what it returns is what we get. */
	s->fourcc = f.fmt.pix.pixelformat;
	s->fmt = v4l2_fourcc_to_fmt(s->fourcc);
	if (s->fmt == CAP_FMT_ANY) {
		log_error("%s: driver switched to a format capture cannot use", s->path);
		return -EINVAL;
	}
	s->width = f.fmt.pix.width;
	s->height = f.fmt.pix.height;
	s->bytesperline = f.fmt.pix.bytesperline;
	s->sizeimage = f.fmt.pix.sizeimage;
	if (!s->width || !s->height || s->width > 16384 || s->height > 16384) {
		log_error("%s: driver gave a %ux%u format", s->path, s->width, s->height);
		return -EINVAL;
	}
	if (s->bytesperline == 0 && s->fmt != CAP_FMT_MJPEG)
		s->bytesperline = (s->fmt == CAP_FMT_YUYV || s->fmt == CAP_FMT_UYVY) ? 2 * s->width : s->width;

	s->interval_num = m->interval_num;
	s->interval_den = m->interval_den;
	err = v4l2_xioctl(s->fd, VIDIOC_G_PARM, &parm);
	if (err == 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) && m->interval_num) {
		parm.parm.capture.timeperframe.numerator = m->interval_num;
		parm.parm.capture.timeperframe.denominator = m->interval_den;
		err = v4l2_xioctl(s->fd, VIDIOC_S_PARM, &parm);
		if (err < 0)
			log_warn("%s: the device refused the frame rate (S_PARM: %s); it runs at its own",
				 s->path, strerror(-err));
		err = v4l2_xioctl(s->fd, VIDIOC_G_PARM, &parm);
	}
	if (err == 0 && parm.parm.capture.timeperframe.numerator &&
	    parm.parm.capture.timeperframe.denominator) {
		s->interval_num = parm.parm.capture.timeperframe.numerator;
		s->interval_den = parm.parm.capture.timeperframe.denominator;
	}
	return 0;
}

static int start_streaming(struct v4l2_source *s)
{
	struct v4l2_requestbuffers rb = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP };
	enum v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
	unsigned want = s->cfg.n_buffers ? s->cfg.n_buffers : 4;
	int err;

	rb.count = want > MAX_BUFFERS ? MAX_BUFFERS : want;
	err = v4l2_xioctl(s->fd, VIDIOC_REQBUFS, &rb);
	if (err < 0) {
		log_error("%s: REQBUFS: %s", s->path, strerror(-err));
		return err;
	}
	if (rb.count < 2) {
		log_error("%s: the driver gave %u buffers, need at least 2", s->path, rb.count);
		return -ENOMEM;
	}
	s->n_bufs = rb.count > MAX_BUFFERS ? MAX_BUFFERS : rb.count;
	for (unsigned i = 0; i < s->n_bufs; i++) {
		struct v4l2_buffer b = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP,
					 .index = i };
		err = v4l2_xioctl(s->fd, VIDIOC_QUERYBUF, &b);
		if (err < 0) {
			log_error("%s: QUERYBUF %u: %s", s->path, i, strerror(-err));
			return err;
		}
		s->bufs[i].length = b.length;
		s->bufs[i].data = mmap(NULL, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, s->fd, b.m.offset);
		if (s->bufs[i].data == MAP_FAILED) {
			err = -errno;
			s->bufs[i].data = NULL;
			log_error("%s: mmap buffer %u: %s", s->path, i, strerror(-err));
			return err;
		}
		err = v4l2_xioctl(s->fd, VIDIOC_QBUF, &b);
		if (err < 0) {
			log_error("%s: QBUF %u: %s", s->path, i, strerror(-err));
			return err;
		}
	}
	err = v4l2_xioctl(s->fd, VIDIOC_STREAMON, &type);
	if (err < 0) {
		log_error("%s: STREAMON: %s", s->path, strerror(-err));
		return err;
	}
	s->streaming = true;
	s->have_seq = false;
	return 0;
}

/* Opens path and checks it is a streaming capture device. Returns the fd or a negative errno. */
static int open_capture_node(const char *path, struct v4l2_capability *cap, bool quiet)
{
	int fd = open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
	uint32_t caps;
	int err;

	if (fd < 0) {
		err = -errno;
		if (!quiet)
			log_error("%s: %s", path, strerror(-err));
		return err;
	}
	memset(cap, 0, sizeof(*cap));
	err = v4l2_xioctl(fd, VIDIOC_QUERYCAP, cap);
	if (err < 0) {
		if (!quiet)
			log_error("%s: not a V4L2 device (QUERYCAP: %s)", path, strerror(-err));
		close(fd);
		return err;
	}
	caps = cap->capabilities & V4L2_CAP_DEVICE_CAPS ? cap->device_caps : cap->capabilities;
	if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
		if (!quiet)
			log_error("%s: %s is not a streaming capture device", path, (const char *)cap->card);
		close(fd);
		return -ENODEV;
	}
	return fd;
}

static void apply_lock(struct v4l2_source *s);

/* Negotiates and starts streaming on s->fd. */
static int setup_device(struct v4l2_source *s, const struct v4l2_mode *mode)
{
	int err = set_format(s, mode);

	if (err < 0)
		return err;
	err = start_streaming(s);
	if (err < 0)
		return err;
	/* A replugged camera starts with its defaults again. */
	if (s->base.stats.disconnects && s->controls[0])
		cap_apply_controls(&s->base, s->controls);
	if (s->locked)
		apply_lock(s);
	return 0;
}

static size_t luma_bytes_needed(const struct v4l2_source *s)
{
	return (size_t)s->width * s->height;
}

static void describe(struct v4l2_source *s)
{
	snprintf(s->base.description, sizeof(s->base.description), "v4l2 %s (%s) %s %ux%u %u/%u fps%s",
		 s->path, s->card, cap_pixfmt_name(s->fmt), s->width, s->height, s->interval_den,
		 s->interval_num, s->cfg.half_scale && s->fmt == CAP_FMT_MJPEG ? " (decoded at 1/2)" : "");
	s->base.fps_num = s->interval_den;
	s->base.fps_den = s->interval_num;
}

static void v4l2_close(struct cap_source *base)
{
	struct v4l2_source *s = (struct v4l2_source *)base;

	if (s->out)
		log_warn("%s: closed with a frame still out", s->path);
	stop_device(s);
	cap_mjpeg_destroy(s->jpeg);
	free(s->plane);
	free(s);
}

static int v4l2_open(const struct cap_uri *uri, struct cap_source **out)
{
	struct v4l2_source *s = xcalloc(1, sizeof(*s));
	struct v4l2_capability cap;
	struct v4l2_mode mode;
	int err;

	s->base.ops = &cap_v4l2_ops;
	s->base.live = true;
	s->fd = -1;
	s->lent_index = -1;
	s->cfg = uri->cfg;
	s->cfg.uri = NULL;
	snprintf(s->controls, sizeof(s->controls), "%s", uri->controls);
	s->cfg.controls = s->controls;
	if (!s->cfg.reconnect_ms)
		s->cfg.reconnect_ms = 200;
	if (!s->cfg.settle_ms)
		s->cfg.settle_ms = 1500;
	if (strlen(uri->path) >= sizeof(s->path)) {
		err = -ENAMETOOLONG;
		log_error("device path too long");
		goto fail;
	}
	strcpy(s->path, uri->path);
	err = open_capture_node(s->path, &cap, false);
	if (err < 0)
		goto fail;
	s->fd = err;
	memcpy(s->card, cap.card, sizeof(s->card));
	memcpy(s->bus, cap.bus_info, sizeof(s->bus));
	s->card[sizeof(s->card) - 1] = s->bus[sizeof(s->bus) - 1] = '\0';
	err = choose_mode(s, &mode);
	if (err < 0)
		goto fail;
	err = setup_device(s, &mode);
	if (err < 0)
		goto fail;
	if (s->fmt == CAP_FMT_MJPEG)
		s->jpeg = cap_mjpeg_create();
	s->plane_cap = luma_bytes_needed(s);
	s->plane = xmalloc(s->plane_cap);
	describe(s);
	log_info("%s", s->base.description);
	*out = &s->base;
	return 0;
fail:
	v4l2_close(&s->base);
	return err;
}

static void requeue(struct v4l2_source *s, unsigned index)
{
	struct v4l2_buffer b = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP,
				 .index = index };
	int err = v4l2_xioctl(s->fd, VIDIOC_QBUF, &b);

	/* A failure here shows up as ENODEV/EIO on the next DQBUF, where it is handled. */
	log_on_change(&s->last_err, err, "%s: QBUF: %s", s->path, strerror(-err));
}

static void mark_lost(struct v4l2_source *s, int err)
{
	log_warn("%s: camera lost (%s); looking for it again every %u ms", s->path, strerror(-err),
		 s->cfg.reconnect_ms);
	s->lost = true;
	s->lost_reported = false;
	s->base.stats.disconnects++;
	stop_device(s);
	s->next_probe_ns = 0;
}

/* Is the device gone? ENODEV says so; EIO and POLLERR can also mean a transient error. */
static bool device_gone(struct v4l2_source *s, int err)
{
	struct v4l2_capability cap;

	if (err == -ENODEV || err == -ENXIO)
		return true;
	return v4l2_xioctl(s->fd, VIDIOC_QUERYCAP, &cap) == -ENODEV;
}

static bool same_camera(const struct v4l2_source *s, const struct v4l2_capability *cap)
{
	return !strncmp((const char *)cap->bus_info, s->bus, sizeof(s->bus) - 1) &&
	       !strncmp((const char *)cap->card, s->card, sizeof(s->card) - 1);
}

/* One attempt to find the camera again: its old path first, then every /dev/videoN. */
static bool try_reconnect(struct v4l2_source *s)
{
	struct v4l2_capability cap;
	struct v4l2_mode mode = { .fourcc = s->fourcc, .width = s->width, .height = s->height,
				  .interval_num = s->interval_num, .interval_den = s->interval_den };
	char path[sizeof(s->path)];

	for (int i = -1; i < 64; i++) {
		int fd;

		if (i < 0)
			snprintf(path, sizeof(path), "%s", s->path);
		else
			snprintf(path, sizeof(path), "/dev/video%d", i);
		if (i >= 0 && !strcmp(path, s->path))
			continue;
		fd = open_capture_node(path, &cap, true);
		if (fd < 0)
			continue;
		if (!same_camera(s, &cap)) {
			close(fd);
			continue;
		}
		s->fd = fd;
		if (strcmp(path, s->path))
			log_info("%s: the camera came back as %s", s->path, path);
		snprintf(s->path, sizeof(s->path), "%s", path);
		if (setup_device(s, &mode) < 0) {
			stop_device(s);
			return false;
		}
		if (luma_bytes_needed(s) > s->plane_cap) {
			free(s->plane);
			s->plane_cap = luma_bytes_needed(s);
			s->plane = xmalloc(s->plane_cap);
		}
		if (s->fmt == CAP_FMT_MJPEG && !s->jpeg)
			s->jpeg = cap_mjpeg_create();
		describe(s);
		log_info("%s: camera back, streaming again", s->path);
		s->lost = false;
		s->gap = true;
		s->seq_base = s->frame.sequence + 1; /* the driver counts from 0 again */
		s->base.stats.reconnects++;
		return true;
	}
	return false;
}

/* Waits for the camera's return until deadline_ns (< 0: forever). Returns 0 or -EAGAIN. */
static int wait_for_return(struct v4l2_source *s, int64_t deadline_ns)
{
	for (;;) {
		int64_t now = cap_now_ns();
		int64_t wake;
		struct timespec ts;

		if (now >= s->next_probe_ns) {
			s->next_probe_ns = now + (int64_t)s->cfg.reconnect_ms * 1000000;
			if (try_reconnect(s))
				return 0;
		}
		if (deadline_ns >= 0 && now >= deadline_ns)
			return -EAGAIN;
		wake = s->next_probe_ns;
		if (deadline_ns >= 0 && deadline_ns < wake)
			wake = deadline_ns;
		ts.tv_sec = wake / 1000000000;
		ts.tv_nsec = wake % 1000000000;
		clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
	}
}

/* Makes a luma frame of buffer b. Returns 0, 1 if the buffer stays lent, or -EBADMSG. */
static int convert(struct v4l2_source *s, const struct v4l2_buffer *b)
{
	const uint8_t *data = s->bufs[b->index].data;
	size_t used = b->bytesused ? b->bytesused : s->bufs[b->index].length;
	size_t needed = s->fmt == CAP_FMT_MJPEG ? 4 : s->bytesperline * (s->height - 1) +
		(s->fmt == CAP_FMT_YUYV || s->fmt == CAP_FMT_UYVY ? 2 * s->width : s->width);
	unsigned w = s->width, h = s->height;
	size_t stride = s->fmt == CAP_FMT_MJPEG && s->cfg.half_scale ? (w + 1) / 2 : w;

	if (used > s->bufs[b->index].length || used < needed)
		return -EBADMSG;
	s->frame.cb = s->frame.cr = NULL;
	s->frame.chroma_stride = 0;
	switch (s->fmt) {
	case CAP_FMT_GREY:
	case CAP_FMT_NV12:
	case CAP_FMT_YU12:
		/* The Y plane comes first: lend it in place, no copy. */
		s->frame.luma = data;
		s->frame.stride = s->bytesperline;
		s->frame.width = w;
		s->frame.height = h;
		return 1;
	case CAP_FMT_YUYV:
		cap_luma_from_yuyv(data, s->bytesperline, w, h, s->plane, w);
		break;
	case CAP_FMT_UYVY:
		cap_luma_from_uyvy(data, s->bytesperline, w, h, s->plane, w);
		break;
	case CAP_FMT_MJPEG:
		if (cap_mjpeg_decode_gray(s->jpeg, data, used, s->cfg.half_scale ? 2 : 1, s->plane, stride,
					  &w, &h) < 0)
			return -EBADMSG;
		break;
	default:
		return -EBADMSG;
	}
	s->frame.luma = s->plane;
	s->frame.stride = stride;
	s->frame.width = w;
	s->frame.height = h;
	return 0;
}

static void apply_lock(struct v4l2_source *s)
{
	/* Order matters: auto off first, then the value it had settled on. */
	if (s->have_exposure && v4l2_ctrl_set(s->fd, s->path, "exposure_auto", V4L2_EXPOSURE_MANUAL) == 0)
		v4l2_ctrl_set(s->fd, s->path, "exposure_absolute", s->locked_exposure);
	if (s->have_wb && v4l2_ctrl_set(s->fd, s->path, "white_balance_temperature_auto", 0) == 0)
		v4l2_ctrl_set(s->fd, s->path, "white_balance_temperature", s->locked_wb);
}

/* The tracker assumes brightness constancy (thesis eq 2.1): after auto exposure and white
 * balance have settled, freeze them at the values they chose. */
static void lock_exposure(struct v4l2_source *s)
{
	long v;

	s->locked = true;
	s->have_exposure = v4l2_ctrl_get(s->fd, s->path, "exposure_absolute", &v) == 0;
	if (s->have_exposure)
		s->locked_exposure = v;
	s->have_wb = v4l2_ctrl_get(s->fd, s->path, "white_balance_temperature", &v) == 0;
	if (s->have_wb)
		s->locked_wb = v;
	apply_lock(s);
	if (s->have_exposure || s->have_wb)
		log_info("%s: exposure locked at %ld, white balance at %ld K", s->path,
			 s->have_exposure ? s->locked_exposure : -1, s->have_wb ? s->locked_wb : -1);
	else
		log_warn("%s: no exposure or white balance controls to lock", s->path);
}

static int64_t buffer_time_ns(const struct v4l2_buffer *b)
{
	if ((b->flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC &&
	    (b->timestamp.tv_sec || b->timestamp.tv_usec))
		return (int64_t)b->timestamp.tv_sec * 1000000000 + (int64_t)b->timestamp.tv_usec * 1000;
	return cap_now_ns(); /* unknown or realtime clock: our own is closer than nothing */
}

/* One DQBUF. Returns 0 with a frame, -EAGAIN if none yet, -EBADMSG/-EPROTO if one was skipped
 * (counted), or -ENODEV if the device is gone. */
static int dequeue(struct v4l2_source *s)
{
	struct v4l2_buffer b = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE, .memory = V4L2_MEMORY_MMAP };
	int err = v4l2_xioctl(s->fd, VIDIOC_DQBUF, &b);
	uint32_t gap = 0;

	if (err == -EAGAIN)
		return err;
	if (err < 0) {
		if (device_gone(s, err))
			return -ENODEV;
		log_on_change(&s->last_err, err, "%s: DQBUF: %s", s->path, strerror(-err));
		return -EAGAIN;
	}
	if (b.index >= s->n_bufs) {
		log_warn("%s: DQBUF returned buffer %u of %u", s->path, b.index, s->n_bufs);
		return -EPROTO;
	}
	if (s->have_seq && b.sequence > s->last_seq + 1)
		gap = b.sequence - s->last_seq - 1;
	if (s->have_seq && b.sequence > s->last_seq)
		s->last_seq = b.sequence;
	else if (!s->have_seq)
		s->last_seq = b.sequence;
	s->have_seq = true;
	s->base.stats.dropped += gap;
	s->frame.dropped += gap;
	if (b.flags & V4L2_BUF_FLAG_ERROR || b.bytesused == 0) {
		/* Some UVC drivers hand back empty or error-flagged buffers after USB trouble. */
		s->base.stats.error_buffers++;
		s->frame.dropped++;
		requeue(s, b.index);
		return -EPROTO;
	}
	err = convert(s, &b);
	if (err < 0) {
		s->base.stats.corrupt++;
		s->frame.dropped++;
		requeue(s, b.index);
		return -EBADMSG;
	}
	if (err == 1)
		s->lent_index = (int)b.index;
	else
		requeue(s, b.index);
	s->frame.timestamp_ns = buffer_time_ns(&b);
	s->frame.sequence = s->seq_base + b.sequence;
	s->frame.flags = s->gap ? FRAME_GAP : 0;
	s->gap = false;
	s->last_err = 0;
	return 0;
}

static int v4l2_next(struct cap_source *base, int timeout_ms, const struct frame **out)
{
	struct v4l2_source *s = (struct v4l2_source *)base;
	int64_t deadline = timeout_ms < 0 ? -1 : cap_now_ns() + (int64_t)timeout_ms * 1000000;

	if (s->out) {
		log_error("%s: cap_next with a frame still out", s->path);
		return -EBUSY;
	}
	s->frame.dropped = 0;
	for (;;) {
		struct pollfd pfd;
		int64_t now;
		int wait_ms, r, err;

		if (s->lost) {
			if (!s->lost_reported) {
				s->lost_reported = true;
				return -ENODEV;
			}
			err = wait_for_return(s, deadline);
			if (err < 0)
				return err;
		}
		err = dequeue(s);
		if (err == 0)
			break;
		if (err == -ENODEV) {
			mark_lost(s, err);
			continue;
		}
		if (err != -EAGAIN)
			continue; /* skipped a bad buffer: try the next one */
		now = cap_now_ns();
		if (deadline >= 0 && now >= deadline)
			return -EAGAIN;
		wait_ms = deadline < 0 ? -1 : (int)((deadline - now + 999999) / 1000000);
		pfd = (struct pollfd){ .fd = s->fd, .events = POLLIN | POLLPRI };
		r = poll(&pfd, 1, wait_ms);
		if (r < 0 && errno != EINTR) {
			err = -errno;
			log_error("%s: poll: %s", s->path, strerror(-err));
			return err;
		}
		if (r > 0 && (pfd.revents & (POLLERR | POLLHUP | POLLNVAL))) {
			/* POLLERR also means "nothing queued"; DQBUF and QUERYCAP tell which. */
			err = dequeue(s);
			if (err == 0)
				break;
			if (err == -ENODEV || device_gone(s, -EIO)) {
				mark_lost(s, -ENODEV);
				continue;
			}
			if (err == -EAGAIN) {
				log_on_change(&s->last_err, -EPIPE, "%s: poll reports an error", s->path);
				struct timespec ts = { 0, 5000000 };
				nanosleep(&ts, NULL); /* do not spin on a persistent POLLERR */
			}
		}
	}
	if (!s->first_frame_ns)
		s->first_frame_ns = s->frame.timestamp_ns ? s->frame.timestamp_ns : 1;
	if (s->cfg.lock_exposure && !s->locked &&
	    cap_now_ns() - s->first_frame_ns >= (int64_t)s->cfg.settle_ms * 1000000)
		lock_exposure(s);
	s->out = true;
	*out = &s->frame;
	return 0;
}

static void v4l2_release(struct cap_source *base, const struct frame *frame)
{
	struct v4l2_source *s = (struct v4l2_source *)base;

	(void)frame;
	if (s->lent_index >= 0 && !s->lost && s->fd >= 0)
		requeue(s, (unsigned)s->lent_index);
	s->lent_index = -1;
	s->out = false;
}

static int v4l2_set_control(struct cap_source *base, const char *name, long value)
{
	struct v4l2_source *s = (struct v4l2_source *)base;

	if (s->fd < 0)
		return -ENODEV;
	return v4l2_ctrl_set(s->fd, s->path, name, value);
}

static int v4l2_get_control(struct cap_source *base, const char *name, long *value)
{
	struct v4l2_source *s = (struct v4l2_source *)base;

	if (s->fd < 0)
		return -ENODEV;
	return v4l2_ctrl_get(s->fd, s->path, name, value);
}

const struct cap_backend_ops cap_v4l2_ops = {
	.scheme = "v4l2",
	.open = v4l2_open,
	.next = v4l2_next,
	.release = v4l2_release,
	.close = v4l2_close,
	.set_control = v4l2_set_control,
	.get_control = v4l2_get_control,
	.list = v4l2_list_devices,
};
