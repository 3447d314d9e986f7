/* SPDX-License-Identifier: MIT */
/* trk_track's limb search with the appearance check (limb_appearance): when a second limb's
 * pixels lie nearer than the lost limb's own, the rows pull the limb onto them, and on
 * foreground the silhouette-only search never flags it (the mask cannot tell whose pixels they
 * are); checked against the limb's start-frame appearance, the limb is flagged and the search
 * takes its own pixels instead.
 *
 * The clip: the rendered leg of tests/lib/leglib.c (fixed pelvis, thigh Z X Y, shin X) at
 * 320x240 from the side over a flat background, as in test_tracker_limb.c: the hip flexes 1
 * degree a frame and the knee bends 2, and at frame JUMP the knee jumps KNEE_JUMP degrees more.
 * From that frame on a second leg, with another noise texture and its knee at DISTRACT_KNEE
 * (between the leg's last pose and its jump), stands behind it: its shin is foreground the
 * model does not claim, nearer the lost shin's last angles than the true shin. */
#include "tracker/tracker.h"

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
#define KNEE_JUMP 65.0
#define DISTRACT_KNEE 50.0
#define AMBIENT -1.0

/* Channels: 0-2 LeftUpLeg Z X Y, 3 LeftLeg X. distract: the second leg's pose instead. */
static struct mo_motion *make_leg(int distract)
{
	struct mo_motion *m = test_leg_skeleton(false, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f);

		v[0] = 2.0;
		v[1] = -10.0 - 1.0 * (double)f;
		v[3] = distract ? DISTRACT_KNEE : 10.0 + 2.0 * (double)f + (f >= JUMP ? KNEE_JUMP : 0);
	}
	return m;
}

/* The second leg drawn behind the first from frame JUMP on: where the leg's render shows the
 * background, the second leg's render (noise seed 11, so its texture is not the leg's). */
static void add_distractor(struct test_leg_clip *clip)
{
	struct mo_motion *d = make_leg(1);
	struct rnd_body *rb;
	struct rnd_look look;
	struct rnd_renderer *rr;
	struct mo_xform *world = calloc((size_t)d->n_joints, sizeof(*world));
	size_t n = (size_t)W * H, differ = 0;
	uint8_t *img = malloc(n), bg = (uint8_t)lrint(clip->bg_level);

	CHECK(world != NULL && img != NULL);
	CHECK(rnd_body_create(d, 0, NULL, &rb) == 0);
	rnd_look_default(&look);
	look.seed = 11;
	if (AMBIENT >= 0)
		look.ambient = AMBIENT;
	CHECK(rnd_renderer_create(rb, &look, W, H, &rr) == 0);
	for (size_t f = JUMP; f < FRAMES; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .frame_key = f };
		uint8_t *fr = clip->frames + f * n;

		mo_fk(d, mo_frame(d, f), world);
		rnd_render_image(rr, &clip->rc, &smp, 1, &ex, img);
		for (size_t k = 0; k < n; k++)
			if (fr[k] == bg && img[k] != bg) {
				fr[k] = img[k];
				differ++;
			}
	}
	/* The second shin shows (about 600 pixels a frame at 11 px a unit). */
	CHECK(differ > 300 * (FRAMES - JUMP));
	rnd_renderer_destroy(rr);
	rnd_body_destroy(rb);
	mo_motion_destroy(d);
	free(world);
	free(img);
}

struct limb_ctx {
	const struct mo_motion *m;
	int appearance;
	double knee_err[FRAMES];
	unsigned lost[FRAMES], moved[FRAMES];
};

static void record(void *ctx, struct trk_track *tt, size_t f, const struct trk_track_result *res,
		   const double *values, const struct trk_camera *est)
{
	struct limb_ctx *c = ctx;

	(void)est;
	if (!res)
		return;
	const double *truth = mo_frame(c->m, f);

	c->knee_err[f] = fabs(values[3] - truth[3]);
	c->lost[f] = res->limbs_lost;
	c->moved[f] = res->limbs_redetected;
	fprintf(stderr, "appearance %d frame %2zu: iou %.2f lost %d rec %d  limbs lost %u moved %u  knee %7.2f (%7.2f) hip x %7.2f (%7.2f) shin quality %.2f\n",
		c->appearance, f, res->iou, res->lost, res->recovered, res->limbs_lost, res->limbs_redetected,
		values[3], truth[3], values[1], truth[1], trk_track_segment_quality(tt, 2));
}

int main(void)
{
	struct mo_motion *m = make_leg(0);
	struct test_leg_clip clip;
	struct limb_ctx mask = { .m = m, .appearance = 0 }, look = { .m = m, .appearance = 1 },
			refreshed = { .m = m, .appearance = 2 };
	struct trk_track_config cfg = { .silhouette = 1, .coverage = 0.3, .prior = 0.001, .limb_search = 1 };

	test_leg_clip_render(m, W, H, AMBIENT, &clip);
	add_distractor(&clip);
	test_leg_track(m, &clip, &cfg, record, &mask);
	cfg.limb_appearance = 1;
	test_leg_track(m, &clip, &cfg, record, &look);
	/* The same with the appearance taken again from every good frame (frames 1-5 here). */
	cfg.limb_appearance_refresh = 1;
	test_leg_track(m, &clip, &cfg, record, &refreshed);

	for (size_t f = 1; f < JUMP; f++) {
		/* Before the jump the appearance changes nothing: no limb is flagged, so both tracks
		 * are the same to the bit. */
		CHECK(look.lost[f] == 0 && look.moved[f] == 0);
		CHECK(mask.knee_err[f] == look.knee_err[f]);
	}
	/* The jump: the frame-to-frame, silhouette and coverage rows pull the shin onto the second
	 * shin, the nearest foreground the model does not claim (measured: knee 41 degrees against
	 * 87), and stay there. On foreground, the silhouette-only search never flags it. */
	double mask_after = INFINITY, look_after = 0;

	for (size_t f = JUMP; f < FRAMES; f++) {
		mask_after = fmin(mask_after, mask.knee_err[f]);
		look_after = fmax(look_after, look.knee_err[f]);
		CHECK(mask.moved[f] == 0);
	}
	fprintf(stderr, "knee error from the jump on: silhouette only at least %.2f, with the appearance at most %.2f deg\n",
		mask_after, look_after);
	CHECK(mask_after > 30);
	/* With the appearance the shin is flagged (it looks unlike its start frame there) and the
	 * search puts it back on its own pixels within the frame (measured 0.7 degrees off; the
	 * search's finest step is 1.25), and the rows follow it from there (measured under 0.7). */
	CHECK(look.lost[JUMP] >= 1 && look.moved[JUMP] >= 1);
	CHECK(look.knee_err[JUMP] < 3);
	CHECK(look_after < 3);
	/* With the appearance of frame 5 instead of frame 0 it finds the shin the same way
	 * (measured 0.69 degrees off at the jump, as above). */
	CHECK(refreshed.moved[JUMP] >= 1 && refreshed.knee_err[JUMP] < 3);
	test_leg_clip_free(&clip);
	mo_motion_destroy(m);
	return 0;
}
