/* SPDX-License-Identifier: MIT */
/* trk_track with a background: the silhouette rows keep a rendered leg on track, a jump the
 * frame-to-frame step cannot follow is detected as a lost frame, and the track recovers from
 * the last good pose moved with the foreground, without a restart.
 *
 * The clip: pelvis (free position), thigh (Z X Y) and shin (X), seen from the side by a scaled
 * orthographic camera at 320x240 over a flat background of 90 (render/'s default), noise
 * texture; the hip flexes and the knee bends 2-2.5 degrees a frame, and at frame 6 the whole
 * leg is displaced 6 units (66 px) along the image's x. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "render/render.h"
#include "tests/check.h"
#include "tests/lib/leglib.h"

#define W 320
#define H 240
#define FRAMES 10
#define JUMP 6

/* Channels: 0-2 Hips position, 3-5 LeftUpLeg Z X Y, 6 LeftLeg X. */
static struct mo_motion *make_leg(void)
{
	struct mo_motion *m = test_leg_skeleton(true, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f);

		v[2] = f >= JUMP ? -6.0 : 0; /* world z is the image's x for this camera */
		v[3] = 2.0;
		v[4] = -10.0 - 2.5 * (double)f;
		v[6] = 5.0 + 2.0 * (double)f;
	}
	return m;
}

struct recover_ctx {
	const struct mo_motion *m;
	int lost_at;
};

static void check_step(void *ctx, struct trk_track *tt, size_t f, const struct trk_track_result *res,
		       const double *values, const struct trk_camera *est)
{
	struct recover_ctx *c = ctx;
	const double *truth = f < FRAMES ? mo_frame(c->m, f) : NULL;

	(void)est;
	if (!res && f == 0) {
		struct trk_bg *empty;

		CHECK(trk_bg_create(W, H, &empty) == 0);
		CHECK(trk_track_set_background(tt, empty) == -EINVAL); /* no frame in the model yet */
		trk_bg_destroy(empty);
		return;
	}
	if (!res) {
		CHECK(trk_track_segment_quality(tt, 99) == -1);
		return;
	}
	fprintf(stderr, "frame %zu: %-14s iou %.2f lost %d recovered %d  z %.3f (%.3f) hip x %.3f (%.3f) "
		"knee %.3f (%.3f) thigh quality %.2f\n", f, trk_status_name(res->status), res->iou, res->lost,
		res->recovered, values[2], truth[2], values[4], truth[4], values[6], truth[6],
		trk_track_segment_quality(tt, 1));
	CHECK(res->foreground > 1000);
	if (f < JUMP) {
		/* Measured 0.9-0.95 and joint angles within 0.5 degree: the silhouette rows
		 * agree with the texture on a clean render. */
		CHECK(res->iou > 0.85 && !res->lost && !res->recovered);
		CHECK(fabs(values[4] - truth[4]) < 1.5);
		CHECK(fabs(values[6] - truth[6]) < 1.5);
		CHECK(trk_track_segment_quality(tt, 1) > 0.9);
	} else if (f == JUMP) {
		/* 66 px in one frame: far beyond the pyramid and the silhouette's cut-off. The
		 * step ends with the model off the leg, which the IoU reports; the last good
		 * pose moved with the foreground's centroid puts it back: the root's z must
		 * come within 0.5 unit (5 px) of the jump. */
		c->lost_at = (int)f;
		CHECK(res->lost && res->recovered);
		CHECK(fabs(values[2] - truth[2]) < 0.5);
	} else {
		/* Tracking goes on from the recovered pose. */
		CHECK(!res->lost);
		CHECK(fabs(values[2] - truth[2]) < 0.5);
		CHECK(fabs(values[4] - truth[4]) < 3);
		CHECK(fabs(values[6] - truth[6]) < 3);
	}
}

int main(void)
{
	struct mo_motion *m = make_leg();
	struct test_leg_clip clip;
	struct trk_track_config cfg = { .silhouette = 1, .coverage = 0.3 };
	struct recover_ctx c = { .m = m, .lost_at = -1 };

	test_leg_clip_render(m, W, H, -1, &clip);
	test_leg_track(m, &clip, &cfg, check_step, &c);
	CHECK(c.lost_at == JUMP);
	test_leg_clip_free(&clip);
	mo_motion_destroy(m);
	return 0;
}
