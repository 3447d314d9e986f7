/* SPDX-License-Identifier: MIT */
/* cap_backend: the ops table every capture backend fills in; private to capture/. */
#pragma once
#include "capture/capture.h"

#ifdef __cplusplus
extern "C" {
#endif

/* First member of each backend's source struct. */
struct cap_source {
	const struct cap_backend_ops *ops;
	struct cap_stats stats;
	char description[512];
	unsigned fps_num, fps_den;
	bool live;
};

/* A parsed URI: scheme, path and its "?k=v&k=v" parameters (cfg fields already merged). */
struct cap_uri {
	char scheme[16];
	char path[4096];
	struct cap_config cfg;        /* the caller's config with URI parameters applied */
	bool realtime, loop;          /* file: parameters */
	char controls[512];
};

struct cap_backend_ops {
	const char *scheme; /* "v4l2", "file", "libcamera" */
	int (*open)(const struct cap_uri *uri, struct cap_source **out);
	int (*next)(struct cap_source *src, int timeout_ms, const struct frame **out);
	void (*release)(struct cap_source *src, const struct frame *frame);
	void (*close)(struct cap_source *src);
	int (*set_control)(struct cap_source *src, const char *name, long value); /* NULL: none */
	int (*get_control)(struct cap_source *src, const char *name, long *value);
	/* Lists this backend's cameras to fp; returns how many, or a negative errno. NULL: none. */
	int (*list)(void *fp, const struct cap_listing_options *opt);
};

extern const struct cap_backend_ops cap_v4l2_ops;
extern const struct cap_backend_ops cap_replay_ops;
extern const struct cap_backend_ops cap_libcamera_ops;
extern const struct cap_backend_ops cap_opencv_ops;

/* Parses a URI into *uri. Returns 0 or -EINVAL (logged). */
int cap_uri_parse(const struct cap_config *cfg, struct cap_uri *uri);
/* Applies "name=value,name=value" through set_control. Returns 0 or the first error (logged). */
int cap_apply_controls(struct cap_source *src, const char *list);
int64_t cap_now_ns(void); /* CLOCK_MONOTONIC */

#ifdef __cplusplus
}
#endif
