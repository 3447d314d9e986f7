/* SPDX-License-Identifier: MIT */
/* skel_offsets_by_name and skel_solve_take: a solved skeleton's offsets reach the tracker's
 * skeleton by joint name (End Sites too, nothing on a mismatch), and the appliance's one call
 * solves the planar hop figure's joints from 10 frames (320x240) and hands back a skeleton,
 * body and capsules the tracker starts with; a take with no motion falls back to the prior. */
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
#define W 320
#define H 240

static uint8_t *img[N];

static void to_trk_camera(const struct rnd_camera *rc, struct trk_camera *tc)
{
	memset(tc, 0, sizeof(*tc)); /* unset fields (focal 0) mean scaled orthographic */
	rnd_camera_scaled_ortho(rc, rc->pos, tc->r, tc->t, &tc->scale); /* orthographic: exact */
	tc->cx = rc->cx;
	tc->cy = rc->cy;
}

static void check_offsets_by_name(const struct mo_motion *m, const struct mo_motion *prior)
{
	struct mo_motion *dst = mo_motion_clone(prior), *other = mo_motion_clone(m);
	int nj = m->n_joints, knee = mo_find_joint(m, "Knee");

	CHECK(skel_offsets_by_name(dst, m, "true") == nj);
	for (int k = 0; k < nj; k++) {
		/* copied exactly, End Sites included; channels untouched */
		CHECK(!memcmp(dst->joints[k].offset, m->joints[k].offset, sizeof(m->joints[k].offset)));
		CHECK(dst->joints[k].n_channels == prior->joints[k].n_channels);
	}
	/* another hierarchy (a joint renamed): refused, dst left as it was */
	mo_motion_destroy(dst);
	dst = mo_motion_clone(prior);
	free(other->joints[knee].name);
	other->joints[knee].name = strdup("Kneecap");
	CHECK(skel_offsets_by_name(dst, other, "other") == -EINVAL);
	for (int k = 0; k < nj; k++)
		CHECK(!memcmp(dst->joints[k].offset, prior->joints[k].offset, sizeof(m->joints[k].offset)));
	CHECK(skel_offsets_by_name(NULL, m, NULL) == -EINVAL);
	mo_motion_destroy(dst);
	mo_motion_destroy(other);
}

int main(void)
{
	const char *root = getenv("MOCAP_ROOT");
	char bvh[1024], shape[1024], truth_path[1024];
	struct mo_motion *m, *prior;
	struct rnd_truth *truth;
	struct rnd_body *rb, *prior_body;
	struct rnd_renderer *rr;
	struct rnd_look look;
	static const char hold[] = "Pelvis.Xrotation,Pelvis.Yrotation";

	snprintf(bvh, sizeof(bvh), "%s/tests/fixtures/planar_hop.bvh", root ? root : ".");
	snprintf(shape, sizeof(shape), "%s/tests/fixtures/planar_hop.shape", root ? root : ".");
	snprintf(truth_path, sizeof(truth_path), "%s/tests/fixtures/planar_hop_320x240.truth.json",
		 root ? root : ".");
	CHECK(mo_bvh_read(bvh, NULL, &m) == 0);
	CHECK(rnd_truth_read(truth_path, &truth) == 0);
	CHECK(truth->camera.width == W && truth->camera.height == H);
	for (int f = 0; f < N; f++)
		img[f] = calloc((size_t)W * H, 1);
	CHECK(rnd_body_create(m, 0, shape, &rb) == 0);
	rnd_look_default(&look);
	look.texture = RND_TEX_NOISE;
	look.contrast = 0.6;
	look.seed = 3;
	CHECK(rnd_renderer_create(rb, &look, W, H, &rr) == 0);

	int nj = m->n_joints, nc = m->n_channels;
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
	prior = mo_motion_clone(m);
	for (int k = 1, s = 0; k < nj; k++) {
		if (prior->joints[k].end_site)
			continue;
		double f = (s++ & 1) ? 0.8 : 1.2;
		for (int i = 0; i < 3; i++)
			prior->joints[k].offset[i] *= f;
	}
	check_offsets_by_name(m, prior);

	CHECK(rnd_body_create(prior, first, shape, &prior_body) == 0);
	int n_caps = prior_body->n_segments;
	struct trk_capsule *caps = calloc((size_t)n_caps, sizeof(*caps));
	for (int i = 0; i < n_caps; i++) {
		caps[i].joint = prior_body->seg[i].joint;
		memcpy(caps[i].a, prior_body->seg[i].a, sizeof(caps->a));
		memcpy(caps[i].b, prior_body->seg[i].b, sizeof(caps->b));
		caps[i].radius = prior_body->seg[i].radius;
	}
	struct trk_camera cam;
	to_trk_camera(&truth->camera, &cam);
	struct skel_planar *sp;
	struct skel_planar_config cfg = { .width = W, .height = H };
	CHECK(skel_planar_create(&cfg, &sp) == 0);
	const double *values0 = mo_frame(m, first);

	struct skel_take take;
	CHECK(skel_solve_take(sp, fp, N, prior, values0, &cam, caps, n_caps, hold, &take) == 0);
	/* Measured: 4 joints solved here (test_skeleton_solve_planar checks where they land) */
	int n_solved = 0, knee = mo_find_joint(m, "Knee"), tailtip = mo_find_joint(m, "TailTip");
	for (int k = 0; k < nj; k++)
		n_solved += take.fits[k].status == SKEL_SOLVED;
	CHECK(take.n_solved == n_solved && n_solved >= 3);
	CHECK(take.fits[knee].status == SKEL_SOLVED && take.fits[tailtip].status == SKEL_SOLVED);
	CHECK(take.skel && take.skel->n_joints == nj && take.skel->n_frames == 1);
	CHECK(!memcmp(mo_frame(take.skel, 0), values0, (size_t)nc * sizeof(double)));
	{
		/* the skeleton puts every solved joint where its fit says (exact back-projection) */
		struct mo_xform *w2 = calloc((size_t)nj, sizeof(*w2));
		mo_fk(take.skel, values0, w2);
		for (int k = 0; k < nj; k++) {
			double uv[2];
			if (take.fits[k].status != SKEL_SOLVED)
				continue;
			trk_camera_project(&cam, w2[k].t, uv, NULL);
			CHECK_NEAR(uv[0], take.fits[k].uv[0], 1e-6);
			CHECK_NEAR(uv[1], take.fits[k].uv[1], 1e-6);
		}
		free(w2);
	}
	/* the capsule ending at the knee (the thigh's) ends at the solved knee now */
	int moved = 0;
	CHECK(take.n_caps == n_caps && take.caps != caps);
	for (int c = 0; c < n_caps; c++) {
		if (caps[c].joint != m->joints[knee].parent)
			continue;
		for (int e = 0; e < 2; e++) {
			const double *old = e ? caps[c].b : caps[c].a, *now = e ? take.caps[c].b : take.caps[c].a;
			const double *o = prior->joints[knee].offset;
			/* rnd_body's ends carry rounding of 1e-15 (skel_capsules_follow's 1e-6) */
			if (fabs(old[0] - o[0]) + fabs(old[1] - o[1]) + fabs(old[2] - o[2]) < 1e-6) {
				CHECK(!memcmp(now, take.skel->joints[knee].offset, sizeof(double) * 3));
				moved++;
			}
		}
	}
	CHECK(moved >= 1);
	/* the body holds the two out-of-plane root turns; the tracker starts and steps on it */
	CHECK(take.n_free == nc - 2 && trk_body_n_dofs(take.body) == nc - 2);
	{
		struct trk_track_config tc = { .width = W, .height = H };
		struct trk_track *tt;
		struct trk_track_result res;
		double rv[64];
		struct trk_camera c2 = cam;
		CHECK(nc <= 64);
		for (int k = 0; k < take.n_free; k++)
			rv[k] = values0[take.map[k]];
		CHECK(trk_track_create(&tc, take.body, take.caps, take.n_caps, &tt) == 0);
		CHECK(trk_track_start(tt, fp[0], rv, &c2) == 0);
		CHECK(trk_track_step(tt, fp[1], rv, &c2, &res) == 0);
		CHECK(res.pixels > 0);
		trk_track_destroy(tt);
	}
	skel_take_release(&take);
	CHECK(take.skel == NULL && take.body == NULL);
	skel_take_release(&take); /* twice is fine */

	/* no motion: the same frame ten times. Nothing solved, reported, and the take falls
	 * back to the prior's offsets (still trackable) */
	const struct frame *still[N];
	for (int f = 0; f < N; f++)
		still[f] = fp[0];
	CHECK(skel_solve_take(sp, still, N, prior, values0, &cam, caps, n_caps, NULL, &take) == -ENODATA);
	CHECK(take.n_solved == 0 && take.skel && take.body && take.n_free == nc);
	for (int k = 0; k < nj; k++)
		CHECK(!memcmp(take.skel->joints[k].offset, prior->joints[k].offset, sizeof(double) * 3));
	for (int c = 0; c < n_caps; c++) {
		/* the same capsules (ends within rnd_body's 1e-15 rounding, snapped to the offsets) */
		CHECK(take.caps[c].joint == caps[c].joint && take.caps[c].radius == caps[c].radius);
		for (int i = 0; i < 3; i++) {
			CHECK_NEAR(take.caps[c].a[i], caps[c].a[i], 1e-9);
			CHECK_NEAR(take.caps[c].b[i], caps[c].b[i], 1e-9);
		}
	}
	skel_take_release(&take);
	/* a hold the skeleton refuses: -EINVAL, nothing handed out */
	CHECK(skel_solve_take(sp, fp, N, prior, values0, &cam, caps, n_caps, "NoSuchJoint.Zrotation", &take) ==
	      -EINVAL);
	CHECK(take.skel == NULL && take.body == NULL && take.caps == NULL);
	CHECK(skel_solve_take(sp, fp, 2, prior, values0, &cam, caps, n_caps, NULL, &take) == -EINVAL);

	skel_planar_destroy(sp);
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
