/* SPDX-License-Identifier: MIT */
/* cap_v4l2_ctrl: V4L2 controls by name, mode enumeration, and the `mocap devices` listing. */
#include "capture/cap_v4l2.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <unistd.h>

#define LOG_TAG "capture"
#include "capture/cap_backend.h"
#include "common/log.h"
#include "common/xalloc.h"

int v4l2_xioctl(int fd, unsigned long request, void *arg)
{
	int r;

	do
		r = ioctl(fd, request, arg);
	while (r < 0 && errno == EINTR);
	return r < 0 ? -errno : 0;
}

enum cap_pixfmt v4l2_fourcc_to_fmt(uint32_t fourcc)
{
	switch (fourcc) {
	case V4L2_PIX_FMT_GREY: return CAP_FMT_GREY;
	case V4L2_PIX_FMT_YUYV: return CAP_FMT_YUYV;
	case V4L2_PIX_FMT_UYVY: return CAP_FMT_UYVY;
	case V4L2_PIX_FMT_NV12: return CAP_FMT_NV12;
	case V4L2_PIX_FMT_YUV420: return CAP_FMT_YU12;
	case V4L2_PIX_FMT_MJPEG:
	case V4L2_PIX_FMT_JPEG: return CAP_FMT_MJPEG;
	default: return CAP_FMT_ANY;
	}
}

double v4l2_mode_fps(const struct v4l2_mode *m)
{
	return m->interval_num ? (double)m->interval_den / m->interval_num : 0;
}

static void add_mode(struct v4l2_mode **modes, size_t *n, size_t *cap, const struct v4l2_mode *m)
{
	if (*n == *cap) {
		*cap = *cap ? 2 * *cap : 32;
		*modes = xreallocarray(*modes, *cap, sizeof(**modes));
	}
	(*modes)[(*n)++] = *m;
}

/* Adds one mode per frame interval of fourcc at w x h. */
static void add_intervals(int fd, uint32_t fourcc, unsigned w, unsigned h, struct v4l2_mode **modes,
			  size_t *n, size_t *cap)
{
	struct v4l2_frmivalenum iv = { .pixel_format = fourcc, .width = w, .height = h };
	struct v4l2_mode m = { .fourcc = fourcc, .width = w, .height = h };

	for (iv.index = 0; v4l2_xioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &iv) == 0; iv.index++) {
		if (iv.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
			m.interval_num = iv.discrete.numerator;
			m.interval_den = iv.discrete.denominator;
			add_mode(modes, n, cap, &m);
			continue;
		}
		/* Stepwise or continuous: its fastest and slowest ends are enough to choose from. */
		m.interval_num = iv.stepwise.min.numerator;
		m.interval_den = iv.stepwise.min.denominator;
		add_mode(modes, n, cap, &m);
		m.interval_num = iv.stepwise.max.numerator;
		m.interval_den = iv.stepwise.max.denominator;
		add_mode(modes, n, cap, &m);
		break;
	}
	if (iv.index == 0) {
		/* No interval enumeration (some drivers): the rate is unknown until S_PARM. */
		m.interval_num = 0;
		m.interval_den = 0;
		add_mode(modes, n, cap, &m);
	}
}

int v4l2_enum_modes(int fd, unsigned want_w, unsigned want_h, struct v4l2_mode **modes)
{
	struct v4l2_fmtdesc fd_desc = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE };
	size_t n = 0, cap = 0;
	int err = 0;

	*modes = NULL;
	for (fd_desc.index = 0; (err = v4l2_xioctl(fd, VIDIOC_ENUM_FMT, &fd_desc)) == 0; fd_desc.index++) {
		struct v4l2_frmsizeenum fs = { .pixel_format = fd_desc.pixelformat };

		if (v4l2_fourcc_to_fmt(fd_desc.pixelformat) == CAP_FMT_ANY)
			continue;
		for (fs.index = 0; v4l2_xioctl(fd, VIDIOC_ENUM_FRAMESIZES, &fs) == 0; fs.index++) {
			if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
				add_intervals(fd, fs.pixel_format, fs.discrete.width, fs.discrete.height,
					      modes, &n, &cap);
				continue;
			}
			add_intervals(fd, fs.pixel_format, fs.stepwise.max_width, fs.stepwise.max_height,
				      modes, &n, &cap);
			if (want_w >= fs.stepwise.min_width && want_w <= fs.stepwise.max_width &&
			    want_h >= fs.stepwise.min_height && want_h <= fs.stepwise.max_height &&
			    (want_w != fs.stepwise.max_width || want_h != fs.stepwise.max_height))
				add_intervals(fd, fs.pixel_format, want_w, want_h, modes, &n, &cap);
			break;
		}
	}
	if (err != -EINVAL && err != 0 && n == 0) {
		free(*modes);
		*modes = NULL;
		return err;
	}
	return (int)n;
}

/* ---- controls -------------------------------------------------------------------------- */

/* v4l2-ctl's names: lower case, runs of other characters become one '_', none at the ends. */
static void canonical_name(const char *driver_name, char *out, size_t len)
{
	size_t j = 0;
	bool sep = false;

	for (const char *p = driver_name; *p && j + 1 < len; p++) {
		if (isalnum((unsigned char)*p)) {
			if (sep && j > 0 && j + 2 < len)
				out[j++] = '_';
			out[j++] = (char)tolower((unsigned char)*p);
			sep = false;
		} else {
			sep = true;
		}
	}
	out[j] = '\0';
}

/* The names the issue and older v4l2-ctl use, and the ones newer kernels print. */
static const struct { const char *name; uint32_t id; } ctrl_aliases[] = {
	{ "exposure_auto", V4L2_CID_EXPOSURE_AUTO },
	{ "auto_exposure", V4L2_CID_EXPOSURE_AUTO },
	{ "exposure_absolute", V4L2_CID_EXPOSURE_ABSOLUTE },
	{ "exposure_time_absolute", V4L2_CID_EXPOSURE_ABSOLUTE },
	{ "white_balance_temperature_auto", V4L2_CID_AUTO_WHITE_BALANCE },
	{ "white_balance_automatic", V4L2_CID_AUTO_WHITE_BALANCE },
	{ "white_balance_temperature", V4L2_CID_WHITE_BALANCE_TEMPERATURE },
	{ "power_line_frequency", V4L2_CID_POWER_LINE_FREQUENCY },
	{ "gain_automatic", V4L2_CID_AUTOGAIN },
	{ "autogain", V4L2_CID_AUTOGAIN },
	{ "brightness", V4L2_CID_BRIGHTNESS },
	{ "gain", V4L2_CID_GAIN },
};

static int find_ctrl(int fd, const char *name, struct v4l2_queryctrl *q)
{
	char canon[64];
	int err;

	for (size_t i = 0; i < sizeof(ctrl_aliases) / sizeof(ctrl_aliases[0]); i++) {
		if (strcmp(ctrl_aliases[i].name, name))
			continue;
		memset(q, 0, sizeof(*q));
		q->id = ctrl_aliases[i].id;
		err = v4l2_xioctl(fd, VIDIOC_QUERYCTRL, q);
		if (err == 0 && !(q->flags & V4L2_CTRL_FLAG_DISABLED))
			return 0;
		if (err == -ENODEV || err == -EIO)
			return err;
		break; /* the driver may still know it under its own name */
	}
	memset(q, 0, sizeof(*q));
	q->id = V4L2_CTRL_FLAG_NEXT_CTRL;
	while ((err = v4l2_xioctl(fd, VIDIOC_QUERYCTRL, q)) == 0) {
		canonical_name((const char *)q->name, canon, sizeof(canon));
		if (!strcmp(canon, name) && !(q->flags & V4L2_CTRL_FLAG_DISABLED) &&
		    q->type != V4L2_CTRL_TYPE_CTRL_CLASS)
			return 0;
		q->id |= V4L2_CTRL_FLAG_NEXT_CTRL;
	}
	return err == -EINVAL || err == -ENOTTY ? -ENOENT : err;
}

int v4l2_ctrl_set(int fd, const char *dev, const char *name, long value)
{
	struct v4l2_queryctrl q;
	struct v4l2_control c;
	int err = find_ctrl(fd, name, &q);

	if (err == -ENOENT) {
		log_error("%s: no control named '%s' (mocap devices lists them)", dev, name);
		return err;
	}
	if (err < 0) {
		log_error("%s: control %s: %s", dev, name, strerror(-err));
		return err;
	}
	if (value < q.minimum || value > q.maximum) {
		log_error("%s: control %s: %ld is outside %d..%d", dev, name, value, q.minimum, q.maximum);
		return -ERANGE;
	}
	c.id = q.id;
	c.value = (int32_t)value;
	err = v4l2_xioctl(fd, VIDIOC_S_CTRL, &c);
	if (err < 0) {
		log_error("%s: setting %s to %ld: %s", dev, name, value, strerror(-err));
		return err;
	}
	log_debug("%s: %s = %ld", dev, name, value);
	return 0;
}

int v4l2_ctrl_get(int fd, const char *dev, const char *name, long *value)
{
	struct v4l2_queryctrl q;
	struct v4l2_control c;
	int err = find_ctrl(fd, name, &q);

	if (err < 0) {
		if (err != -ENOENT)
			log_error("%s: control %s: %s", dev, name, strerror(-err));
		return err;
	}
	c.id = q.id;
	err = v4l2_xioctl(fd, VIDIOC_G_CTRL, &c);
	if (err < 0) {
		log_error("%s: reading %s: %s", dev, name, strerror(-err));
		return err;
	}
	*value = c.value;
	return 0;
}

static const char *ctrl_type_name(uint32_t type)
{
	switch (type) {
	case V4L2_CTRL_TYPE_INTEGER: return "int";
	case V4L2_CTRL_TYPE_BOOLEAN: return "bool";
	case V4L2_CTRL_TYPE_MENU: return "menu";
	case V4L2_CTRL_TYPE_INTEGER_MENU: return "intmenu";
	case V4L2_CTRL_TYPE_BUTTON: return "button";
	default: return "other";
	}
}

int v4l2_ctrl_list(int fd, FILE *fp)
{
	struct v4l2_queryctrl q = { .id = V4L2_CTRL_FLAG_NEXT_CTRL };
	int n = 0;

	while (v4l2_xioctl(fd, VIDIOC_QUERYCTRL, &q) == 0) {
		struct v4l2_control c = { .id = q.id };
		char canon[64];

		if (q.type != V4L2_CTRL_TYPE_CTRL_CLASS && !(q.flags & V4L2_CTRL_FLAG_DISABLED)) {
			canonical_name((const char *)q.name, canon, sizeof(canon));
			fprintf(fp, "    %-32s (%s) min=%d max=%d step=%d default=%d", canon,
				ctrl_type_name(q.type), q.minimum, q.maximum, q.step, q.default_value);
			if (q.type != V4L2_CTRL_TYPE_BUTTON && v4l2_xioctl(fd, VIDIOC_G_CTRL, &c) == 0)
				fprintf(fp, " value=%d", c.value);
			if (q.flags & V4L2_CTRL_FLAG_INACTIVE)
				fprintf(fp, " (inactive)");
			fputc('\n', fp);
			if (q.type == V4L2_CTRL_TYPE_MENU) {
				struct v4l2_querymenu m = { .id = q.id };
				for (long i = q.minimum; i <= q.maximum; i++) {
					m.index = (uint32_t)i;
					if (v4l2_xioctl(fd, VIDIOC_QUERYMENU, &m) == 0)
						fprintf(fp, "        %ld: %s\n", i, (const char *)m.name);
				}
			}
			n++;
		}
		q.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
	}
	return n;
}

/* ---- listing --------------------------------------------------------------------------- */

static char *fourcc_str(uint32_t f, char buf[5])
{
	for (int i = 0; i < 4; i++) {
		char c = (char)((f >> (8 * i)) & 0xff);
		buf[i] = c >= ' ' && c < 127 ? c : '?';
	}
	buf[4] = '\0';
	return buf;
}

static void list_formats(int fd, FILE *fp)
{
	struct v4l2_mode *modes;
	int n = v4l2_enum_modes(fd, 0, 0, &modes);
	char cc[5];

	for (int i = 0; i < n; i++) {
		bool new_size = i == 0 || modes[i].fourcc != modes[i - 1].fourcc ||
				modes[i].width != modes[i - 1].width || modes[i].height != modes[i - 1].height;
		if (i == 0 || modes[i].fourcc != modes[i - 1].fourcc)
			fprintf(fp, "%s  format %s (%s)", i ? "\n" : "", fourcc_str(modes[i].fourcc, cc),
				cap_pixfmt_name(v4l2_fourcc_to_fmt(modes[i].fourcc)));
		if (new_size)
			fprintf(fp, "\n    %ux%u fps:", modes[i].width, modes[i].height);
		if (modes[i].interval_num)
			fprintf(fp, " %.4g", v4l2_mode_fps(&modes[i]));
		else
			fprintf(fp, " ?");
	}
	if (n > 0)
		fputc('\n', fp);
	free(modes);
}

int v4l2_list_devices(void *out, const struct cap_listing_options *opt)
{
	FILE *fp = out;
	int found = 0;

	for (int i = 0; i < 64; i++) {
		char path[32];
		struct v4l2_capability cap = { 0 };
		uint32_t caps;
		int fd;

		snprintf(path, sizeof(path), "/dev/video%d", i);
		fd = open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
		if (fd < 0) {
			if (errno != ENOENT)
				fprintf(fp, "%s: %s\n", path, strerror(errno));
			continue;
		}
		if (v4l2_xioctl(fd, VIDIOC_QUERYCAP, &cap) < 0) {
			close(fd);
			continue;
		}
		caps = cap.capabilities & V4L2_CAP_DEVICE_CAPS ? cap.device_caps : cap.capabilities;
		if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
			close(fd); /* metadata or output nodes of the same camera */
			continue;
		}
		fprintf(fp, "v4l2:%s\n  card: %s\n  bus: %s\n  driver: %s %u.%u.%u%s\n", path,
			(const char *)cap.card, (const char *)cap.bus_info, (const char *)cap.driver,
			(cap.version >> 16) & 0xff, (cap.version >> 8) & 0xff, cap.version & 0xff,
			caps & V4L2_CAP_STREAMING ? "" : " (no streaming: not usable)");
		list_formats(fd, fp);
		if (opt->controls) {
			fprintf(fp, "  controls:\n");
			if (v4l2_ctrl_list(fd, fp) == 0)
				fprintf(fp, "    (none)\n");
		}
		close(fd);
		found++;
	}
	return found;
}
