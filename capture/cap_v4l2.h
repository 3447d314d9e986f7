/* SPDX-License-Identifier: MIT */
/* cap_v4l2: what cap_v4l2.c (streaming) and cap_v4l2_ctrl.c (controls, enumeration,
 * listing) share; private to capture/. */
#pragma once
#include <stdint.h>
#include <stdio.h>
#include <linux/videodev2.h>

#include "capture/capture.h"

/* ioctl retried on EINTR. Returns 0 or a negative errno (not logged). */
int v4l2_xioctl(int fd, unsigned long request, void *arg);

/* One format x size x frame interval the device offers. */
struct v4l2_mode {
	uint32_t fourcc;
	unsigned width, height;
	unsigned interval_num, interval_den; /* seconds per frame, as the driver gives it */
};
/* Every mode of a capture device, for the formats capture can convert (others skipped).
 * Stepwise and continuous sizes contribute their largest size and, if in range, want_w x want_h.
 * Returns the number of modes (*modes is malloc'ed, caller frees) or a negative errno. */
int v4l2_enum_modes(int fd, unsigned want_w, unsigned want_h, struct v4l2_mode **modes);
enum cap_pixfmt v4l2_fourcc_to_fmt(uint32_t fourcc);
double v4l2_mode_fps(const struct v4l2_mode *m);

/* Controls, found by the names v4l2-ctl prints ("exposure_auto") or their newer kernel names
 * ("auto_exposure"). Return 0, -ENOENT (no such control), -ERANGE, or a negative errno;
 * errors are logged with the device path. */
int v4l2_ctrl_set(int fd, const char *dev, const char *name, long value);
int v4l2_ctrl_get(int fd, const char *dev, const char *name, long *value);
/* Writes one line per control ("  exposure_auto (menu) min=0 max=3 default=3 value=3 ...").
 * Returns the number of controls. */
int v4l2_ctrl_list(int fd, FILE *fp);
/* The ops table's list entry: every capture node among /dev/video0..63. */
int v4l2_list_devices(void *fp, const struct cap_listing_options *opt);
