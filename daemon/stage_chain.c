/* SPDX-License-Identifier: MIT */
/* stage_chain: the body-tracking stage, tracker/'s kinematic-chain tracker on every frame the
 * tracking thread pops. Everything is made in create (per frame size); frame() only calls
 * trk_track_start/step, which do not allocate. */
#include "daemon/stages.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "daemon/body_init.h"
#include "tracker/tracker.h"

struct chain_state {
	const struct body_model *bm;
	struct trk_track *tt;
	struct trk_camera cam;
	double *values;
	struct mo_xform *world;
	float (*uv)[2];           /* joints in frame pixels, for the window */
	unsigned width, height;
	bool started;
};

static int chain_create(const struct stage_config *cfg, void **state)
{
	struct chain_state *s;
	/* The settings `mocap track` defaults to: 8 iterations a level, a light pull towards the
	 * previous pose, the camera scale held (a dancer at a constant distance). */
	struct trk_track_config tc = { .width = cfg->width, .height = cfg->height, .iterations = 8,
				       .prior = 1e-3, .scale_prior = 1e6 };
	int err;

	if (!cfg->model)
		return -ENOENT;
	s = xcalloc(1, sizeof(*s));
	s->bm = cfg->model;
	s->width = cfg->width, s->height = cfg->height;
	if ((err = trk_track_create(&tc, s->bm->body, s->bm->caps, s->bm->n_caps, &s->tt))) {
		free(s);
		return err;
	}
	s->values = xcalloc((size_t)s->bm->skel->n_channels + 1, sizeof(double));
	s->world = xcalloc((size_t)s->bm->skel->n_joints, sizeof(*s->world));
	s->uv = xcalloc((size_t)s->bm->skel->n_joints, sizeof(*s->uv));
	*state = s;
	return 0;
}

static void chain_reset(void *state)
{
	((struct chain_state *)state)->started = false;
}

static int chain_frame(void *state, const struct frame *f, struct stage_result *res)
{
	struct chain_state *s = state;
	struct trk_track_result tr;
	int err;

	if (f->width != s->width || f->height != s->height)
		return -EINVAL;
	if (f->flags & FRAME_GAP)
		s->started = false;
	if (!s->started) {
		/* The known pose of this frame (a replay clip's truth at its sequence number, or
		 * the configured skeleton frame) until automatic initialization lands. */
		body_model_start_pose(s->bm, f->sequence, s->values);
		mo_fk(s->bm->skel, s->values, s->world);
		body_model_camera(s->bm, s->world[0].t, f->width, f->height, &s->cam);
		if ((err = trk_track_start(s->tt, f, s->values, &s->cam)))
			return err;
		s->started = true;
		res->pose_status = "start";
		res->quality = 1;
	} else {
		if ((err = trk_track_step(s->tt, f, s->values, &s->cam, &tr)))
			return err;
		res->pose_status = trk_status_name(tr.status);
		res->quality = tr.quality;
		res->iterations = tr.iterations;
		res->pose_rms = tr.rms_residual;
	}
	res->have_pose = true;
	res->pose = s->values;
	/* Where the model's joints are in the picture: the same camera the tracker used. */
	mo_fk(s->bm->skel, s->values, s->world);
	for (int j = 0; j < s->bm->skel->n_joints; j++) {
		double uv[2];

		trk_camera_project(&s->cam, s->world[j].t, uv, NULL);
		s->uv[j][0] = (float)uv[0], s->uv[j][1] = (float)uv[1];
	}
	res->joints_2d = (const float (*)[2])s->uv;
	return 0;
}

static const struct mo_motion *chain_skeleton(void *state)
{
	return ((struct chain_state *)state)->bm->skel;
}

static void chain_destroy(void *state)
{
	struct chain_state *s = state;

	if (!s)
		return;
	trk_track_destroy(s->tt);
	free(s->values);
	free(s->world);
	free(s->uv);
	free(s);
}

const struct tracking_stage stage_kinematic_chain = {
	.name = "kinematic-chain",
	.body = true,
	.create = chain_create,
	.reset = chain_reset,
	.frame = chain_frame,
	.skeleton = chain_skeleton,
	.destroy = chain_destroy,
};
