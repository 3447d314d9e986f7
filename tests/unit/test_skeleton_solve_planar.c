/* SPDX-License-Identifier: MIT */
/* skel_planar_solve: the thesis's planar experiment on the planar_hop fixture's figure and
 * camera, rendered here at 320x240 by render/: from a skeleton whose bones are 20 % too long
 * or too short, 10 frames give the hinged joints back where the true skeleton has them. */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "motion/rot.h"
#include "render/render.h"
#include "tests/check.h"

#define N 10

static int W = 320, H = 240;
static uint8_t *img[N];

static void to_trk_camera(const struct rnd_camera *rc, struct trk_camera *tc)
{
	memset(tc, 0, sizeof(*tc)); /* unset fields (focal 0) mean scaled orthographic */
	rnd_camera_scaled_ortho(rc, rc->pos, tc->r, tc->t, &tc->scale); /* orthographic: exact */
	tc->cx = rc->cx;
	tc->cy = rc->cy;
}

int main(void)
{
	const char *root = getenv("MOCAP_ROOT");
	char bvh[1024], shape[1024], truth_path[1024];
	struct mo_motion *m, *prior, *solved = NULL;
	struct rnd_truth *truth;
	struct rnd_body *rb, *prior_body;
	struct rnd_renderer *rr;
	struct rnd_look look;

	snprintf(bvh, sizeof(bvh), "%s/tests/fixtures/planar_hop.bvh", root ? root : ".");
	snprintf(shape, sizeof(shape), "%s/tests/fixtures/planar_hop.shape", root ? root : ".");
	snprintf(truth_path, sizeof(truth_path), "%s/tests/fixtures/planar_hop_320x240.truth.json",
		 root ? root : ".");
	CHECK(mo_bvh_read(bvh, NULL, &m) == 0);
	CHECK(rnd_truth_read(truth_path, &truth) == 0);
	CHECK(truth->camera.width == 320 && truth->camera.height == 240);
	if (getenv("SKEL_SCALE")) { /* a look at other sizes by hand; the test itself is 320x240 */
		int k = atoi(getenv("SKEL_SCALE"));
		W *= k;
		H *= k;
		truth->camera.width = (unsigned)W;
		truth->camera.height = (unsigned)H;
		truth->camera.scale_px *= k;
		truth->camera.cx = (truth->camera.cx + 0.5) * k - 0.5;
		truth->camera.cy = (truth->camera.cy + 0.5) * k - 0.5;
	}
	for (int f = 0; f < N; f++)
		img[f] = calloc((size_t)W * H, 1);
	CHECK(rnd_body_create(m, 0, shape, &rb) == 0);
	rnd_look_default(&look);
	look.texture = RND_TEX_NOISE;
	look.contrast = 0.6;
	look.seed = 3;
	CHECK(rnd_renderer_create(rb, &look, W, H, &rr) == 0);

	int nj = m->n_joints;
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	const struct frame *fp[N];
	struct frame fr[N];
	size_t first = 20; /* mid-hop: every leg joint turns */
	for (int f = 0; f < N; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .frame_key = (uint64_t)f };
		mo_fk(m, mo_frame(m, first + (size_t)f), world);
		rnd_render_image(rr, &truth->camera, &smp, 1, &ex, img[f]);
		fr[f] = (struct frame){ .luma = img[f], .width = W, .height = H, .stride = W };
		fp[f] = &fr[f];
	}
	/* the prior: bones alternately 20 % long and short */
	prior = mo_motion_clone(m);
	for (int k = 1, s = 0; k < nj; k++) {
		if (prior->joints[k].end_site)
			continue;
		double f = (s++ & 1) ? 0.8 : 1.2;
		for (int i = 0; i < 3; i++)
			prior->joints[k].offset[i] *= f;
	}
	CHECK(rnd_body_create(prior, first, shape, &prior_body) == 0);
	struct trk_capsule *caps = calloc((size_t)prior_body->n_segments, sizeof(*caps));
	for (int i = 0; i < prior_body->n_segments; i++) {
		caps[i].joint = prior_body->seg[i].joint;
		memcpy(caps[i].a, prior_body->seg[i].a, sizeof(caps->a));
		memcpy(caps[i].b, prior_body->seg[i].b, sizeof(caps->b));
		caps[i].radius = prior_body->seg[i].radius;
	}
	struct trk_camera cam;
	to_trk_camera(&truth->camera, &cam);

	struct skel_planar *sp;
	struct skel_planar_config cfg = { .width = W, .height = H };
	struct skel_joint_fit *fits = calloc((size_t)nj, sizeof(*fits));
	CHECK(skel_planar_create(&cfg, &sp) == 0);
	/* too few frames: refused */
	CHECK(skel_planar_solve(sp, fp, 2, prior, mo_frame(m, first), &cam, caps, prior_body->n_segments,
				fits, NULL) == -EINVAL);
	int rc = skel_planar_solve(sp, fp, N, prior, mo_frame(m, first), &cam, caps,
				   prior_body->n_segments, fits, &solved);
	CHECK(rc == 0);

	/* truth: the true skeleton at the same pose */
	mo_fk(m, mo_frame(m, first), world);
	int n_hinges = 0, tailtip = mo_find_joint(m, "TailTip");
	double worst = 0, sum = 0, sum_prior = 0;
	for (int k = 0; k < nj; k++) {
		double uv[2];
		trk_camera_project(&cam, world[k].t, uv, NULL);
		double e = hypot(fits[k].uv[0] - uv[0], fits[k].uv[1] - uv[1]);
		double e0 = hypot(fits[k].prior_uv[0] - uv[0], fits[k].prior_uv[1] - uv[1]);
		fprintf(stderr, "%-12s %-12s conf %.4f px %5zu rms %5.2f  error %6.2f px (prior %6.2f)\n",
			m->joints[k].name, skel_status_name(fits[k].status), fits[k].hinge.confidence,
			fits[k].pixels, fits[k].rms_residual, e, e0);
		/* an unsolved joint keeps the prior's place: never a made-up one */
		if (fits[k].status != SKEL_SOLVED) {
			CHECK(e == e0);
			continue;
		}
		CHECK(fits[k].parent_segment == m->joints[k].parent);
		n_hinges++;
		worst = fmax(worst, e);
		sum += e;
		sum_prior += e0;
	}
	fprintf(stderr, "solved %d joints: worst %.2f px, sum %.2f px (prior %.2f px)\n", n_hinges, worst,
		sum, sum_prior);
	/* Measured at 320x240 from 10 frames: knee 0.35 px (prior 4.7 px), tail tip 1.12 (6.5),
	 * thigh 0.58 (0.8), tail 0.34 (1.1); chest, arm and hand show too few pixels to be
	 * followed and the head's parent (the chest) none, so they stay at the prior, reported.
	 * (At 640x480 all five are within 0.8 px: bench/solve_bench.) The bounds leave room for
	 * other compilers' rounding, not for another outcome. */
	int knee = mo_find_joint(m, "Knee");
	CHECK(n_hinges >= 3);
	CHECK(fits[tailtip].status == SKEL_SOLVED && fits[knee].status == SKEL_SOLVED);
	CHECK(hypot(fits[tailtip].uv[0] - fits[tailtip].prior_uv[0],
		    fits[tailtip].uv[1] - fits[tailtip].prior_uv[1]) > 4.0); /* it did move */
	{
		double uv[2];
		trk_camera_project(&cam, world[knee].t, uv, NULL);
		CHECK(hypot(fits[knee].uv[0] - uv[0], fits[knee].uv[1] - uv[1]) < 1.0);
	}
	CHECK(worst < 1.5);
	CHECK(sum < 0.3 * sum_prior);
	/* the solved skeleton puts the tail tip where the fit says */
	CHECK(solved && solved->n_joints == nj);
	{
		struct mo_xform *w2 = calloc((size_t)nj, sizeof(*w2));
		double uv[2];
		mo_fk(solved, mo_frame(m, first), w2);
		trk_camera_project(&cam, w2[tailtip].t, uv, NULL);
		CHECK_NEAR(uv[0], fits[tailtip].uv[0], 1e-6); /* exact back-projection */
		CHECK_NEAR(uv[1], fits[tailtip].uv[1], 1e-6);
		free(w2);
	}

	skel_planar_destroy(sp);
	mo_motion_destroy(solved);
	free(fits);
	free(caps);
	free(world);
	rnd_body_destroy(prior_body);
	rnd_renderer_destroy(rr);
	rnd_body_destroy(rb);
	rnd_truth_destroy(truth);
	for (int f = 0; f < N; f++)
		free(img[f]);
	mo_motion_destroy(prior);
	mo_motion_destroy(m);
	return 0;
}
