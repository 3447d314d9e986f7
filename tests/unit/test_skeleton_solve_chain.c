/* SPDX-License-Identifier: MIT */
/* skel_chain_solve: offsets from the tracker's chain motions with free offset channels, on the
 * tracker tests' rendered leg (tests/lib/leglib) turned 40 degrees about the vertical: from a
 * skeleton whose thigh is 20 % too long and shin 20 % too short, the knee's offset (the thigh)
 * comes back; a knee that never bends is refused with the prior's offset kept. */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "motion/rot.h"
#include "render/render.h"
#include "tests/check.h"
#include "tests/lib/leglib.h"

#define N 16
#define W 320
#define H 240

static double norm3(const double v[3])
{
	return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* Channel values of frame f: thigh Z X Y (abduction, flexion, the fixed 40 degree turn), knee X. */
static void pose(struct mo_motion *m, int f, int bend)
{
	double *v = mo_frame(m, (size_t)f), s = (double)f / (N - 1);
	v[0] = 8 * sin(2.5 * s);
	v[1] = -10 - 25 * s;
	v[2] = 40;
	v[3] = bend ? 5 + 55 * s : 20;
}

int main(void)
{
	struct mo_motion *m = test_leg_skeleton(false, N), *still = test_leg_skeleton(false, N);
	struct rnd_camera rc;
	struct trk_camera cam = { 0 };
	struct rnd_body *rb, *pb;
	struct rnd_renderer *rr;
	struct rnd_look look;
	static uint8_t img[N][W * H];
	struct frame fr[N];
	const struct frame *fp[N];
	struct trk_bg *bg;
	int nj = m->n_joints, knee = mo_find_joint(m, "LeftLeg"), hip = mo_find_joint(m, "LeftUpLeg");

	for (int f = 0; f < N; f++) {
		pose(m, f, 1);
		pose(still, f, 0);
	}
	test_leg_camera(W, H, &rc, &cam);
	CHECK(rnd_body_create(m, 0, NULL, &rb) == 0);
	rnd_look_default(&look);
	look.texture = RND_TEX_NOISE;
	look.contrast = 0.6;
	look.seed = 7;
	CHECK(rnd_renderer_create(rb, &look, W, H, &rr) == 0);
	CHECK(trk_bg_create(W, H, &bg) == 0);
	trk_bg_set_flat(bg, look.bg_level);

	struct mo_motion *prior = mo_motion_clone(m);
	for (int i = 0; i < 3; i++) {
		prior->joints[knee].offset[i] *= 1.2;
		prior->joints[knee + 1].offset[i] *= 0.8;
	}
	CHECK(rnd_body_create(prior, 0, NULL, &pb) == 0);
	struct trk_capsule *caps = calloc((size_t)pb->n_segments, sizeof(*caps));
	for (int i = 0; i < pb->n_segments; i++) {
		caps[i].joint = pb->seg[i].joint;
		memcpy(caps[i].a, pb->seg[i].a, sizeof(caps->a));
		memcpy(caps[i].b, pb->seg[i].b, sizeof(caps->b));
		caps[i].radius = pb->seg[i].radius;
	}
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	struct skel_chain_fit *fits = calloc((size_t)nj, sizeof(*fits));
	struct skel_chain_config cfg = {
		.track = { .width = W, .height = H, .iterations = 8, .prior = 1e-3, .scale_prior = 1e6,
			   .silhouette = 1, .coverage = 0.3 },
		.bg = bg,
		.reset = getenv("CHAIN_RESET") ? atoi(getenv("CHAIN_RESET")) : 0,
		.consecutive = getenv("CHAIN_CONSECUTIVE") ? atoi(getenv("CHAIN_CONSECUTIVE")) : 0,
		.all_at_once = getenv("CHAIN_ALL") ? atoi(getenv("CHAIN_ALL")) : 0,
		.passes = getenv("CHAIN_PASSES") ? (unsigned)atoi(getenv("CHAIN_PASSES")) : 0,
	};

	for (int pass = 0; pass < 2; pass++) {
		struct mo_motion *mm = pass ? still : m;
		for (int f = 0; f < N; f++) {
			struct rnd_sample smp = { .world = world };
			struct rnd_exposure ex = { .gain = 1, .frame_key = (uint64_t)f };
			mo_fk(mm, mo_frame(mm, (size_t)f), world);
			rnd_render_image(rr, &rc, &smp, 1, &ex, img[f]);
			fr[f] = (struct frame){ .luma = img[f], .width = W, .height = H, .stride = W };
			fp[f] = &fr[f];
		}
		struct mo_motion *solved = NULL;
		int r = skel_chain_solve(&cfg, fp, N, prior, mo_frame(mm, 0), &cam, caps, pb->n_segments, fits, NULL, &solved);
		for (int k = 0; k < nj; k++) {
			double d[3];
			for (int i = 0; i < 3; i++)
				d[i] = fits[k].offset[i] - mm->joints[k].offset[i];
			fprintf(stderr, "%s %-10s %-12s free %d cond %.3f pairs %2d rot %6.1f rms %.4f step %.4f px %4zu |e| %.4f err %.3f (prior %.3f) axis conf %.3f\n",
				pass ? "still" : "bend ", m->joints[k].name, skel_status_name(fits[k].status), fits[k].q_free,
				fits[k].conditioning, fits[k].pairs, fits[k].rotation_deg, fits[k].rms_residual, fits[k].rms_step,
				fits[k].pixels, fits[k].last_e, norm3(d),
				hypot(hypot(fits[k].prior_offset[0] - mm->joints[k].offset[0], fits[k].prior_offset[1] - mm->joints[k].offset[1]),
				      fits[k].prior_offset[2] - mm->joints[k].offset[2]), fits[k].axis_confidence);
		}
		CHECK(solved != NULL);
		if (pass == 1) {
			/* a knee that never bends: refused, the prior's offset kept exactly */
			CHECK(fits[knee].status == SKEL_NO_MOTION);
			CHECK(memcmp(solved->joints[knee].offset, prior->joints[knee].offset, sizeof(double) * 3) == 0);
			(void)r;
			mo_motion_destroy(solved);
			break;
		}
		CHECK(r == 0);
		CHECK(fits[knee].status == SKEL_SOLVED);
		double len = norm3(solved->joints[knee].offset), len0 = norm3(m->joints[knee].offset);
		double err[3];
		for (int i = 0; i < 3; i++)
			err[i] = solved->joints[knee].offset[i] - m->joints[knee].offset[i];
		fprintf(stderr, "thigh %.3f (true %.3f, prior %.3f), offset error %.3f\n", len, len0,
			norm3(prior->joints[knee].offset), norm3(err));
		/* the knee's hinge axis: its X axis turned by the thigh at frame 0 */
		double ax[3], x[3] = { 1, 0, 0 };
		mo_fk(m, mo_frame(m, 0), world);
		mo_mat_vec(world[hip].r, x, ax);
		double c = fabs(ax[0] * fits[knee].axis[0] + ax[1] * fits[knee].axis[1] + ax[2] * fits[knee].axis[2]);
		fprintf(stderr, "knee axis error %.2f deg\n", acos(fmin(1, c)) * 180 / M_PI);
		CHECK(fabs(len / len0 - 1) < 0.05);
		mo_motion_destroy(solved);
	}
	free(fits);
	free(world);
	free(caps);
	trk_bg_destroy(bg);
	rnd_renderer_destroy(rr);
	rnd_body_destroy(rb);
	rnd_body_destroy(pb);
	mo_motion_destroy(prior);
	mo_motion_destroy(m);
	mo_motion_destroy(still);
	return 0;
}
