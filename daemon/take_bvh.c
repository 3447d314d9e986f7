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

int take_bvh_from_files(const char *dir, const char *skel_name, const char *track_name, double fps_hint,
			struct take_bvh_info *info, char *why, size_t why_len)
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
	snprintf(path, sizeof(path), "%s/%s", dir, skel_name);
	if (access(path, R_OK)) {
		snprintf(why, why_len, "no %s in the take (no body tracker ran)", skel_name);
		return -ENOENT;
	}
	if ((err = mo_bvh_read(path, NULL, &m))) {
		snprintf(why, why_len, "%s: %s", path, strerror(-err));
		return err;
	}
	snprintf(path, sizeof(path), "%s/%s", dir, track_name);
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
		snprintf(why, why_len, "%s holds no poses", track_name);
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

int take_bvh_from_track(const char *dir, double fps_hint, struct take_bvh_info *info, char *why,
			size_t why_len)
{
	return take_bvh_from_files(dir, "skeleton.bvh", "track.jsonl", fps_hint, info, why, why_len);
}

/* The hierarchy exactly as in memory (mo_bvh_write's safe form gives every joint three
 * rotation channels, so a skeleton with 1-channel joints, like the planar hop's, would no
 * longer match the poses of track.jsonl, which are on the tracker's channels). */
static void write_joint(FILE *fp, const struct mo_motion *m, int j, int depth)
{
	static const char *names[] = { "Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation",
				       "Zrotation" };
	const struct mo_joint *jt = &m->joints[j];

	fprintf(fp, "%*s%s %s\n%*s{\n%*sOFFSET %.9g %.9g %.9g\n", depth, "",
		jt->end_site ? "End" : jt->parent < 0 ? "ROOT" : "JOINT", jt->end_site ? "Site" : jt->name, depth, "",
		depth + 1, "", jt->offset[0], jt->offset[1], jt->offset[2]);
	if (!jt->end_site) {
		fprintf(fp, "%*sCHANNELS %d", depth + 1, "", jt->n_channels);
		for (int c = 0; c < jt->n_channels; c++)
			fprintf(fp, " %s", names[jt->channels[c]]);
		fputc('\n', fp);
	}
	for (int k = j + 1; k < m->n_joints; k++)
		if (m->joints[k].parent == j)
			write_joint(fp, m, k, depth + 1);
	fprintf(fp, "%*s}\n", depth, "");
}

int take_write_skeleton(const char *dir, const char *name, const struct mo_motion *skel, const double *pose)
{
	char path[2200];
	struct atomic_file af;
	int err;

	snprintf(path, sizeof(path), "%s/%s", dir, name);
	if ((err = atomic_file_open(&af, path)))
		return err;
	fputs("HIERARCHY\n", af.fp);
	for (int j = 0; j < skel->n_joints; j++)
		if (skel->joints[j].parent < 0)
			write_joint(af.fp, skel, j, 0);
	fprintf(af.fp, "MOTION\nFrames: 1\nFrame Time: %.9g\n", skel->frame_time > 0 ? skel->frame_time : 1 / 30.0);
	for (int c = 0; c < skel->n_channels; c++)
		fprintf(af.fp, "%s%.9g", c ? " " : "", pose ? pose[c] : 0.0);
	fputc('\n', af.fp);
	return atomic_file_commit(&af);
}
