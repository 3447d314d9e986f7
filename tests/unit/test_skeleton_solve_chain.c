/* SPDX-License-Identifier: MIT */
/* skel_chain_solve: offsets from the tracker's chain motions with free offset channels, on the
 * tracker tests' rendered leg (tests/lib/leglib) turned 40 degrees about the vertical: from a
 * skeleton whose thigh is 20 % too long and shin 20 % too short, the knee's offset (the thigh)
 * comes back from the rows; a knee that never bends is refused with the prior's offset kept;
 * the length search brings thigh and shin back and leaves the (right) hip alone, with its
 * first sweeps at half size (the default) and with every sweep at full size. */
#include "skeleton_solve/skeleton_solve.h"
#include "skeleton_solve/body_setup.h"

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
	body_capsules(pb, 1, caps, pb->n_segments);
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	struct skel_chain_fit *fits = calloc((size_t)nj, sizeof(*fits));
	struct skel_chain_config cfg = {
		.track = { .width = W, .height = H, .iterations = 8, .prior = 1e-3, .scale_prior = 1e6,
			   .silhouette = 1, .coverage = 0.3 },
		.bg = bg,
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
		fprintf(stderr, "hip offset error %.3f %.3f %.3f\n", fits[hip].offset[0] - mm->joints[hip].offset[0],
			fits[hip].offset[1] - mm->joints[hip].offset[1], fits[hip].offset[2] - mm->joints[hip].offset[2]);
		CHECK(solved != NULL);
		if (pass == 0) {
			/* the hip is not perturbed; the pairs still move it, mostly in depth (along
			 * the camera's x, which orthography hides: measured 0.26) and 0.17 units
			 * (1.9 px) in the image: 0.3 units, a fifth of the thigh's prior error */
			CHECK(fits[hip].status != SKEL_SOLVED ||
			      hypot(fits[hip].offset[1] - mm->joints[hip].offset[1], fits[hip].offset[2] - mm->joints[hip].offset[2]) < 0.3);
		}
		if (pass == 1) {
			/* a knee that never bends: refused, the prior's offset kept exactly */
			CHECK(fits[knee].status == SKEL_NO_MOTION);
			CHECK(memcmp(solved->joints[knee].offset, prior->joints[knee].offset, sizeof(double) * 3) == 0);
			(void)r;
			mo_motion_destroy(solved);
			break;
		}
		CHECK(r == 0);
		/* one frame pair is refused as input (the rows need 2 pairs at least) */
		CHECK(skel_chain_solve(&cfg, fp, 2, prior, mo_frame(m, 0), &cam, caps, pb->n_segments, fits, NULL, NULL) == -EINVAL);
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
		/* the bend axis (the plane the shin sweeps relative to the thigh): with one rotation
		 * channel the knee can only bend about that axis, so whatever the tracking error
		 * the plane is exact; this checks the computation (frames, parent, world at frame
		 * 0), not the tracker. Measured 0.000 deg, planarity 1.0000, the shin turning by 49 deg. */
		double cb = fabs(ax[0] * fits[knee].bend_axis[0] + ax[1] * fits[knee].bend_axis[1] +
				 ax[2] * fits[knee].bend_axis[2]);
		fprintf(stderr, "knee bend axis error %.3f deg, planarity %.4f, bend %.1f deg\n", acos(fmin(1, cb)) * 180 / M_PI,
			fits[knee].bend_confidence, fits[knee].bend_deg);
		CHECK(acos(fmin(1, cb)) * 180 / M_PI < 0.1 && fits[knee].bend_confidence > 0.99 && fits[knee].bend_deg > 30);
		/* the thigh within 5 % (the goal; the prior is 20 % off): measured 1.0 %
		 * (8.08 against 8.00) */
		CHECK(fabs(len / len0 - 1) < 0.05);
		mo_motion_destroy(solved);

		/* the length search on the same frames: the plain tracker's IoU over the clip as the
		 * objective, thigh and shin (the End Site below the knee) scaled in turn */
		struct skel_chain_config scfg = cfg;
		struct skel_chain_summary sum;
		scfg.method = SKEL_CHAIN_SEARCH;
		CHECK(skel_chain_solve(&scfg, fp, N, prior, mo_frame(m, 0), &cam, caps, pb->n_segments, fits, &sum, &solved) == 0);
		double thigh = norm3(solved->joints[knee].offset) / len0, shin = norm3(solved->joints[knee + 1].offset) / norm3(m->joints[knee + 1].offset);
		fprintf(stderr, "search: thigh %.3f shin %.3f of the truth (prior 1.2, 0.8), IoU %.4f -> %.4f, %d runs (%d coarse)\n",
			thigh, shin, sum.fit_prior, sum.fit_solved, sum.evaluations, sum.evaluations_coarse);
		/* defaults: 4 sweeps (steps 10, 5, 2.5, 1.25 %), the first 3 on the half-size view
		 * (frames, camera, background halved: 160x120 here), the last at full size. Measured
		 * thigh 1.000, shin 1.004, IoU 0.79 -> 0.97, hip 0.981. The hip (pelvis to hip joint,
		 * right in the prior) may be moved too (0.916 with the old full-size default: the
		 * search trading the short stub against the thigh for a better IoU, a known weakness
		 * of an IoU objective, see the doc): it must at least stay closer than the prior's
		 * other bones (20 %), within one first step (10 %). */
		CHECK(fabs(thigh - 1) < 0.05 && fabs(shin - 1) < 0.05);
		CHECK(sum.fit_solved > sum.fit_prior);
		CHECK(sum.evaluations_coarse > 0 && sum.evaluations_coarse < sum.evaluations);
		double hipl = norm3(solved->joints[hip].offset) / norm3(m->joints[hip].offset);
		fprintf(stderr, "search: hip %.3f of the truth\n", hipl);
		CHECK(fabs(hipl - 1) < 0.1);

		/* the same search with every sweep at full size (the old default: 3 sweeps): the
		 * lengths within the 5 % too, no try on the half view */
		struct skel_chain_config fcfg = scfg;
		struct skel_chain_summary fsum;
		struct mo_motion *full = NULL;
		fcfg.search_full_size = 1;
		fcfg.search_sweeps = 3;
		CHECK(skel_chain_solve(&fcfg, fp, N, prior, mo_frame(m, 0), &cam, caps, pb->n_segments, fits, &fsum, &full) == 0);
		double fthigh = norm3(full->joints[knee].offset) / len0,
		       fshin = norm3(full->joints[knee + 1].offset) / norm3(m->joints[knee + 1].offset);
		fprintf(stderr, "full-size search: thigh %.3f shin %.3f, IoU %.4f -> %.4f, %d runs (%d coarse)\n", fthigh,
			fshin, fsum.fit_prior, fsum.fit_solved, fsum.evaluations, fsum.evaluations_coarse);
		/* measured: thigh 1.026, shin 0.991, IoU 0.79 -> 0.95 */
		CHECK(fabs(fthigh - 1) < 0.05 && fabs(fshin - 1) < 0.05);
		CHECK(fsum.evaluations_coarse == 0 && fsum.evaluations > 0);
		CHECK(fsum.fit_prior == sum.fit_prior && fsum.fit_solved > fsum.fit_prior);
		mo_motion_destroy(full);

		/* the appliance's call on the same settings: the same offsets (deterministic), the
		 * thigh's capsule ending at the solved knee, a body the tracker can take */
		struct skel_take take;
		CHECK(skel_solve_take_chain(&scfg, fp, N, prior, mo_frame(m, 0), &cam, caps, pb->n_segments, &take) == 0);
		CHECK(take.n_solved >= 2 && take.body != NULL && take.n_caps == pb->n_segments);
		for (int k = 0; k < nj; k++)
			CHECK(memcmp(take.skel->joints[k].offset, solved->joints[k].offset, sizeof(double) * 3) == 0);
		int ends = 0;
		for (int ci = 0; ci < take.n_caps; ci++)
			if (take.caps[ci].joint == hip)
				ends += memcmp(take.caps[ci].b, solved->joints[knee].offset, sizeof(double) * 3) == 0 ||
					memcmp(take.caps[ci].a, solved->joints[knee].offset, sizeof(double) * 3) == 0;
		CHECK(ends >= 1);
		skel_take_release(&take);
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
