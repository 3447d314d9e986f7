/* SPDX-License-Identifier: MIT */
/* body_setup: the skeleton, capsules, camera and starting pose a body tracker needs, one
 * implementation for the CLI's track and solve and for mocapd. */
#include "skeleton_solve/body_setup.h"

#include <errno.h>
#include <fnmatch.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "motion/rot.h"
#include "skeleton_solve/skeleton_solve.h"

/* mocap track's default held channels: joints named *HipJoint or *Shoulder (the CMU bones
 * that never move) with every channel zero in every pose the tracker may start from. */
static char *default_hold(const struct body_model *bm, bool restarts)
{
	size_t len = 0;
	char *held = xcalloc(1, 1);

	for (int j = 0; j < bm->skel->n_joints; j++) {
		const struct mo_joint *jt = &bm->skel->joints[j];
		size_t frames = bm->truth && restarts ? bm->truth->n_frames : 1;
		bool zero = jt->n_channels > 0;

		if (fnmatch("*HipJoint", jt->name, 0) && fnmatch("*Shoulder", jt->name, 0))
			continue;
		for (size_t f = 0; f < frames && zero; f++) {
			const double *v = !bm->truth ? mo_frame(bm->skel, bm->init_frame)
				: bm->truth->channels + (restarts ? f : bm->init_frame) * (size_t)bm->truth->n_channels;

			for (int c = 0; c < jt->n_channels; c++)
				zero &= v[jt->first_channel + c] == 0;
		}
		if (!zero)
			continue;
		held = xreallocarray(held, len + strlen(jt->name) + 2, 1);
		len += (size_t)sprintf(held + len, "%s%s", len ? "," : "", jt->name);
	}
	return held;
}

int body_model_load(const struct body_options *o, struct body_model *bm, char *why, size_t why_len)
{
	struct rnd_body *rb = NULL;
	const char *skel_path = o->skeleton, *truth_path = o->truth, *camera_path = o->camera;
	double rscale = o->radius_scale > 0 ? o->radius_scale : 1;
	int err;

	memset(bm, 0, sizeof(*bm));
	if (!skel_path || !*skel_path) {
		snprintf(why, why_len, "no skeleton (body_init=SKEL.bvh)");
		return -ENOENT;
	}
	if ((!truth_path || !*truth_path) && (!camera_path || !*camera_path) && !o->camera_later) {
		snprintf(why, why_len, "no camera (body_truth=T.json or body_camera=C.json)");
		return -ENOENT;
	}
	snprintf(bm->skel_path, sizeof(bm->skel_path), "%s", skel_path);
	if ((err = mo_bvh_read(skel_path, NULL, &bm->skel))) {
		snprintf(why, why_len, "%s: cannot read the skeleton: %s", skel_path, strerror(-err));
		goto fail;
	}
	/* Before the body and capsules are made, so both take the solved offsets. */
	if (o->solved && *o->solved && (err = skel_offsets_from_bvh(o->solved, bm->skel))) {
		snprintf(why, why_len, "%s: cannot use its offsets on %s: %s", o->solved, skel_path, strerror(-err));
		goto fail;
	}
	if (truth_path && *truth_path) {
		snprintf(bm->truth_path, sizeof(bm->truth_path), "%s", truth_path);
		if ((err = rnd_truth_read(truth_path, &bm->truth))) {
			snprintf(why, why_len, "%s: cannot read the truth file: %s", truth_path, strerror(-err));
			goto fail;
		}
		if (bm->truth->n_channels != bm->skel->n_channels || !bm->truth->n_frames) {
			snprintf(why, why_len, "%s: %d channels in %zu frames, but %s has %d channels", truth_path,
				 bm->truth->n_channels, bm->truth->n_frames, skel_path, bm->skel->n_channels);
			err = -EINVAL;
			goto fail;
		}
	}
	if (camera_path && *camera_path && (err = rnd_truth_read(camera_path, &bm->camfile))) {
		snprintf(why, why_len, "%s: cannot read the camera: %s", camera_path, strerror(-err));
		goto fail;
	}
	bm->camera = bm->camfile ? &bm->camfile->camera : bm->truth ? &bm->truth->camera : NULL;
	if (o->init_frame >= (bm->truth ? bm->truth->n_frames : bm->skel->n_frames)) {
		snprintf(why, why_len, "%s: no frame %zu to start from (%zu frames)", bm->truth ? truth_path : skel_path,
			 o->init_frame, bm->truth ? bm->truth->n_frames : bm->skel->n_frames);
		err = -EINVAL;
		goto fail;
	}
	bm->init_frame = o->init_frame;
	if ((err = rnd_body_create(bm->skel, bm->truth ? 0 : o->init_frame, o->shape, &rb))) {
		snprintf(why, why_len, "%s: cannot make the body's capsules%s%s: %s", skel_path,
			 o->shape ? " with " : "", o->shape ? o->shape : "", strerror(-err));
		goto fail;
	}
	/* The support map's labels are 8-bit: at most 254 capsules. */
	bm->caps = xcalloc((size_t)rb->n_segments + 1, sizeof(*bm->caps));
	bm->n_caps = body_capsules(rb, rscale, bm->caps, 254);
	rnd_body_destroy(rb);
	bm->held = o->hold ? xstrdup(o->hold) : default_hold(bm, o->restarts);
	bm->map = xcalloc((size_t)bm->skel->n_channels + 1, sizeof(*bm->map));
	if (o->no_chain)
		return 0;
	double *pose = xcalloc((size_t)bm->skel->n_channels + 1, sizeof(double));

	body_model_start_pose(bm, bm->init_frame, pose);
	err = trk_body_create_held(bm->skel, bm->held, pose, &bm->body, bm->map, &bm->n_free);
	free(pose);
	if (err) {
		snprintf(why, why_len, "%s: cannot hold the channels %s", skel_path, *bm->held ? bm->held : "(none)");
		goto fail;
	}
	return 0;
fail:
	body_model_destroy(bm);
	return err;
}

void body_model_destroy(struct body_model *bm)
{
	trk_body_destroy(bm->body);
	mo_motion_destroy(bm->skel);
	rnd_truth_destroy(bm->truth);
	rnd_truth_destroy(bm->camfile);
	free(bm->caps);
	free(bm->map);
	free(bm->held);
	memset(bm, 0, sizeof(*bm));
}

void body_model_start_pose(const struct body_model *bm, unsigned long long frame, double *values)
{
	const double *src = bm->truth
		? bm->truth->channels + (size_t)(frame % bm->truth->n_frames) * (size_t)bm->truth->n_channels
		: mo_frame(bm->skel, bm->init_frame);

	memcpy(values, src, (size_t)bm->skel->n_channels * sizeof(double));
}

void body_model_camera(const struct body_model *bm, const double x[3], unsigned width, unsigned height,
		       int exact, struct trk_camera *tc)
{
	const struct rnd_camera *rc = bm->camera;
	double k = rc->width ? (double)width / rc->width : 1;

	(void)height;
	memset(tc, 0, sizeof(*tc));
	if (exact)
		rnd_camera_exact(rc, x, tc->r, tc->t, &tc->scale, &tc->focal);
	else
		rnd_camera_scaled_ortho(rc, x, tc->r, tc->t, &tc->scale);
	/* Pixel centres: x' + 0.5 = k (x + 0.5) when the image is resized by k. */
	tc->scale *= k;
	tc->focal *= k;
	tc->cx = k * (rc->cx + 0.5) - 0.5;
	tc->cy = k * (rc->cy + 0.5) - 0.5;
}

int body_fit_camera(const struct trk_capsule *caps, int n_caps, const struct mo_xform *world, const uint8_t *fg,
		    unsigned w, unsigned h, struct trk_camera *cam)
{
	static const double r[9] = { 1, 0, 0, 0, -1, 0, 0, 0, -1 };
	double lo[2] = { INFINITY, INFINITY }, hi[2] = { -INFINITY, -INFINITY };
	long fx0 = w, fx1 = -1, fy0 = h, fy1 = -1;

	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++)
			if (fg[(size_t)y * w + x]) {
				fx0 = x < fx0 ? x : fx0;
				fx1 = (long)x > fx1 ? (long)x : fx1;
				fy0 = y < fy0 ? y : fy0;
				fy1 = (long)y > fy1 ? (long)y : fy1;
			}
	if (fy1 - fy0 < 8)
		return -ENODATA;
	for (int c = 0; c < n_caps; c++) {
		const struct mo_xform *wj = &world[caps[c].joint];
		const double *ends[2] = { caps[c].a, caps[c].b };

		for (int e = 0; e < 2; e++) {
			double p[3], q[3];

			mo_mat_vec(wj->r, ends[e], p);
			for (int i = 0; i < 3; i++)
				p[i] += wj->t[i];
			mo_mat_vec(r, p, q);
			for (int i = 0; i < 2; i++) {
				lo[i] = fmin(lo[i], q[i] - caps[c].radius);
				hi[i] = fmax(hi[i], q[i] + caps[c].radius);
			}
		}
	}
	memset(cam, 0, sizeof(*cam));
	memcpy(cam->r, r, sizeof(r));
	cam->cx = (w - 1) / 2.0;
	cam->cy = (h - 1) / 2.0;
	/* The box of pixel centres spans the silhouette less one pixel. */
	cam->scale = (double)(fy1 - fy0 + 1) / (hi[1] - lo[1]);
	cam->t[0] = ((fx0 + fx1) / 2.0 - cam->cx) / cam->scale - (lo[0] + hi[0]) / 2;
	cam->t[1] = ((fy0 + fy1) / 2.0 - cam->cy) / cam->scale - (lo[1] + hi[1]) / 2;
	return 0;
}

int body_capsules(const struct rnd_body *rb, double rscale, struct trk_capsule *caps, int max)
{
	int n = rb->n_segments < max ? rb->n_segments : max;

	for (int i = 0; i < n; i++) {
		caps[i].joint = rb->seg[i].joint;
		memcpy(caps[i].a, rb->seg[i].a, sizeof(caps->a));
		memcpy(caps[i].b, rb->seg[i].b, sizeof(caps->b));
		caps[i].radius = rb->seg[i].radius * rscale;
	}
	return n;
}
