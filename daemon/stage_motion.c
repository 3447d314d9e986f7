/* SPDX-License-Identifier: MIT */
/* stage_motion: the tracking stages available until the body tracker lands: global image
 * motion between consecutive frames (tracker/'s affine tracker), and none at all. */
#include "daemon/stages.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "tracker/tracker.h"

struct motion_state {
	struct trk_affine *trk;
	struct stage_config cfg;
	bool have_template;
};

static int motion_create(const struct stage_config *cfg, void **state)
{
	struct motion_state *s = xcalloc(1, sizeof(*s));
	/* A robust fit: the dancer moves against the room, and the room is what "global" means. */
	struct trk_affine_config ac = { .width = cfg->width, .height = cfg->height, .robust_k = 20 };
	int err = trk_affine_create(&ac, &s->trk);

	if (err) {
		free(s);
		return err;
	}
	s->cfg = *cfg;
	*state = s;
	return 0;
}

static void motion_reset(void *state)
{
	((struct motion_state *)state)->have_template = false;
}

static int motion_frame(void *state, const struct frame *f, struct stage_result *res)
{
	struct motion_state *s = state;
	struct trk_affine_result ar;
	int err;

	if (f->width != s->cfg.width || f->height != s->cfg.height)
		return -EINVAL;
	if (f->flags & FRAME_GAP)
		s->have_template = false;
	if (s->have_template) {
		memset(res->phi, 0, sizeof(res->phi));
		err = trk_affine_track(s->trk, f, res->phi, &ar);
		if (!err) {
			res->have_motion = true;
			res->motion_status = trk_status_name(ar.status);
			res->rms_residual = ar.rms_residual;
			res->quality = ar.status == TRK_CONVERGED ? 1.0 : 0.0;
		}
	}
	/* Each frame becomes the next one's template: motion is frame to frame. */
	err = trk_affine_set_template(s->trk, f, NULL, 0);
	s->have_template = err == 0;
	return 0;
}

static void motion_destroy(void *state)
{
	struct motion_state *s = state;

	if (!s)
		return;
	trk_affine_destroy(s->trk);
	free(s);
}

const struct tracking_stage stage_global_motion = {
	.name = "global-motion",
	.body = false,
	.create = motion_create,
	.reset = motion_reset,
	.frame = motion_frame,
	.destroy = motion_destroy,
};

static int none_create(const struct stage_config *cfg, void **state)
{
	(void)cfg;
	*state = NULL;
	return 0;
}

static void none_reset(void *state)
{
	(void)state;
}

static int none_frame(void *state, const struct frame *f, struct stage_result *res)
{
	(void)state, (void)f, (void)res;
	return 0;
}

static void none_destroy(void *state)
{
	(void)state;
}

const struct tracking_stage stage_none = {
	.name = "none",
	.body = false,
	.create = none_create,
	.reset = none_reset,
	.frame = none_frame,
	.destroy = none_destroy,
};
