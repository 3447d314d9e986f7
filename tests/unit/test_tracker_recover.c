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

static uint8_t frames[FRAMES][W * H];

int main(void)
{
	struct mo_motion *m = make_leg();
	struct rnd_body *rb;
	struct rnd_look look;
	struct rnd_renderer *rr;
	struct rnd_camera rc;
	struct trk_camera tc, est;
	struct mo_xform world[4];
	struct trk_capsule caps[8];
	struct trk_body *tb;
	struct trk_track *tt;
	struct trk_bg *bg;
	struct frame fr = { .width = W, .height = H, .stride = W };
	struct trk_track_config cfg = { .width = W, .height = H, .silhouette = 1, .coverage = 0.3 };
	double values[7];
	int n_caps, lost_at = -1;

	CHECK(rnd_body_create(m, 0, NULL, &rb) == 0);
	CHECK(rb->n_segments <= 8);
	n_caps = rb->n_segments;
	for (int i = 0; i < n_caps; i++) {
		caps[i].joint = rb->seg[i].joint;
		memcpy(caps[i].a, rb->seg[i].a, sizeof(caps[i].a));
		memcpy(caps[i].b, rb->seg[i].b, sizeof(caps[i].b));
		caps[i].radius = rb->seg[i].radius;
	}
	rnd_look_default(&look);
	look.seed = 7;
	CHECK(rnd_renderer_create(rb, &look, W, H, &rr) == 0);
	test_leg_camera(W, H, &rc, &tc);
	for (size_t f = 0; f < FRAMES; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .frame_key = f };

		mo_fk(m, mo_frame(m, f), world);
		rnd_render_image(rr, &rc, &smp, 1, &ex, frames[f]);
	}
	CHECK(trk_body_create(m, &tb) == 0);
	CHECK(trk_track_create(&cfg, tb, caps, n_caps, &tt) == 0);
	CHECK(trk_bg_create(W, H, &bg) == 0);
	CHECK(trk_track_set_background(tt, bg) == -EINVAL); /* no frame in the model yet */
	trk_bg_set_flat(bg, look.bg_level);
	CHECK(trk_track_set_background(tt, bg) == 0);
	fr.luma = frames[0];
	CHECK(trk_track_start(tt, &fr, mo_frame(m, 0), &tc) == 0);
	for (size_t f = 1; f < FRAMES; f++) {
		struct trk_track_result res;
		const double *truth = mo_frame(m, f);

		fr.luma = frames[f];
		CHECK(trk_track_step(tt, &fr, values, &est, &res) == 0);
		fprintf(stderr, "frame %zu: %-14s iou %.2f lost %d recovered %d  z %.3f (%.3f) hip x %.3f (%.3f) "
			"knee %.3f (%.3f) thigh quality %.2f\n", f, trk_status_name(res.status), res.iou, res.lost,
			res.recovered, values[2], truth[2], values[4], truth[4], values[6], truth[6],
			trk_track_segment_quality(tt, 1));
		CHECK(res.foreground > 1000);
		if (f < JUMP) {
			/* Measured 0.9-0.95 and joint angles within 0.5 degree: the silhouette rows
			 * agree with the texture on a clean render. */
			CHECK(res.iou > 0.85 && !res.lost && !res.recovered);
			CHECK(fabs(values[4] - truth[4]) < 1.5);
			CHECK(fabs(values[6] - truth[6]) < 1.5);
			CHECK(trk_track_segment_quality(tt, 1) > 0.9);
		} else if (f == JUMP) {
			/* 66 px in one frame: far beyond the pyramid and the silhouette's cut-off. The
			 * step ends with the model off the leg, which the IoU reports; the last good
			 * pose moved with the foreground's centroid puts it back: the root's z must
			 * come within 0.5 unit (5 px) of the jump. */
			lost_at = (int)f;
			CHECK(res.lost && res.recovered);
			CHECK(fabs(values[2] - truth[2]) < 0.5);
		} else {
			/* Tracking goes on from the recovered pose. */
			CHECK(!res.lost);
			CHECK(fabs(values[2] - truth[2]) < 0.5);
			CHECK(fabs(values[4] - truth[4]) < 3);
			CHECK(fabs(values[6] - truth[6]) < 3);
		}
	}
	CHECK(lost_at == JUMP);
	CHECK(trk_track_segment_quality(tt, 99) == -1);
	trk_track_destroy(tt);
	trk_bg_destroy(bg);
	trk_body_destroy(tb);
	rnd_renderer_destroy(rr);
	rnd_body_destroy(rb);
	mo_motion_destroy(m);
	return 0;
}
