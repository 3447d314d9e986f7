/* SPDX-License-Identifier: MIT */
/* trk_support, trk_track: support maps agree with the renderer's labels, and the image-driven
 * chain tracker follows a textured leg, rendered here by render/, over 10 frames.
 *
 * The clip: a leg (pelvis, thigh, shin) seen from the side by a scaled orthographic camera at
 * 320x240, noise-textured (the tracker is gradient based), the hip swinging forward and the
 * knee bending. The tracker gets the renderer's own capsules and the true pose of frame 0 only;
 * everything after comes from the images. Truth is the channel values the frames were rendered
 * from. */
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
#define FRAMES 11

/* Channels: 0-2 LeftUpLeg Z X Y, 3 LeftLeg X. */
static struct mo_motion *make_leg(void)
{
	struct mo_motion *m = test_leg_skeleton(false, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f);

		v[0] = 2.0;                      /* a slight splay, held */
		v[1] = -10.0 - 2.5 * (double)f;  /* hip flexes forward 25 degrees */
		v[2] = 0;
		v[3] = 5.0 + 2.0 * (double)f;    /* knee bends 20 degrees */
	}
	return m;
}

struct track_ctx {
	const struct mo_motion *m;
	const struct test_leg_clip *clip;
	double ambient, worst[4];
	int steps;
};

/* Per step: the status, and each channel's largest error (degrees) so far; before the start
 * a step is refused, after the last one a frame of the wrong size. */
static void check_step(void *ctx, struct trk_track *tt, size_t f, const struct trk_track_result *res,
		       const double *values, const struct trk_camera *est)
{
	struct track_ctx *c = ctx;
	struct frame fr = { .width = W, .height = H, .stride = W, .luma = c->clip->frames + (size_t)W * H };
	const double *truth = f < FRAMES ? mo_frame(c->m, f) : NULL;
	double v[4];
	struct trk_camera cam = { 0 }; /* focal 0: scaled orthographic unless set */

	if (!res) {
		if (f > 0)
			fr.width = W / 2;
		CHECK(trk_track_step(tt, &fr, v, &cam, &(struct trk_track_result){ 0 }) == (f ? -EINVAL : -ENODATA));
		return;
	}
	fprintf(stderr, "ambient %.1f frame %2zu: %-9s it %2u rms %.2f q %.2f px %zu  hip x %.3f (%.3f) "
		"knee %.3f (%.3f) hip z %.3f y %.3f scale %.4f\n", c->ambient, f, trk_status_name(res->status),
		res->iterations, res->rms_residual, res->quality, res->pixels, values[1], truth[1], values[3],
		truth[3], values[0], values[2], est->scale / c->clip->tc.scale);
	CHECK(res->status == TRK_CONVERGED || res->status == TRK_MAX_ITERATIONS);
	c->steps++;
	for (int k = 0; k < 4; k++)
		c->worst[k] = fmax(c->worst[k], fabs(values[k] - truth[k]));
}

/* Renders the clip with the given ambient share (1: no shading, so brightness constancy holds
 * exactly but for noise-free texture resampling) and tracks it from frame 0's true pose.
 * worst gets each channel's largest error (degrees). */
static void track_clip(struct mo_motion *m, double ambient, double worst[4])
{
	struct test_leg_clip clip;
	struct trk_track_config cfg = { 0 };
	struct track_ctx c = { .m = m, .clip = &clip, .ambient = ambient };

	test_leg_clip_render(m, W, H, ambient, &clip);
	test_leg_track(m, &clip, &cfg, check_step, &c);
	CHECK(c.steps == FRAMES - 1); /* every frame seen: worst is not vacuous */
	fprintf(stderr, "ambient %.1f: largest errors over %d frames: hip z %.3f, hip x %.3f, hip y %.3f, "
		"knee x %.3f deg\n", ambient, FRAMES - 1, c.worst[0], c.worst[1], c.worst[2], c.worst[3]);
	memcpy(worst, c.worst, sizeof(c.worst));
	test_leg_clip_free(&clip);
}

int main(void)
{
	struct mo_motion *m = make_leg();
	struct test_leg_clip clip;
	struct rnd_look look;
	struct rnd_renderer *rr;
	struct mo_xform world[4];
	static uint8_t labels[W * H], mine[W * H];
	static float depth[W * H], mydepth[W * H];
	double worst[4];

	test_leg_clip_render(m, W, H, -1, &clip);
	const struct trk_capsule *caps = clip.caps;
	const struct trk_camera tc = clip.tc;
	int n_caps = clip.n_caps;

	rnd_look_default(&look);
	CHECK(rnd_renderer_create(clip.rb, &look, W, H, &rr) == 0);

	/* Support map of frame 5 against the renderer's labels and depth. */
	mo_fk(m, mo_frame(m, 5), world);
	rnd_render_labels(rr, &clip.rc, world, labels, depth);
	trk_support_render(caps, n_caps, world, &tc, W, H, mine, mydepth);
	size_t body = 0, differ = 0;
	double worst_depth = 0, z0 = 0;
	int z0_set = 0;

	for (size_t k = 0; k < (size_t)W * H; k++) {
		body += labels[k] != 0;
		differ += labels[k] != mine[k];
		if (labels[k] && labels[k] == mine[k]) {
			/* Depth origins differ by a constant (the renderer's is the eye plane). */
			double d = mydepth[k] / tc.scale - depth[k];

			if (!z0_set) {
				z0 = d;
				z0_set = 1;
			}
			worst_depth = fmax(worst_depth, fabs(d - z0));
		}
	}
	fprintf(stderr, "support: %zu body pixels, %zu labels differ, depth gap %.2g units\n", body, differ,
		worst_depth);
	CHECK(body > 2000);
	/* Both cast rays at pixel centres through the same capsules: only pixels whose centre
	 * lies within rounding of a silhouette may differ (measured: none). */
	CHECK(differ <= body / 200);
	CHECK(worst_depth < 1e-4); /* float depths of values about 60 units */
	rnd_renderer_destroy(rr);

	/* Without shading brightness constancy holds: measured errors 0.04 (hip) and 0.16 (knee)
	 * degrees after 10 frames of 2-2.5 degree steps. A tracker that stood still would be 2
	 * degrees off at frame 1, one with a sign or unit error far more. */
	track_clip(m, 1.0, worst);
	CHECK(worst[1] < 0.3);
	CHECK(worst[3] < 0.3);
	/* Out-of-plane splay and the twist about the thigh are weakly seen by this camera. */
	CHECK(worst[0] < 2);
	CHECK(worst[2] < 2);
	/* With Lambert shading (the renderer's default) the limb's brightness changes as it turns
	 * under the light, which eq 2.1 does not model: the track drifts by about 0.04 degrees a
	 * frame (measured 0.23 hip, 0.42 knee after 10 frames). */
	track_clip(m, 0.3, worst);
	CHECK(worst[1] < 0.6);
	CHECK(worst[3] < 0.6);
	CHECK(worst[0] < 2);
	CHECK(worst[2] < 2);

	test_leg_clip_free(&clip);
	mo_motion_destroy(m);
	return 0;
}
