/* SPDX-License-Identifier: MIT */
/* trk_track's appearance anchor (cfg.reference): its rows are exact (at the true pose they do
 * not move the estimate, and from a wrong guess they bring it back), and on a leg swinging
 * back and forth they hold a track that frame-to-frame alone lets drift, also when the
 * reference is taken again (keyframes) as the leg turns away from it.
 *
 * The clip: tests/lib/leglib's rendered leg (hip and knee, 320x240, scaled orthographic),
 * the hip swinging 20 degrees either way and the knee bending with it, two periods, so the leg
 * keeps coming back to its start pose, where the reference applies fully. */
#include "tracker/tracker.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "tests/lib/leglib.h"

#define W 320
#define H 240
#define PERIOD 20
#define FRAMES (2 * PERIOD + 1)

/* Channels: 0-2 LeftUpLeg Z X Y, 3 LeftLeg X. */
static struct mo_motion *make_leg(void)
{
	struct mo_motion *m = test_leg_skeleton(false, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f), a = 2 * M_PI * (double)f / PERIOD;

		v[0] = 2.0;
		v[1] = -10.0 - 10.0 * sin(a);
		v[2] = 0;
		v[3] = 20.0 + 5.0 * (1 - cos(a));
	}
	return m;
}

struct tracker {
	struct trk_body *tb;
	struct trk_track *tt;
};

static void tracker_make(const struct mo_motion *m, const struct test_leg_clip *clip, double reference,
			 double refresh, const struct trk_capsule *caps, struct tracker *tr)
{
	struct trk_track_config cfg = { .width = W, .height = H, .reference = reference,
					.reference_refresh = refresh };

	CHECK(trk_body_create(m, &tr->tb) == 0);
	CHECK(trk_track_create(&cfg, tr->tb, caps, clip->n_caps, &tr->tt) == 0);
}

static void tracker_free(struct tracker *tr)
{
	trk_track_destroy(tr->tt);
	trk_body_destroy(tr->tb);
}

static struct frame clip_frame(const struct test_leg_clip *clip, size_t f)
{
	return (struct frame){ .width = W, .height = H, .stride = W, .luma = clip->frames + f * (size_t)W * H };
}

static double max_error(const double *v, const double *truth)
{
	double e = 0;

	for (int k = 0; k < 4; k++)
		e = fmax(e, fabs(v[k] - truth[k]));
	return e;
}

/* Without shading (ambient 1) a surface point keeps its brightness in every frame, so at the
 * true pose the reference rows' It is zero up to resampling. Weighted 100 times the
 * frame-to-frame rows they dominate the step: a wrong row would move the estimate. */
static void check_exact(const struct mo_motion *m)
{
	struct test_leg_clip clip;
	struct tracker tr;
	struct trk_camera cam;
	double v[4];

	test_leg_clip_render(m, W, H, 1.0, &clip);
	tracker_make(m, &clip, 100, 0, clip.caps, &tr);
	struct frame fr = clip_frame(&clip, 0);

	CHECK(trk_track_start(tr.tt, &fr, mo_frame(m, 0), &clip.tc) == 0);
	for (size_t f = 1; f <= 6; f++) {
		const double *truth = mo_frame(m, f);
		struct trk_track_result res;
		double guess[4];

		/* Odd frames start at the truth, even ones 3 degrees off on hip and knee. */
		memcpy(guess, truth, sizeof(guess));
		if (f % 2 == 0) {
			guess[1] += 3;
			guess[3] -= 3;
		}
		CHECK(trk_track_guess(tr.tt, guess, &clip.tc) == 0);
		fr = clip_frame(&clip, f);
		CHECK(trk_track_step(tr.tt, &fr, v, &cam, &res) == 0);
		CHECK(res.status == TRK_CONVERGED || res.status == TRK_MAX_ITERATIONS);
		fprintf(stderr, "exact, frame %zu (%s): %s it %u, error %.4f deg\n", f,
			f % 2 ? "from the truth" : "from 3 deg off", trk_status_name(res.status), res.iterations,
			max_error(v, truth));
		/* Measured: 0.02-0.05 deg; a sub-pixel resampling error of the rendered texture
		 * on a leg 180 px long is worth ~0.1 deg. */
		CHECK(max_error(v, truth) < 0.2);
	}
	tracker_free(&tr);
	test_leg_clip_free(&clip);
}

/* The shaded clip tracked with the tracker's capsules 15 % fatter than the renderer's (a
 * model error that the frame-to-frame track accumulates), with and without the reference;
 * errors in degrees, at the frames where the leg is back at its start pose and over all. */
static void track_drift(const struct mo_motion *m, const struct test_leg_clip *clip, double reference,
			double refresh, double *mean, double *at_start, int *keyframes)
{
	struct trk_capsule caps[TEST_LEG_MAX_CAPS];
	struct tracker tr;
	struct trk_camera cam;
	double v[4], sum = 0, back = 0;
	int n_back = 0;

	memcpy(caps, clip->caps, sizeof(caps));
	for (int i = 0; i < clip->n_caps; i++)
		caps[i].radius *= 1.15;
	tracker_make(m, clip, reference, refresh, caps, &tr);
	*keyframes = 0;
	struct frame fr = clip_frame(clip, 0);

	CHECK(trk_track_start(tr.tt, &fr, mo_frame(m, 0), &clip->tc) == 0);
	for (size_t f = 1; f < FRAMES; f++) {
		struct trk_track_result res;

		fr = clip_frame(clip, f);
		CHECK(trk_track_step(tr.tt, &fr, v, &cam, &res) == 0);
		double e = max_error(v, mo_frame(m, f));

		*keyframes += res.keyframe;
		if (getenv("REF_VERBOSE"))
			fprintf(stderr, "  ref %g frame %zu: %s err %.3f  v %.2f %.2f %.2f %.2f\n", reference, f, trk_status_name(res.status), e, v[0], v[1], v[2], v[3]);

		sum += e;
		if (f % PERIOD == 0) {
			back += e;
			n_back++;
		}
	}
	*mean = sum / (FRAMES - 1);
	*at_start = back / n_back;
	fprintf(stderr, "drift, reference %g, keyframe at %g deg: mean error %.3f deg, back at the start pose "
		"%.3f deg, %d keyframes\n", reference, refresh, *mean, *at_start, *keyframes);
	tracker_free(&tr);
}

int main(void)
{
	struct mo_motion *m = make_leg();
	struct test_leg_clip clip;
	double mean0, start0, mean1, start1, mean2, start2;
	int kf0, kf1, kf2;

	check_exact(m);

	test_leg_clip_render(m, W, H, -1, &clip);
	track_drift(m, &clip, 0, 0, &mean0, &start0, &kf0);
	track_drift(m, &clip, 1, 0, &mean1, &start1, &kf1);
	/* Keyframes: the hip swings 10 degrees either way, so at 8 degrees from the reference
	 * it is taken again several times a period (measured 8 in all). Each keyframe is taken
	 * at the estimate and keeps its error, so the track is worse than with the start frame
	 * kept (measured mean 0.73 deg), but it must stay better than frame-to-frame alone. */
	track_drift(m, &clip, 1, 8, &mean2, &start2, &kf2);
	CHECK(kf0 == 0 && kf1 == 0);
	CHECK(kf2 >= 2);
	CHECK(mean2 < mean0);
	/* The frame-to-frame track must drift for the comparison to mean anything. */
	CHECK(start0 > 0.5);
	CHECK(start1 < 0.5 * start0); /* measured 0.04 against 1.46 deg */
	CHECK(mean1 < 0.7 * mean0); /* measured 0.29 against 0.93 deg */
	test_leg_clip_free(&clip);
	mo_motion_destroy(m);
	return 0;
}
