/* SPDX-License-Identifier: MIT */
/* trk_track's reference bank (cfg.reference_bank): on a leg that swings again and again between
 * two poses far apart, the views taken into the bank on the first swing hold the track in every
 * later one, where the start frame's appearance is a poor match and a single reference pulls the
 * track off, and where keyframes taken again and again (reference_refresh) pass their errors on.
 *
 * The clip: tests/lib/leglib's rendered leg (320x240, scaled orthographic, seen from the side,
 * the renderer's shading), the thigh turning 60 degrees towards the camera while the hip flexes
 * and the knee bends, and back, five times; the tracker's capsules are 15 % fatter than the
 * renderer's (a model error the frame-to-frame track accumulates). */
#include "tracker/tracker.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "tests/lib/leglib.h"

#define W 320
#define H 240
#define PERIOD 30
#define SWINGS 5
#define FRAMES (SWINGS * PERIOD + 1)

/* Channels: 0-2 LeftUpLeg Z X Y, 3 LeftLeg X. The Z rotation turns the leg towards the camera
 * (out of the image plane), 20 -> 80 degrees: starting at 20 keeps clear of the sign ambiguity
 * of an out-of-plane turn near 0 under the orthographic camera. */
static struct mo_motion *make_leg(void)
{
	struct mo_motion *m = test_leg_skeleton(false, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f), a = 0.5 * (1 - cos(2 * M_PI * (double)f / PERIOD));

		v[0] = 20.0 + 60.0 * a;
		v[1] = -10.0 - 10.0 * a;
		v[2] = 0;
		v[3] = 20.0 + 25.0 * a;
	}
	return m;
}

struct run {
	double reference, refresh;
	unsigned bank;
	double later, far, swing[SWINGS]; /* mean max-channel error (deg) over swings 2.., at their
					   * far poses, and per swing */
	int keyframes;
	unsigned entries;
};

struct ctx {
	const struct mo_motion *m;
	struct run *r;
	double sum, far;
	int n, n_far;
};

static void on_step(void *vctx, struct trk_track *tt, size_t f, const struct trk_track_result *res,
		    const double *values, const struct trk_camera *est)
{
	struct ctx *c = vctx;
	double e = 0;

	(void)tt;
	(void)est;
	if (!res)
		return;
	CHECK(res->status == TRK_CONVERGED || res->status == TRK_MAX_ITERATIONS);
	for (int k = 0; k < 4; k++)
		e = fmax(e, fabs(values[k] - mo_frame(c->m, f)[k]));
	c->r->keyframes += res->keyframe;
	c->r->entries = res->bank_entries;
	c->r->swing[(f - 1) / PERIOD] += e / PERIOD;
	if (getenv("BANK_VERBOSE"))
		fprintf(stderr, "  bank %u reference %g refresh %g frame %zu: error %.3f, quality %.2f, bank rows %.2f%s\n",
			c->r->bank, c->r->reference, c->r->refresh, f, e, res->quality, res->reference_quality,
			res->keyframe ? ", keyframe" : "");
	if (f > PERIOD) {
		c->sum += e;
		c->n++;
		if (f % PERIOD == PERIOD / 2) {
			c->far += e;
			c->n_far++;
		}
	}
}

static void track(const struct mo_motion *m, const struct test_leg_clip *clip, struct run *r)
{
	struct test_leg_clip fat = *clip;
	struct trk_track_config cfg = { .reference = r->reference, .reference_refresh = r->refresh,
					.reference_bank = r->bank };
	struct ctx c = { .m = m, .r = r };

	for (int i = 0; i < fat.n_caps; i++)
		fat.caps[i].radius *= 1.15;
	test_leg_track(m, &fat, &cfg, on_step, &c);
	r->later = c.sum / c.n;
	r->far = c.far / c.n_far;
	fprintf(stderr, "reference %g, refresh %g, bank %u: swings 2-%d mean error %.3f deg, at the far pose %.3f deg;"
		" %d keyframes, %u entries; per swing", r->reference, r->refresh, r->bank, SWINGS, r->later, r->far,
		r->keyframes, r->entries);
	for (int i = 0; i < SWINGS; i++)
		fprintf(stderr, " %.3f", r->swing[i]);
	fprintf(stderr, "\n");
}

int main(void)
{
	struct mo_motion *m = make_leg();
	struct test_leg_clip clip;
	struct run off = { 0 }, single = { .reference = 1 }, refresh = { .reference = 1, .refresh = 20 };
	struct run bank = { .reference = 1, .bank = 8 };

	test_leg_clip_render(m, W, H, -1, &clip);
	track(m, &clip, &off);
	track(m, &clip, &single);
	track(m, &clip, &refresh);
	track(m, &clip, &bank);
	CHECK(off.keyframes == 0 && single.keyframes == 0 && off.entries == 0 && refresh.entries == 0);
	/* The bank: the start frame and the views the turn takes past 20 degrees from every
	 * entry on the first swing (measured 3 entries), bounded by reference_bank. */
	CHECK(bank.entries >= 2 && bank.entries <= 8);
	CHECK(bank.keyframes == (int)bank.entries - 1);
	/* Against the single reference (measured 1.11 against 5.32 deg over swings 2-5, 1.95
	 * against 7.64 at the far pose): under half. */
	CHECK(bank.later < 0.5 * single.later);
	CHECK(bank.far < 0.5 * single.far);
	/* Bounded: the last swing no worse than the second (measured equal to 1e-3: the anchored
	 * track runs the same course every swing), while the frame-to-frame track grows. */
	CHECK(bank.swing[SWINGS - 1] < 1.1 * bank.swing[1]);
	CHECK(off.swing[SWINGS - 1] > off.swing[1]);
	/* Keyframes taken again and again pass their errors on (measured last swing 1.64 against
	 * the bank's 1.11 deg). */
	CHECK(refresh.swing[SWINGS - 1] > bank.swing[SWINGS - 1]);
	test_leg_clip_free(&clip);
	mo_motion_destroy(m);
	return 0;
}
