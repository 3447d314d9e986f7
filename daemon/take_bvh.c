/* SPDX-License-Identifier: MIT */
/* take_bvh: take.bvh from the poses in track.jsonl, on the skeleton the take was tracked
 * with (skeleton.bvh in the take). The same code serves the process step and kill -9
 * recovery, so a recovered take's BVH is what the finished take's would have been.
 *
 * Frames go where their timestamps put them at the take's frame rate: a frame the tracking
 * thread dropped (the ring drops the oldest when tracking is slower than the camera) is
 * interpolated between its neighbours when the hole is short, and across a gap (camera
 * unplugged, clip looped) or a long hole the last pose is held. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/atomic_file.h"
#include "common/file.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/motion.h"

#define MAX_TAKE_FRAMES (1u << 21)  /* 19 hours at 30 fps: beyond that a timestamp is wrong */

/* Parses the numbers after "ch":[ into v (n of them). Returns how many were read. */
static int parse_channels(const char *p, const char *end, double *v, int n)
{
	int k = 0;

	while (p < end && k < n) {
		char *e;
		double x = strtod(p, &e);

		if (e == p)
			break;
		v[k++] = x;
		p = e;
		if (*p == ',')
			p++;
		else
			break;
	}
	return k;
}

int take_bvh_from_track(const char *dir, double fps_hint, struct take_bvh_info *info, char *why,
			size_t why_len)
{
	char path[2200];
	struct mo_motion *m = NULL;
	uint8_t *data = NULL;
	size_t len = 0, n = 0;
	double *pose = NULL, fps = 0;
	int64_t ts0 = 0, last_idx = -1;
	bool have_last = false;
	int err;

	memset(info, 0, sizeof(*info));
	snprintf(path, sizeof(path), "%s/skeleton.bvh", dir);
	if (access(path, R_OK)) {
		snprintf(why, why_len, "no skeleton.bvh in the take (no body tracker ran)");
		return -ENOENT;
	}
	if ((err = mo_bvh_read(path, NULL, &m))) {
		snprintf(why, why_len, "%s: %s", path, strerror(-err));
		return err;
	}
	snprintf(path, sizeof(path), "%s/track.jsonl", dir);
	if ((err = file_read_all(path, &data, &len))) {
		snprintf(why, why_len, "%s: %s", path, strerror(-err));
		goto done;
	}
	char *s = (char *)data, *hdr = strstr(s, "\"fps\":");
	char *first_nl = strchr(s, '\n');

	if (hdr && first_nl && hdr < first_nl)
		fps = strtod(hdr + 6, NULL);
	if (!(fps > 1 && fps < 1000))
		fps = fps_hint > 1 && fps_hint < 1000 ? fps_hint : 30;
	const double period_ns = 1e9 / fps;
	const int nc = m->n_channels;
	pose = xcalloc((size_t)nc + 1, sizeof(double));
	mo_motion_set_frames(m, 0);
	for (char *line = s, *nl; *line; line = nl + 1) {
		if (!(nl = strchr(line, '\n')))
			break;  /* a half-written last line: recovery cuts it */
		*nl = 0;
		char *ch = strstr(line, "\"ch\":["), *tsp = strstr(line, "\"ts_ns\":");

		if (!ch || !tsp || parse_channels(ch + 6, nl, pose, nc) != nc)
			continue;
		int64_t ts = strtoll(tsp + 8, NULL, 10);
		bool gap = strstr(line, "\"gap\":true") != NULL;

		if (!have_last)
			ts0 = ts;
		int64_t idx = llround((double)(ts - ts0) / period_ns);
		if (idx <= last_idx)
			idx = last_idx + 1;  /* timestamps closer than a period, or a clock step back */
		if (idx >= MAX_TAKE_FRAMES) {
			log_warn("%s: frame at %.1f s is past the longest take; the rest is not used", path,
				 (double)(ts - ts0) * 1e-9);
			break;
		}
		size_t first_new = n;
		mo_motion_set_frames(m, (size_t)idx + 1);
		n = (size_t)idx + 1;
		/* The hole before this pose: short ones (dropped frames) interpolated, gaps and
		 * long holes (over a quarter second) held at the last pose. */
		size_t hole = n - 1 - first_new;
		bool interp = have_last && !gap && (double)hole < 0.25 * fps;
		for (size_t i = first_new; i + 1 < n; i++) {
			double a = interp ? (double)(i - first_new + 1) / (double)(hole + 1) : 0;
			const double *prev = mo_frame(m, first_new ? first_new - 1 : 0);
			double *dst = mo_frame(m, i);

			for (int c = 0; c < nc; c++)
				dst[c] = have_last ? prev[c] + a * (pose[c] - prev[c]) : pose[c];
		}
		memcpy(mo_frame(m, n - 1), pose, (size_t)nc * sizeof(double));
		info->poses++;
		info->filled += hole;
		last_idx = idx;
		have_last = true;
	}
	if (!info->poses) {
		snprintf(why, why_len, "track.jsonl holds no poses");
		err = -ENODATA;
		goto done;
	}
	m->frame_time = 1.0 / fps;
	info->frames = n;
	info->fps = fps;
	snprintf(path, sizeof(path), "%s/take.bvh", dir);
	if ((err = mo_bvh_write(m, path)))
		snprintf(why, why_len, "%s: %s", path, strerror(-err));
done:
	free(data);
	free(pose);
	mo_motion_destroy(m);
	return err;
}

int take_write_skeleton(const char *dir, const struct mo_motion *skel, const double *pose)
{
	char path[2200];
	struct mo_motion *m = mo_motion_clone(skel);
	int err;

	mo_motion_set_frames(m, 1);
	if (pose)
		memcpy(mo_frame(m, 0), pose, (size_t)m->n_channels * sizeof(double));
	snprintf(path, sizeof(path), "%s/skeleton.bvh", dir);
	err = mo_bvh_write(m, path);
	mo_motion_destroy(m);
	return err;
}
