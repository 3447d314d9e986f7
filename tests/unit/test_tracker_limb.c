/* SPDX-License-Identifier: MIT */
/* trk_track's per-limb re-detection (limb_search): a shin that jumps further in one frame than
 * the gradient, silhouette and coverage rows can follow is flagged lost while the rest of the
 * leg is fine, and the search over the hip and knee angles, scored on the foreground, puts it
 * back; the plain tracker leaves it off.
 *
 * The clip: the rendered leg of tests/lib/leglib.c (fixed pelvis, thigh Z X Y, shin X) at
 * 320x240 from the side over a flat background; the hip flexes 1 degree a frame and the knee
 * bends 2, and at frame JUMP the knee jumps KNEE_JUMP degrees more and stays there. */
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
#define FRAMES 14
#define JUMP 6
#define KNEE_JUMP 90.0

/* Channels: 0-2 LeftUpLeg Z X Y, 3 LeftLeg X. */
static struct mo_motion *make_leg(void)
{
	struct mo_motion *m = test_leg_skeleton(false, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f);

		v[0] = 2.0;
		v[1] = -10.0 - 1.0 * (double)f;
		v[3] = 10.0 + 2.0 * (double)f + (f >= JUMP ? KNEE_JUMP : 0);
	}
	return m;
}

struct limb_ctx {
	const struct mo_motion *m;
	int search;
	double knee_err[FRAMES], hip_err[FRAMES];
	unsigned lost[FRAMES], moved[FRAMES], whole_lost[FRAMES];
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
	c->hip_err[f] = fabs(values[1] - truth[1]);
	c->lost[f] = res->limbs_lost;
	c->moved[f] = res->limbs_redetected;
	c->whole_lost[f] = (unsigned)res->lost;
	fprintf(stderr, "search %d frame %2zu: iou %.2f lost %d rec %d  limbs lost %u moved %u  knee %7.2f (%7.2f) hip x %7.2f (%7.2f) shin quality %.2f\n",
		c->search, f, res->iou, res->lost, res->recovered, res->limbs_lost, res->limbs_redetected, values[3],
		truth[3], values[1], truth[1], trk_track_segment_quality(tt, 2));
}

int main(void)
{
	struct mo_motion *m = make_leg();
	struct test_leg_clip clip;
	struct limb_ctx plain = { .m = m, .search = 0 }, found = { .m = m, .search = 1 };
	struct trk_track_config cfg = { .silhouette = 1, .coverage = 0.3, .prior = 0.001 };

	test_leg_clip_render(m, W, H, -1, &clip);
	test_leg_track(m, &clip, &cfg, record, &plain);
	cfg.limb_search = 1;
	test_leg_track(m, &clip, &cfg, record, &found);

	for (size_t f = 1; f < JUMP; f++) {
		/* Before the jump both tracks are the same and close (measured under 1 degree): the
		 * search never fires on a leg that is on its image. */
		CHECK(found.lost[f] == 0 && found.moved[f] == 0);
		CHECK(plain.knee_err[f] < 2 && found.knee_err[f] < 2);
		CHECK(plain.knee_err[f] == found.knee_err[f]);
	}
	/* The jump: the plain tracker keeps the shin far off (its rows have no reach that far). */
	double plain_after = 0, found_after = 0;

	for (size_t f = JUMP + 1; f < FRAMES; f++) {
		plain_after = fmax(plain_after, plain.knee_err[f]);
		found_after = fmax(found_after, found.knee_err[f]);
	}
	fprintf(stderr, "max knee error after the jump frame: plain %.2f, limb search %.2f deg\n", plain_after,
		found_after);
	/* Measured: the plain tracker calls the frame lost, recovers to the last good pose (knee
	 * 20 degrees) and stays there, 92-106 degrees off. */
	CHECK(plain.knee_err[JUMP] > 20);
	CHECK(plain_after > 20);
	/* The search flags the shin's limb at the jump and moves it back within the frame
	 * (measured 3.8 degrees: its finest step is 40 / 32 degrees, and its pull towards the
	 * current angles holds it short on the flat top of the score). */
	CHECK(found.lost[JUMP] >= 1 && found.moved[JUMP] >= 1 && !found.whole_lost[JUMP]);
	CHECK(found.knee_err[JUMP] < 5);
	/* Afterwards the frame-to-frame rows follow it; their lag on the folded shin is 2-4 degrees
	 * (measured 3.5 at most), steady rather than growing. */
	CHECK(found_after < 5);
	CHECK(found.knee_err[FRAMES - 1] < 5);
	test_leg_clip_free(&clip);
	mo_motion_destroy(m);
	return 0;
}
