/* SPDX-License-Identifier: MIT */
/* real_video: --background take and --init-box for mocap track and mocap solve (real_video.h). */
#include "cli/real_video.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "capture/capture.h"
#include "cli/cli.h"
#include "common/atomic_file.h"
#include "common/xalloc.h"

int take_background_parse(const char *cmd, const char *spec, struct take_background *o)
{
	static const enum trk_bgtake_method methods[] = { TRK_BGTAKE_MODE, TRK_BGTAKE_RUN, TRK_BGTAKE_MEDIAN };
	const char *p = spec + 4;

	o->on = 1;
	o->no_fill = o->no_gain = 0;
	o->frames = 64;
	o->method = TRK_BGTAKE_RUN;
	if (!*p)
		return 0;
	p++;
	if (*p != ':') {
		char *end;

		errno = 0;
		o->frames = strtol(p, &end, 10);
		if (end == p || errno || (*end && *end != ':') || o->frames < 2 || o->frames > 1024 ||
		    o->frames % 2)
			return cli_usage_error(cmd, "--background %s: expected take[:N[:METHOD]], N even in 2..1024",
					       spec);
		p = end;
		if (!*p)
			return 0;
		p++;
	} else {
		p++;
	}
	for (size_t i = 0; i < sizeof(methods) / sizeof(methods[0]); i++) {
		const char *name = trk_bgtake_method_name(methods[i]);
		size_t len = strlen(name);

		if (strncmp(p, name, len))
			continue;
		o->method = methods[i];
		for (p += len; *p;) {
			if (!strncmp(p, "-nofill", 7) && !o->no_fill)
				o->no_fill = 1, p += 7;
			else if (!strncmp(p, "-nogain", 7) && !o->no_gain)
				o->no_gain = 1, p += 7;
			else
				break;
		}
		if (!*p)
			return 0;
		break;
	}
	return cli_usage_error(cmd, "--background %s: METHOD is run, mode or median, then optionally "
			       "-nofill, -nogain", spec);
}

/* take_background_load, and with `aligner` the kept frames registered first and the aligner
 * for the tracked frames made from the estimate (take_background_align). */
static int load(const char *cmd, const char *video, const struct take_background *o, unsigned w, unsigned h,
		struct trk_bg *bg, const char *save_path, int quiet, struct trk_bgalign **aligner)
{
	struct trk_bgtake_config cfg = { .width = w, .height = h, .max_frames = (unsigned)o->frames,
					 .method = o->method, .no_fill = o->no_fill,
					 .no_gain = o->no_gain, .align = aligner != NULL };
	struct trk_bgtake *bt = NULL;
	struct cap_source *src = NULL;
	struct atomic_file af = { 0 };
	const struct frame *f;
	size_t plane = (size_t)w * h, seen = 0;
	float *mean = NULL, *spread = NULL, *support = NULL;
	uint8_t *img = NULL;
	char *uri = NULL;
	int rc = -1, r;
	struct timespec t0, t1;

	clock_gettime(CLOCK_MONOTONIC, &t0);
	if (trk_bgtake_create(&cfg, &bt))
		goto done;
	uri = xmalloc(strlen(video) + 8);
	sprintf(uri, "file:%s", video);
	if (cap_open(&(struct cap_config){ .uri = uri }, &src))
		goto done;
	while ((r = cap_next(src, -1, &f)) == 0) {
		r = trk_bgtake_add(bt, f);
		cap_release(src, f);
		if (r) {
			fprintf(stderr, "mocap %s: %s: frame %zu: frame size changed\n", cmd, video, seen);
			goto done;
		}
		seen++;
	}
	if (r != -ENODATA) {
		fprintf(stderr, "mocap %s: %s: cannot read frame %zu for the take's background\n", cmd, video, seen);
		goto done;
	}
	if (seen < 2) {
		fprintf(stderr, "mocap %s: %s: --background take needs at least 2 frames, the take has %zu\n",
			cmd, video, seen);
		goto done;
	}
	mean = xcalloc(plane, sizeof(float));
	spread = xcalloc(plane, sizeof(float));
	support = xcalloc(plane, sizeof(float));
	if (trk_bgtake_estimate(bt, bg, mean, spread, support))
		goto done;
	if (aligner) {
		if (trk_bgalign_create(&(struct trk_bgalign_config){ .width = w, .height = h }, aligner) ||
		    trk_bgalign_set_model(*aligner, mean, spread, support, trk_bgtake_frames(bt))) {
			fprintf(stderr, "mocap %s: %s: cannot register the frames to the take's background\n", cmd, video);
			goto done;
		}
	}
	clock_gettime(CLOCK_MONOTONIC, &t1);
	if (!quiet) {
		size_t low = 0;

		for (size_t k = 0; k < plane; k++)
			low += support[k] < 0.5f;
		fprintf(stderr, "%s: background from %zu of the take's %zu frames (%s%s%s), %.1f %% of the pixels "
			"under half support, %.0f ms\n", cmd, trk_bgtake_frames(bt), seen,
			trk_bgtake_method_name(o->method), o->no_fill ? ", no fill" : "",
			o->no_gain ? ", no gain" : "",
			100.0 * (double)low / (double)plane,
			1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-6 * (double)(t1.tv_nsec - t0.tv_nsec));
		if (aligner) {
			double lo[2] = { 0, 0 }, hi[2] = { 0, 0 }, d[2];

			for (size_t i = 0; trk_bgtake_shift(bt, i, d) == 0; i++)
				for (int a = 0; a < 2; a++) {
					lo[a] = d[a] < lo[a] ? d[a] : lo[a];
					hi[a] = d[a] > hi[a] ? d[a] : hi[a];
				}
			fprintf(stderr, "%s: the kept frames registered to their median: shift x %.2f..%.2f, y %.2f..%.2f px\n",
				cmd, lo[0], hi[0], lo[1], hi[1]);
		}
	}
	if (save_path) {
		if (atomic_file_open(&af, save_path))
			goto done;
		img = xmalloc(plane);
		fprintf(af.fp, "YUV4MPEG2 W%u H%u F1:1 Ip A1:1 Cmono\n", w, h);
		for (int which = 0; which < 3; which++) {
			for (size_t k = 0; k < plane; k++) {
				double v = which == 0 ? mean[k] : which == 1 ? 255.0 * support[k] : 3.0 * spread[k];

				img[k] = (uint8_t)lround(v < 0 ? 0 : v > 255 ? 255 : v);
			}
			fprintf(af.fp, "FRAME\n");
			fwrite(img, 1, plane, af.fp);
		}
		if (atomic_file_commit(&af)) {
			fprintf(stderr, "mocap %s: %s: cannot write the background\n", cmd, save_path);
			goto done;
		}
	}
	rc = 0;
done:
	if (rc && aligner) {
		trk_bgalign_destroy(*aligner);
		*aligner = NULL;
	}
	atomic_file_abort(&af);
	cap_close(src);
	trk_bgtake_destroy(bt);
	free(uri);
	free(mean);
	free(spread);
	free(support);
	free(img);
	return rc;
}

int take_background_load(const char *cmd, const char *video, const struct take_background *o, unsigned w,
			 unsigned h, struct trk_bg *bg, const char *save_path, int quiet)
{
	return load(cmd, video, o, w, h, bg, save_path, quiet, NULL);
}

int take_background_align(const char *cmd, const char *video, const struct take_background *o, unsigned w,
			  unsigned h, struct trk_bg *bg, const char *save_path, int quiet, struct trk_bgalign **aligner)
{
	*aligner = NULL;
	return load(cmd, video, o, w, h, bg, save_path, quiet, aligner);
}

int init_box_parse(const char *cmd, const char *spec, double box[4])
{
	if (sscanf(spec, "%lf,%lf,%lf,%lf", &box[0], &box[1], &box[2], &box[3]) != 4 ||
	    !(box[2] - box[0] >= 8 && box[3] - box[1] >= 8 && box[0] >= 0 && box[1] >= 0))
		return cli_usage_error(cmd, "--init-box %s: expected X0,Y0,X1,Y1 pixels, at least 8 apart", spec);
	return 0;
}

int init_box_camera(const char *cmd, const double box[4], const struct trk_capsule *caps, int n_caps,
		    const struct mo_xform *world, unsigned w, unsigned h, struct trk_camera *cam)
{
	uint8_t *mask = xcalloc((size_t)w * h, 1);
	int r;

	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++)
			mask[(size_t)y * w + x] = x >= box[0] && x <= box[2] && y >= box[1] && y <= box[3];
	r = body_fit_camera(caps, n_caps, world, mask, w, h, cam);
	free(mask);
	if (r) {
		fprintf(stderr, "mocap %s: --init-box outside the %ux%u frame\n", cmd, w, h);
		return -1;
	}
	return 0;
}
