/* SPDX-License-Identifier: MIT */
/* body_init: the skeleton, capsules, camera and starting pose a body tracker needs. */
#include "daemon/body_init.h"

#include <errno.h>
#include <fnmatch.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "motion/rot.h"

/* mocap track's default held channels (cli/cmd_track.c): joints named *HipJoint or
 * *Shoulder with every channel zero, here in every start pose, since the tracker restarts
 * from other truth frames after a gap and a held rotation can only be held at 0. */
static void hold_rule(struct body_model *bm)
{
	size_t len = 0;

	bm->held[0] = 0;
	for (int j = 0; j < bm->skel->n_joints; j++) {
		const struct mo_joint *jt = &bm->skel->joints[j];
		size_t frames = bm->truth ? bm->truth->n_frames : 1;
		bool zero = jt->n_channels > 0;

		if (fnmatch("*HipJoint", jt->name, 0) && fnmatch("*Shoulder", jt->name, 0))
			continue;
		for (size_t f = 0; f < frames && zero; f++) {
			const double *v = bm->truth
				? bm->truth->channels + f * (size_t)bm->truth->n_channels
				: mo_frame(bm->skel, bm->init_frame);

			for (int c = 0; c < jt->n_channels; c++)
				zero &= v[jt->first_channel + c] == 0;
		}
		if (zero && len + strlen(jt->name) + 2 < sizeof(bm->held))
			len += (size_t)snprintf(bm->held + len, sizeof(bm->held) - len, "%s%s", len ? "," : "",
						jt->name);
	}
}

int body_model_load(const char *skel_path, const char *truth_path, const char *camera_path,
		    double radius_scale, size_t init_frame, struct body_model *bm, char *why, size_t why_len)
{
	struct rnd_body *rb = NULL;
	int err;

	memset(bm, 0, sizeof(*bm));
	if (!skel_path || !*skel_path) {
		snprintf(why, why_len, "no skeleton (body_init=SKEL.bvh)");
		return -ENOENT;
	}
	if ((!truth_path || !*truth_path) && (!camera_path || !*camera_path)) {
		snprintf(why, why_len, "no camera (body_truth=T.json or body_camera=C.json)");
		return -ENOENT;
	}
	snprintf(bm->skel_path, sizeof(bm->skel_path), "%s", skel_path);
	if ((err = mo_bvh_read(skel_path, NULL, &bm->skel))) {
		snprintf(why, why_len, "%s: cannot read the skeleton: %s", skel_path, strerror(-err));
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
	bm->camera = bm->camfile ? &bm->camfile->camera : &bm->truth->camera;
	if (init_frame >= bm->skel->n_frames && !bm->truth) {
		snprintf(why, why_len, "%s: no frame %zu to start from (%zu frames)", skel_path, init_frame,
			 bm->skel->n_frames);
		err = -EINVAL;
		goto fail;
	}
	bm->init_frame = init_frame;
	if ((err = rnd_body_create(bm->skel, bm->truth ? 0 : init_frame, NULL, &rb))) {
		snprintf(why, why_len, "%s: cannot make the body's capsules: %s", skel_path, strerror(-err));
		goto fail;
	}
	/* The support map's labels are 8-bit: at most 254 capsules. */
	bm->caps = xcalloc((size_t)rb->n_segments + 1, sizeof(*bm->caps));
	for (int i = 0; i < rb->n_segments && bm->n_caps < 254; i++, bm->n_caps++) {
		bm->caps[bm->n_caps].joint = rb->seg[i].joint;
		memcpy(bm->caps[bm->n_caps].a, rb->seg[i].a, sizeof(bm->caps->a));
		memcpy(bm->caps[bm->n_caps].b, rb->seg[i].b, sizeof(bm->caps->b));
		bm->caps[bm->n_caps].radius = rb->seg[i].radius * radius_scale;
	}
	rnd_body_destroy(rb);
	hold_rule(bm);
	bm->map = xcalloc((size_t)bm->skel->n_channels + 1, sizeof(*bm->map));
	double *pose = xcalloc((size_t)bm->skel->n_channels + 1, sizeof(double));

	body_model_start_pose(bm, 0, pose);
	err = trk_body_create_held(bm->skel, bm->held, pose, &bm->body, bm->map, &bm->n_free);
	free(pose);
	if (err) {
		snprintf(why, why_len, "%s: cannot build the kinematic chain (held: %s)", skel_path,
			 *bm->held ? bm->held : "none");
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
		       struct trk_camera *tc)
{
	const struct rnd_camera *rc = bm->camera;
	double k = rc->width ? (double)width / rc->width : 1;

	(void)height;
	rnd_camera_scaled_ortho(rc, x, tc->r, tc->t, &tc->scale);
	/* Pixel centres: x' + 0.5 = k (x + 0.5) when the image is resized by k. */
	tc->scale *= k;
	tc->cx = k * (rc->cx + 0.5) - 0.5;
	tc->cy = k * (rc->cy + 0.5) - 0.5;
}
