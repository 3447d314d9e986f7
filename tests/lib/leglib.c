/* SPDX-License-Identifier: MIT */
/* leglib: the tracker tests' rendered leg, its camera, its clip and the loop that tracks it (see leglib.h). */
#include "tests/lib/leglib.h"

#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

struct mo_motion *test_leg_skeleton(bool hips_position, size_t n_frames)
{
	static const uint8_t pos_xyz[3] = { MO_XPOS, MO_YPOS, MO_ZPOS };
	static const uint8_t rot_zxy[3] = { MO_ZROT, MO_XROT, MO_YROT };
	static const uint8_t rot_x[1] = { MO_XROT };
	struct mo_motion *m = mo_motion_create();
	double o0[3] = { 0, 0, 0 }, hip[3] = { 1.0, -2.0, 0 }, thigh[3] = { 0, -8.0, 0 };
	double shin[3] = { 0, -7.5, 0 };
	int h = mo_motion_add_joint(m, "Hips", -1, o0, hips_position ? pos_xyz : NULL,
				    hips_position ? 3 : 0, false);
	int u = mo_motion_add_joint(m, "LeftUpLeg", h, hip, rot_zxy, 3, false);
	int l = mo_motion_add_joint(m, "LeftLeg", u, thigh, rot_x, 1, false);

	mo_motion_add_joint(m, "LeftFoot", l, shin, NULL, 0, true);
	mo_motion_set_frames(m, n_frames);
	return m;
}

void test_leg_camera(unsigned width, unsigned height, struct rnd_camera *rc, struct trk_camera *tc)
{
	double eye[3] = { 60, -8, 0 }, target[3] = { 0, -8, 0 }, up[3] = { 0, 1, 0 };

	memset(rc, 0, sizeof(*rc));
	memset(tc, 0, sizeof(*tc)); /* fields it does not set (focal) mean scaled orthographic */
	rc->proj = RND_ORTHO;
	rc->width = width;
	rc->height = height;
	rc->scale_px = 11;
	rc->cx = width / 2.0;
	rc->cy = height / 2.0 - 10;
	CHECK(rnd_camera_look_at(rc, eye, target, up) == 0);
	rnd_camera_scaled_ortho(rc, target, tc->r, tc->t, &tc->scale);
	tc->cx = rc->cx;
	tc->cy = rc->cy;
}

void test_leg_clip_render(const struct mo_motion *m, unsigned width, unsigned height, double ambient,
			  struct test_leg_clip *clip)
{
	struct rnd_look look;
	struct rnd_renderer *rr;
	struct mo_xform *world = calloc((size_t)m->n_joints, sizeof(*world));
	size_t n = (size_t)width * height;

	memset(clip, 0, sizeof(*clip));
	CHECK(world != NULL);
	CHECK(rnd_body_create(m, 0, NULL, &clip->rb) == 0);
	CHECK(clip->rb->n_segments <= TEST_LEG_MAX_CAPS);
	clip->n_caps = clip->rb->n_segments;
	for (int i = 0; i < clip->n_caps; i++) {
		const struct rnd_segment *s = &clip->rb->seg[i];

		clip->caps[i].joint = s->joint;
		memcpy(clip->caps[i].a, s->a, sizeof(clip->caps[i].a));
		memcpy(clip->caps[i].b, s->b, sizeof(clip->caps[i].b));
		clip->caps[i].radius = s->radius;
	}
	rnd_look_default(&look);
	look.seed = 7;
	if (ambient >= 0)
		look.ambient = ambient;
	clip->bg_level = look.bg_level;
	CHECK(rnd_renderer_create(clip->rb, &look, width, height, &rr) == 0);
	test_leg_camera(width, height, &clip->rc, &clip->tc);
	clip->width = width;
	clip->height = height;
	clip->n_frames = m->n_frames;
	clip->frames = malloc(n * m->n_frames);
	CHECK(clip->frames != NULL);
	for (size_t f = 0; f < m->n_frames; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .frame_key = f };

		mo_fk(m, mo_frame(m, f), world);
		rnd_render_image(rr, &clip->rc, &smp, 1, &ex, clip->frames + f * n);
	}
	rnd_renderer_destroy(rr);
	free(world);
}

void test_leg_clip_free(struct test_leg_clip *clip)
{
	rnd_body_destroy(clip->rb);
	free(clip->frames);
	memset(clip, 0, sizeof(*clip));
}

void test_leg_track(const struct mo_motion *m, const struct test_leg_clip *clip, const struct trk_track_config *cfg,
		    test_leg_step_fn *step, void *ctx)
{
	struct trk_track_config c = *cfg;
	struct trk_body *tb;
	struct trk_track *tt;
	struct trk_bg *bg = NULL;
	struct trk_camera est = { 0 }; /* focal 0: scaled orthographic unless set */
	size_t n = (size_t)clip->width * clip->height;
	struct frame fr = { .width = clip->width, .height = clip->height, .stride = clip->width, .luma = clip->frames };
	double *values;

	c.width = clip->width;
	c.height = clip->height;
	CHECK(trk_body_create(m, &tb) == 0);
	values = calloc((size_t)trk_body_n_dofs(tb) + 1, sizeof(double));
	CHECK(values != NULL);
	CHECK(trk_track_create(&c, tb, clip->caps, clip->n_caps, &tt) == 0);
	step(ctx, tt, 0, NULL, values, &est);
	if (c.silhouette > 0) {
		CHECK(trk_bg_create(clip->width, clip->height, &bg) == 0);
		trk_bg_set_flat(bg, clip->bg_level);
		CHECK(trk_track_set_background(tt, bg) == 0);
	}
	CHECK(trk_track_start(tt, &fr, mo_frame(m, 0), &clip->tc) == 0);
	for (size_t f = 1; f < clip->n_frames; f++) {
		struct trk_track_result res;

		fr.luma = clip->frames + f * n;
		CHECK(trk_track_step(tt, &fr, values, &est, &res) == 0);
		step(ctx, tt, f, &res, values, &est);
	}
	step(ctx, tt, clip->n_frames, NULL, values, &est);
	trk_track_destroy(tt);
	trk_bg_destroy(bg);
	trk_body_destroy(tb);
	free(values);
}
