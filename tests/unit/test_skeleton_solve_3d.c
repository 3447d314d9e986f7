/* SPDX-License-Identifier: MIT */
/* skel_solve3d_solve: the 3D image side on the tracker tests' rendered leg (tests/lib/leglib),
 * turned 40 degrees about the vertical so the knee's axis is neither in the image plane nor
 * along the view: from a skeleton whose thigh is 20 % too long, 12 frames of a bending knee
 * and a swinging thigh give the knee back where the true skeleton has it, its axis, and the
 * thigh's length; one frame pair, and a knee that never bends, are reported unsolvable. */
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

#define N 12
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
	v[0] = 8 * sin(2.5 * s);      /* thigh Z: a swing out of the image plane */
	v[1] = -10 - 25 * s;          /* thigh X: flexion */
	v[2] = 40;                    /* thigh Y: the leg turned towards the camera */
	v[3] = bend ? 5 + 55 * s : 20; /* knee X */
}

int main(void)
{
	struct mo_motion *m = test_leg_skeleton(false, N), *still = test_leg_skeleton(false, N);
	struct rnd_camera rc;
	struct trk_camera cam = { 0 }; /* focal 0: scaled orthographic unless set */
	struct rnd_body *rb, *pb;
	struct rnd_renderer *rr;
	struct rnd_look look;
	static uint8_t img[N][W * H];
	struct frame fr[N];
	const struct frame *fp[N];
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

	/* the prior: the thigh 20 % long, the shin 20 % short */
	struct mo_motion *prior = mo_motion_clone(m);
	for (int i = 0; i < 3; i++) {
		prior->joints[knee].offset[i] *= 1.2;
		prior->joints[knee + 1].offset[i] *= 0.8;
	}
	CHECK(rnd_body_create(prior, 0, NULL, &pb) == 0);
	struct trk_capsule *caps = calloc((size_t)pb->n_segments, sizeof(*caps));
	body_capsules(pb, 1, caps, pb->n_segments);
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	struct skel_joint3d *fits = calloc((size_t)nj, sizeof(*fits));
	struct skel_solve3d *sv;
	struct skel_solve3d_config cfg = { .width = W, .height = H };
	CHECK(skel_solve3d_create(&cfg, &sv) == 0);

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
		if (pass == 1) {
			/* a knee that never bends: nothing to factor, the prior's place kept */
			int rc2 = skel_solve3d_solve(sv, fp, N, prior, mo_frame(m, 0), &cam, caps, pb->n_segments,
						     fits, NULL);
			CHECK(rc2 == 0 || rc2 == -ENODATA);
			CHECK(fits[knee].status != SKEL_SOLVED);
			CHECK(memcmp(fits[knee].pos, fits[knee].prior_pos, sizeof(fits[knee].pos)) == 0);
			break;
		}
		/* one frame pair: no rank to check, every joint unsolvable */
		CHECK(skel_solve3d_solve(sv, fp, 1, prior, mo_frame(m, 0), &cam, caps, pb->n_segments, fits, NULL) ==
		      -EINVAL);
		CHECK(skel_solve3d_solve(sv, fp, 2, prior, mo_frame(m, 0), &cam, caps, pb->n_segments, fits, NULL) ==
		      -ENODATA);
		CHECK(fits[knee].status == SKEL_TOO_FEW_FRAMES);

		struct mo_motion *solved = NULL;
		int rc1 = skel_solve3d_solve(sv, fp, N, prior, mo_frame(m, 0), &cam, caps, pb->n_segments, fits,
					     &solved);
		mo_fk(m, mo_frame(m, 0), world);
		for (int k = 0; k < nj; k++) {
			double d[3], d0[3];
			for (int i = 0; i < 3; i++) {
				d[i] = (fits[k].pos[i] - world[k].t[i]) * cam.scale;
				d0[i] = (fits[k].prior_pos[i] - world[k].t[i]) * cam.scale;
			}
			fprintf(stderr, "%-10s %-12s %s conf %.4f px %4zu rms %5.2f error %6.2f px (prior %6.2f)\n",
				m->joints[k].name, skel_status_name(fits[k].status), fits[k].ball ? "ball " : "hinge",
				fits[k].hinge.confidence, fits[k].pixels, fits[k].rms_residual, norm3(d), norm3(d0));
		}
		CHECK(rc1 == 0);
		CHECK(fits[knee].status == SKEL_SOLVED && !fits[knee].ball);
		CHECK(fits[knee].parent_segment == hip);
		/* the knee's image position: the prior is 8 * 0.2 * 11 = 17.6 px off. Measured 2.3 px
		 * (the planar side reaches 0.2-0.6 px on its figure; here the segments' turns out of
		 * the image plane are weakly seen and damped, and the depths are the prior's
		 * capsules'): 3 px, a sixth of the prior's error */
		double err[3], dist2d;
		for (int i = 0; i < 3; i++)
			err[i] = (fits[knee].pos[i] - world[knee].t[i]) * cam.scale;
		{
			double a[2], b[2];
			trk_camera_project(&cam, fits[knee].pos, a, NULL);
			trk_camera_project(&cam, world[knee].t, b, NULL);
			dist2d = hypot(a[0] - b[0], a[1] - b[1]);
		}
		fprintf(stderr, "knee: 3D error %.2f px, image %.2f px\n", norm3(err), dist2d);
		/* the axis: the knee's X axis turned by the thigh at frame 0. Measured 4.8 degrees
		 * (the goal is 5); 8 leaves room for the damping's rounding across CPUs
		 * without passing an axis the fit got wrong (the prior gives none: 0.1 damping gave
		 * 12) */
		double ax[3], x[3] = { 1, 0, 0 };
		mo_mat_vec(world[hip].r, x, ax);
		double c = fabs(ax[0] * fits[knee].axis[0] + ax[1] * fits[knee].axis[1] + ax[2] * fits[knee].axis[2]);
		fprintf(stderr, "knee axis error %.2f deg\n", acos(fmin(1, c)) * 180 / M_PI);
		CHECK(acos(fmin(1, c)) * 180 / M_PI < 8);
		/* the thigh's length in the solved skeleton: within 5 % (the goal; the prior
		 * is 20 % off). The hip itself is not solved here (the pelvis stub has too few
		 * pixels), so the length error is the knee's along the bone: measured 0.4 %. */
		CHECK(solved != NULL);
		double len = norm3(solved->joints[knee].offset), len0 = norm3(m->joints[knee].offset);
		fprintf(stderr, "thigh %.3f (true %.3f, prior %.3f)\n", len, len0, norm3(prior->joints[knee].offset));
		CHECK(fabs(len / len0 - 1) < 0.05);
		CHECK(dist2d < 3);
		mo_motion_destroy(solved);
	}
	skel_solve3d_destroy(sv);
	free(fits);
	free(world);
	free(caps);
	rnd_renderer_destroy(rr);
	rnd_body_destroy(rb);
	rnd_body_destroy(pb);
	mo_motion_destroy(prior);
	mo_motion_destroy(m);
	mo_motion_destroy(still);
	return 0;
}
