/* SPDX-License-Identifier: MIT */
/* The tracker's perspective camera: projection and support maps against the renderer's own
 * perspective camera, exact recovery of one- and two-joint chains with the root's depth, and
 * the image-driven tracker following a rendered leg that bends and walks towards the camera.
 *
 * Part 1 (rows): as in test_tracker_chain.c, points on the segments carry an image gradient in
 * a world where intensity is locally linear, so It = g . (x* - x) holds exactly; the true image
 * positions x* come from mo_fk of the true values and the perspective projection, the rows from
 * the twists. Gauss-Newton must converge to the truth itself, including the root's translation
 * along the camera axis (observable under perspective, unlike the scaled orthographic camera).
 * Part 2 (frames): the leg of tests/lib/leglib.c filmed by a perspective camera through
 * render/, tracked by trk_track from frame 0's true pose. */
#include "tracker/tracker.h"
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
#include "tests/lib/pointlib.h"

static struct test_rng rng = { 0x9e3779b97f4a7c15ULL };
static double uniform(double lo, double hi)
{
	return test_uniform(&rng, lo, hi);
}

/* ---- part 1: the rows on exact data -------------------------------------------------- */

/* Pixels by the pinhole formula written out here (not trk_camera_project), depth = camera z. */
static void project_all(const struct test_point_scene *sc, const struct mo_xform *world,
			const struct trk_camera *cam, double (*img)[2], double *depth)
{
	for (int i = 0; i < sc->n; i++) {
		double p[3], q[3];

		test_point_world(sc, world, i, p);
		mo_mat_vec(cam->r, p, q);
		for (int a = 0; a < 3; a++)
			q[a] += cam->t[a];
		img[i][0] = cam->focal * q[0] / q[2] + cam->cx;
		img[i][1] = cam->focal * q[1] / q[2] + cam->cy;
		if (depth)
			depth[i] = q[2];
	}
}

static void run_rows(const char *label, int two_joints)
{
	/* Hips (six channels) -> LeftUpLeg (3 rotations) [-> LeftLeg (2 rotations)] -> End. */
	struct test_point_scene *sc = test_point_scene_create(&rng, two_joints, true);
	struct mo_motion *m = sc->skel;
	int nc = m->n_channels;
	double truth[16] = { 0 }, values[16] = { 0 }, worst = 0;
	/* 40 units away (a body of ~17 units: strong perspective), 500 px focal, tilted 11.5
	 * degrees about x so the depth axis is no world axis. */
	struct trk_camera cam = { .r = { 1, 0, 0, 0, -0.98, -0.199, 0, 0.199, -0.98 },
				  .t = { 0.5, -1.0, 40 }, .scale = 0, .cx = 320, .cy = 240, .focal = 500 };
	struct trk_body *body;
	struct trk_chain *chain;
	struct mo_xform *world = calloc((size_t)m->n_joints, sizeof(*world));
	static double target[TEST_MAX_POINTS][2], img[TEST_MAX_POINTS][2], depth[TEST_MAX_POINTS];
	double *phi;

	CHECK(nc <= 16);
	for (int k = 0; k < nc; k++) {
		int rot = k >= 3;

		truth[k] = rot ? uniform(-40, 40) : uniform(-3, 3);
		values[k] = truth[k] + (rot ? uniform(-4, 4) : uniform(-0.4, 0.4));
	}
	/* The depth (world z here, about the camera axis) starts 1 unit off: 2.5 % of the distance,
	 * the body's image 2.5 % too small. */
	values[2] = truth[2] + 1.0;
	CHECK(trk_body_create(m, &body) == 0);
	CHECK(trk_chain_create(body, &chain) == 0);
	phi = calloc((size_t)trk_chain_n_unknowns(chain), sizeof(double));
	mo_fk(m, truth, world);
	project_all(sc, world, &cam, target, NULL);
	for (int it = 0; it < 12; it++) {
		trk_chain_begin(chain, &cam, values);
		project_all(sc, trk_chain_world(chain), &cam, img, depth);
		for (int i = 0; i < sc->n; i++) {
			double e = sc->grad[i][0] * (target[i][0] - img[i][0]) + sc->grad[i][1] * (target[i][1] - img[i][1]);

			trk_chain_add(chain, sc->joint[i], img[i], depth[i], sc->grad[i][0], sc->grad[i][1], e, 1.0);
		}
		CHECK(trk_chain_solve(chain, 0, phi) == 0);
		/* No scale unknown under perspective: its column is zero, so is its step. */
		CHECK(phi[0] == 0);
		trk_chain_apply(chain, phi, values, &cam);
	}
	for (int k = 0; k < nc; k++)
		worst = fmax(worst, fabs(values[k] - truth[k]));
	fprintf(stderr, "%s: %d channels, largest error after 12 iterations %.3g (depth %.3g)\n", label, nc, worst,
		fabs(values[2] - truth[2]));
	/* Gauss-Newton on exact data converges quadratically: what is left is rounding. A row
	 * with a wrong perspective term (say the -(ix X + iy Y) / Z part) stalls at 1e-2..1. */
	CHECK(worst < 1e-7);
	CHECK(cam.scale == 0); /* untouched */
	trk_chain_destroy(chain);
	trk_body_destroy(body);
	free(world);
	free(phi);
	test_point_scene_destroy(sc);
}

/* ---- part 2: against the renderer, and on rendered frames ----------------------------- */

#define W 320
#define H 240
#define FRAMES 11

/* The leg seen from +x at 60 units with a 660 px focal length (the 11 px a unit of leglib's
 * orthographic camera at the leg's depth), as render/'s camera and the exact tracker one. */
static void persp_camera(struct rnd_camera *rc, struct trk_camera *tc)
{
	double eye[3] = { 60, -8, 0 }, target[3] = { 0, -8, 0 }, up[3] = { 0, 1, 0 };

	memset(rc, 0, sizeof(*rc));
	memset(tc, 0, sizeof(*tc));
	rc->proj = RND_PERSP;
	rc->width = W;
	rc->height = H;
	rc->focal_px = 660;
	rc->cx = W / 2.0;
	rc->cy = H / 2.0 - 10;
	CHECK(rnd_camera_look_at(rc, eye, target, up) == 0);
	rnd_camera_exact(rc, target, tc->r, tc->t, &tc->scale, &tc->focal);
	tc->cx = rc->cx;
	tc->cy = rc->cy;
	CHECK(tc->focal == 660);
}

static void check_projection(void)
{
	struct rnd_camera rc;
	struct trk_camera tc;
	double worst = 0, worst_z = 0;

	persp_camera(&rc, &tc);
	for (int i = 0; i < 200; i++) {
		double x[3] = { uniform(-20, 20), uniform(-25, 10), uniform(-20, 20) }, a[2], b[2], za, zb;

		CHECK(rnd_project(&rc, x, a, &za));
		trk_camera_project(&tc, x, b, &zb);
		worst = fmax(worst, hypot(a[0] - b[0], a[1] - b[1]));
		worst_z = fmax(worst_z, fabs(za - zb));
	}
	fprintf(stderr, "projection: largest gap to the renderer's %.3g px, depth %.3g units\n", worst, worst_z);
	CHECK(worst < 1e-9);   /* the same formula in double: rounding only */
	CHECK(worst_z < 1e-9);
}

/* Channels of the leg with hip position: 0-2 Hips X Y Z position, 3-5 LeftUpLeg Z X Y, 6 knee. */
static struct mo_motion *make_leg(int single)
{
	struct mo_motion *m = test_leg_skeleton(true, FRAMES);

	for (size_t f = 0; f < FRAMES; f++) {
		double *v = mo_frame(m, f);

		/* The camera looks along -x: x is the depth. Towards the camera 0.4 units a frame
		 * (the image grows 0.7 % a frame), a little sideways. */
		v[0] = single ? 0 : 0.4 * (double)f;
		v[1] = 0;
		v[2] = single ? 0 : 0.1 * (double)f;
		v[3] = single ? 0 : 2.0;
		v[4] = single ? 0 : -10.0 - 2.5 * (double)f;
		v[5] = 0;
		v[6] = 5.0 + 2.0 * (double)f;
	}
	return m;
}

static uint8_t frames[FRAMES][W * H];

/* Renders the clip without shading (brightness constancy holds but for texture resampling)
 * and tracks it from frame 0's true pose with the given held channels. worst gets each
 * skeleton channel's largest error. */
static void track_clip(struct mo_motion *m, const struct rnd_body *rb, const struct trk_capsule *caps, int n_caps,
		       const char *hold, double worst[7])
{
	struct rnd_look look;
	struct rnd_renderer *rr;
	struct rnd_camera rc;
	struct trk_camera tc, est_cam;
	struct mo_xform world[4];
	struct trk_body *tb;
	struct trk_track *tt;
	struct trk_track_config cfg = { .width = W, .height = H };
	struct frame fr = { .width = W, .height = H, .stride = W };
	double values[7], full[7];
	int map[7], n_free;

	rnd_look_default(&look);
	look.seed = 5;
	look.ambient = 1;
	CHECK(rnd_renderer_create(rb, &look, W, H, &rr) == 0);
	persp_camera(&rc, &tc);
	for (size_t f = 0; f < FRAMES; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .frame_key = f };

		mo_fk(m, mo_frame(m, f), world);
		rnd_render_image(rr, &rc, &smp, 1, &ex, frames[f]);
	}
	CHECK(trk_body_create_held(m, hold, mo_frame(m, 0), &tb, map, &n_free) == 0);
	CHECK(trk_track_create(&cfg, tb, caps, n_caps, &tt) == 0);
	for (int k = 0; k < n_free; k++)
		values[k] = mo_frame(m, 0)[map[k]];
	fr.luma = frames[0];
	CHECK(trk_track_start(tt, &fr, values, &tc) == 0);
	for (int k = 0; k < 7; k++)
		worst[k] = 0;
	memcpy(full, mo_frame(m, 0), sizeof(full));
	for (size_t f = 1; f < FRAMES; f++) {
		struct trk_track_result res;
		const double *truth = mo_frame(m, f);

		fr.luma = frames[f];
		CHECK(trk_track_step(tt, &fr, values, &est_cam, &res) == 0);
		CHECK(res.status == TRK_CONVERGED || res.status == TRK_MAX_ITERATIONS);
		CHECK(est_cam.focal == tc.focal); /* the camera is fixed; the depth is a channel */
		for (int k = 0; k < n_free; k++)
			full[map[k]] = values[k];
		fprintf(stderr, "%s frame %2zu: %-9s it %2u rms %.2f px %zu  depth %.3f (%.3f) hip x %.3f (%.3f) "
			"knee %.3f (%.3f)\n", hold, f, trk_status_name(res.status), res.iterations, res.rms_residual,
			res.pixels, full[0], truth[0], full[4], truth[4], full[6], truth[6]);
		for (int k = 0; k < 7; k++)
			worst[k] = fmax(worst[k], fabs(full[k] - truth[k]));
	}
	fprintf(stderr, "%s: largest errors over %d frames: depth %.4f side %.4f units, hip z %.3f x %.3f y %.3f, "
		"knee %.3f deg\n", hold, FRAMES - 1, worst[0], worst[2], worst[3], worst[4], worst[5], worst[6]);
	trk_track_destroy(tt);
	trk_body_destroy(tb);
	rnd_renderer_destroy(rr);
}

static void make_caps(const struct rnd_body *rb, struct trk_capsule *caps, int *n_caps)
{
	CHECK(rb->n_segments <= 8);
	*n_caps = body_capsules(rb, 1, caps, rb->n_segments);
}

static void check_support(void)
{
	struct mo_motion *m = make_leg(0);
	struct rnd_body *rb;
	struct rnd_look look;
	struct rnd_renderer *rr;
	struct rnd_camera rc;
	struct trk_camera tc;
	struct mo_xform world[4];
	static uint8_t labels[W * H], mine[W * H];
	static float depth[W * H], mydepth[W * H];
	struct trk_capsule caps[8];
	int n_caps;
	size_t body = 0, differ = 0;
	double worst_depth = 0;

	CHECK(rnd_body_create(m, 0, NULL, &rb) == 0);
	make_caps(rb, caps, &n_caps);
	rnd_look_default(&look);
	CHECK(rnd_renderer_create(rb, &look, W, H, &rr) == 0);
	persp_camera(&rc, &tc);
	mo_fk(m, mo_frame(m, 8), world);
	rnd_render_labels(rr, &rc, world, labels, depth);
	trk_support_render(caps, n_caps, world, &tc, W, H, mine, mydepth);
	for (unsigned y = 0; y < H; y++)
		for (unsigned x = 0; x < W; x++) {
			size_t k = (size_t)y * W + x;
			double o[3], d[3];

			body += labels[k] != 0;
			differ += labels[k] != mine[k];
			if (!labels[k] || labels[k] != mine[k])
				continue;
			/* The renderer keeps the distance along the unit ray; the tracker camera z. */
			rnd_pixel_ray(&rc, x, y, o, d);
			double z = depth[k] * (rc.r[6] * d[0] + rc.r[7] * d[1] + rc.r[8] * d[2]);

			worst_depth = fmax(worst_depth, fabs(mydepth[k] - z));
		}
	fprintf(stderr, "perspective support: %zu body pixels, %zu labels differ, depth gap %.2g units\n", body,
		differ, worst_depth);
	CHECK(body > 2000);
	/* Both cast rays from the eye through pixel centres at the same capsules: only pixels
	 * whose centre lies within rounding of an outline may differ. */
	CHECK(differ <= body / 200);
	CHECK(worst_depth < 1e-4); /* float depths of about 60 units (6e-8 relative) */
	/* A behind-the-camera pose sees nothing and does not crash. */
	for (int j = 0; j < 4; j++)
		world[j].t[0] += 200;
	trk_support_render(caps, n_caps, world, &tc, W, H, mine, mydepth);
	body = 0;
	for (size_t k = 0; k < (size_t)W * H; k++)
		body += mine[k] != 0;
	CHECK(body == 0);
	rnd_renderer_destroy(rr);
	rnd_body_destroy(rb);
	mo_motion_destroy(m);
}

int main(void)
{
	struct trk_camera zero;
	double img[2], z, x[3] = { 1, 2, 3 }, worst[7];

	/* A zeroed camera is the scaled orthographic one. */
	memset(&zero, 0, sizeof(zero));
	zero.scale = 2;
	zero.cx = 10;
	for (int i = 0; i < 3; i++)
		zero.r[4 * i] = 1;
	trk_camera_project(&zero, x, img, &z);
	CHECK(img[0] == 12 && img[1] == 4 && z == 6);

	check_projection();
	run_rows("one joint", 0);
	run_rows("two joints", 1);
	check_support();

	struct mo_motion *m1 = make_leg(1), *m2 = make_leg(0);
	struct rnd_body *rb;
	struct trk_capsule caps[8];
	int n_caps;

	CHECK(rnd_body_create(m1, 0, NULL, &rb) == 0);
	make_caps(rb, caps, &n_caps);
	/* One joint: the knee bends 2 degrees a frame, everything else held. Measured 0.03
	 * degrees after 10 steps (texture resampling only); standing still would be 2 off. */
	track_clip(m1, rb, caps, n_caps, "Hips,LeftUpLeg", worst);
	CHECK(worst[6] < 0.3);
	for (int k = 0; k < 6; k++)
		CHECK(worst[k] == 0); /* held */
	/* Two joints and the root: hip and knee, while the body walks 4 units towards the
	 * camera (7 % nearer) and 1 sideways. Measured: hip 0.09, knee 0.24 degrees, depth 0.10
	 * units (the weakest seen root DOF: the image grows 0.7 % a frame; it lags by about 2.5 %
	 * of the motion), sideways 0.005. A tracker that held the depth would be 4 units off. */
	track_clip(m2, rb, caps, n_caps, "", worst);
	CHECK(worst[4] < 0.5);
	CHECK(worst[6] < 0.5);
	CHECK(worst[0] < 0.2);
	CHECK(worst[2] < 0.05);
	CHECK(worst[3] < 2); /* splay: weakly seen from the side */
	CHECK(worst[5] < 2); /* twist about the thigh */
	rnd_body_destroy(rb);
	mo_motion_destroy(m1);
	mo_motion_destroy(m2);
	return 0;
}
