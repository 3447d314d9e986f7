/* SPDX-License-Identifier: MIT */
/* capture: the backend table, URI parsing and what every source shares.
 *
 * Design: a source is a backend struct whose first member is struct cap_source (ops table,
 * counters, description). cap_open picks the backend by the URI's scheme; everything else
 * is a call through the table. Sources are used from one capture thread; frames cross to
 * other threads through struct cap_ring (cap_ring.c). */
#include "capture/capture.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#define LOG_TAG "capture"
#include "capture/cap_backend.h"
#include "common/log.h"

static const struct cap_backend_ops *const backends[] = {
	&cap_v4l2_ops,
	&cap_replay_ops,
#ifdef HAVE_LIBCAMERA
	&cap_libcamera_ops,
#endif
#ifdef HAVE_OPENCV_SOURCE
	&cap_opencv_ops,
#endif
};
#define N_BACKENDS (sizeof(backends) / sizeof(backends[0]))

int64_t cap_now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static const char *const fmt_names[] = {
	[CAP_FMT_ANY] = "any", [CAP_FMT_GREY] = "grey", [CAP_FMT_YUYV] = "yuyv",
	[CAP_FMT_UYVY] = "uyvy", [CAP_FMT_NV12] = "nv12", [CAP_FMT_YU12] = "yu12",
	[CAP_FMT_MJPEG] = "mjpeg",
};

const char *cap_pixfmt_name(enum cap_pixfmt fmt)
{
	return (unsigned)fmt < sizeof(fmt_names) / sizeof(fmt_names[0]) ? fmt_names[fmt] : "?";
}

enum cap_pixfmt cap_pixfmt_parse(const char *name)
{
	static const struct { const char *name; enum cap_pixfmt fmt; } aliases[] = {
		{ "gray", CAP_FMT_GREY }, { "i420", CAP_FMT_YU12 }, { "mjpg", CAP_FMT_MJPEG },
		{ "jpeg", CAP_FMT_MJPEG },
	};
	for (size_t i = 1; i < sizeof(fmt_names) / sizeof(fmt_names[0]); i++)
		if (!strcasecmp(name, fmt_names[i]))
			return (enum cap_pixfmt)i;
	for (size_t i = 0; i < sizeof(aliases) / sizeof(aliases[0]); i++)
		if (!strcasecmp(name, aliases[i].name))
			return aliases[i].fmt;
	return CAP_FMT_ANY;
}

static int parse_uint(const char *key, const char *v, unsigned *out)
{
	char *end;
	unsigned long n;

	errno = 0;
	n = strtoul(v, &end, 10);
	if (!*v || *end || errno || n > 1000000) {
		log_error("URI parameter %s: expected a whole number, got '%s'", key, v);
		return -EINVAL;
	}
	*out = (unsigned)n;
	return 0;
}

static int parse_bool(const char *key, const char *v, bool *out)
{
	if (!strcmp(v, "1") || !strcmp(v, "yes") || !strcmp(v, "true") || !*v)
		*out = true;
	else if (!strcmp(v, "0") || !strcmp(v, "no") || !strcmp(v, "false"))
		*out = false;
	else {
		log_error("URI parameter %s: expected 0 or 1, got '%s'", key, v);
		return -EINVAL;
	}
	return 0;
}

static int apply_param(struct cap_uri *uri, const char *key, const char *v)
{
	struct cap_config *c = &uri->cfg;

	if (!strcmp(key, "size")) {
		unsigned w, h;
		char tail;
		if (sscanf(v, "%ux%u%c", &w, &h, &tail) != 2 || !w || !h || w > 16384 || h > 16384) {
			log_error("URI parameter size: expected WxH, got '%s'", v);
			return -EINVAL;
		}
		c->width = w;
		c->height = h;
		return 0;
	}
	if (!strcmp(key, "fps"))
		return parse_uint(key, v, &c->fps);
	if (!strcmp(key, "buffers"))
		return parse_uint(key, v, &c->n_buffers);
	if (!strcmp(key, "settle_ms"))
		return parse_uint(key, v, &c->settle_ms);
	if (!strcmp(key, "format")) {
		c->format = cap_pixfmt_parse(v);
		if (c->format == CAP_FMT_ANY && strcasecmp(v, "any")) {
			log_error("URI parameter format: unknown '%s' (mjpeg, yuyv, uyvy, grey, nv12, yu12)", v);
			return -EINVAL;
		}
		return 0;
	}
	if (!strcmp(key, "half"))
		return parse_bool(key, v, &c->half_scale);
	if (!strcmp(key, "lock"))
		return parse_bool(key, v, &c->lock_exposure);
	if (!strcmp(key, "realtime"))
		return parse_bool(key, v, &uri->realtime);
	if (!strcmp(key, "loop"))
		return parse_bool(key, v, &uri->loop);
	if (!strcmp(key, "controls")) {
		if (strlen(v) >= sizeof(uri->controls)) {
			log_error("URI parameter controls: too long");
			return -EINVAL;
		}
		strcpy(uri->controls, v);
		c->controls = uri->controls;
		return 0;
	}
	log_error("unknown URI parameter '%s' (size, fps, format, half, lock, settle_ms, buffers, "
		  "controls, realtime, loop)", key);
	return -EINVAL;
}

int cap_uri_parse(const struct cap_config *cfg, struct cap_uri *uri)
{
	const char *s = cfg->uri ? cfg->uri : "";
	const char *colon = strchr(s, ':');
	const char *q;
	char params[1024];
	char *save = NULL;

	memset(uri, 0, sizeof(*uri));
	uri->cfg = *cfg;
	if (cfg->controls) {
		snprintf(uri->controls, sizeof(uri->controls), "%s", cfg->controls);
		uri->cfg.controls = uri->controls;
	}
	if (!colon || colon == s || (size_t)(colon - s) >= sizeof(uri->scheme)) {
		log_error("source '%s': expected scheme:path (v4l2:/dev/video0, file:take.y4m, libcamera:ID)", s);
		return -EINVAL;
	}
	memcpy(uri->scheme, s, (size_t)(colon - s));
	s = colon + 1;
	q = strchr(s, '?');
	if ((size_t)(q ? q - s : (long)strlen(s)) >= sizeof(uri->path)) {
		log_error("source path too long");
		return -EINVAL;
	}
	memcpy(uri->path, s, q ? (size_t)(q - s) : strlen(s));
	if (!q)
		return 0;
	if (strlen(q + 1) >= sizeof(params)) {
		log_error("source parameters too long");
		return -EINVAL;
	}
	strcpy(params, q + 1);
	for (char *kv = strtok_r(params, "&", &save); kv; kv = strtok_r(NULL, "&", &save)) {
		char *eq = strchr(kv, '=');
		int err;

		if (eq)
			*eq = '\0';
		err = apply_param(uri, kv, eq ? eq + 1 : "");
		if (err < 0)
			return err;
	}
	return 0;
}

int cap_open(const struct cap_config *cfg, struct cap_source **out)
{
	struct cap_uri *uri = calloc(1, sizeof(*uri));
	int err;

	*out = NULL;
	if (!uri)
		return -ENOMEM;
	err = cap_uri_parse(cfg, uri);
	if (err < 0)
		goto done;
	err = -EPROTONOSUPPORT;
	for (size_t i = 0; i < N_BACKENDS; i++) {
		if (strcmp(backends[i]->scheme, uri->scheme))
			continue;
		err = backends[i]->open(uri, out);
		if (err == 0 && uri->cfg.controls && *uri->cfg.controls) {
			err = cap_apply_controls(*out, uri->cfg.controls);
			if (err < 0) {
				cap_close(*out);
				*out = NULL;
			}
		}
		goto done;
	}
	if (!strcmp(uri->scheme, "libcamera"))
		log_error("libcamera support was not built in (pkg-config found no libcamera)");
	else if (!strcmp(uri->scheme, "opencv"))
		log_error("the opencv: source was not built in (pkg-config found no opencv4)");
	else
		log_error("unknown source scheme '%s' (v4l2, file%s)", uri->scheme,
			  N_BACKENDS > 2 ? ", libcamera" : "");
done:
	free(uri);
	return err;
}

int cap_next(struct cap_source *src, int timeout_ms, const struct frame **out)
{
	int err = src->ops->next(src, timeout_ms, out);

	if (err == 0)
		src->stats.frames++;
	return err;
}

void cap_release(struct cap_source *src, const struct frame *frame)
{
	if (frame)
		src->ops->release(src, frame);
}

void cap_close(struct cap_source *src)
{
	if (src)
		src->ops->close(src);
}

void cap_get_stats(const struct cap_source *src, struct cap_stats *out)
{
	*out = src->stats;
}

const char *cap_describe(const struct cap_source *src)
{
	return src->description;
}

bool cap_is_live(const struct cap_source *src)
{
	return src->live;
}

void cap_frame_rate(const struct cap_source *src, unsigned *num, unsigned *den)
{
	*num = src->fps_num;
	*den = src->fps_den;
}

int cap_set_control(struct cap_source *src, const char *name, long value)
{
	return src->ops->set_control ? src->ops->set_control(src, name, value) : -ENOTSUP;
}

int cap_get_control(struct cap_source *src, const char *name, long *value)
{
	return src->ops->get_control ? src->ops->get_control(src, name, value) : -ENOTSUP;
}

int cap_apply_controls(struct cap_source *src, const char *list)
{
	char buf[512];
	char *save = NULL;

	snprintf(buf, sizeof(buf), "%s", list);
	for (char *kv = strtok_r(buf, ",", &save); kv; kv = strtok_r(NULL, ",", &save)) {
		char *eq = strchr(kv, '=');
		char *end;
		long v;
		int err;

		if (!eq || eq == kv) {
			log_error("control '%s': expected name=value", kv);
			return -EINVAL;
		}
		*eq = '\0';
		errno = 0;
		v = strtol(eq + 1, &end, 0);
		if (!eq[1] || *end || errno) {
			log_error("control %s: expected a number, got '%s'", kv, eq + 1);
			return -EINVAL;
		}
		err = cap_set_control(src, kv, v);
		if (err == -ENOTSUP)
			log_error("control %s: this source has no controls", kv);
		if (err < 0)
			return err;
	}
	return 0;
}

int cap_list_devices(void *fp, const struct cap_listing_options *opt)
{
	int total = 0;

	for (size_t i = 0; i < N_BACKENDS; i++) {
		int n;

		if (!backends[i]->list)
			continue;
		n = backends[i]->list(fp, opt);
		if (n > 0)
			total += n;
	}
	return total;
}
