/* SPDX-License-Identifier: MIT */
/* trk_chain: the rows of eq 2.23-2.26 recover known angles of one- and two-joint chains exactly.
 *
 * The "frames" are points on the segments' surfaces, each carrying an image gradient, in a
 * world where intensity is locally linear: a point that the true motion takes from x to x*
 * then shows It = g . (x* - x) (eq 2.2 holds without approximation). The true positions x*
 * come from forward kinematics (mo_fk, independent of the twist code) of the true channel
 * values, projected by the scaled orthographic camera; the rows come from the twists. Iterating
 * solve, update through the exponential map, re-linearize must then converge to the true
 * values themselves, not merely near them. No renderer is involved: images are
 * measured against `mocap render` in bench/track_bench (not written yet). */
#include "tracker/tracker.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

static unsigned long long rng_state = 0x853c49e6748fea9bULL;
static double uniform(double lo, double hi)
{
	rng_state ^= rng_state >> 12;
	rng_state ^= rng_state << 25;
	rng_state ^= rng_state >> 27;
	return lo + (hi - lo) * ((rng_state * 2685821657736338717ULL) >> 11) * 0x1.0p-53;
}

#define MAX_POINTS 600

struct scene {
	struct mo_motion *skel;
	int n;
	int joint[MAX_POINTS];      /* the segment a point rides on */
	double local[MAX_POINTS][3]; /* in that joint's frame */
	double grad[MAX_POINTS][2];
};

/* Points on the segment from joint j towards its child (offset), thickened by radius. */
static void add_segment(struct scene *sc, int j, const double offset[3], double radius, int count)
{
	for (int i = 0; i < count && sc->n < MAX_POINTS; i++) {
		double t = uniform(0, 1);

		sc->joint[sc->n] = j;
		for (int a = 0; a < 3; a++)
			sc->local[sc->n][a] = t * offset[a] + uniform(-radius, radius);
		sc->grad[sc->n][0] = uniform(-20, 20);
		sc->grad[sc->n][1] = uniform(-20, 20);
		sc->n++;
	}
}

static void project_all(const struct scene *sc, const struct mo_xform *world,
			const struct trk_camera *cam, double (*img)[2], double *depth)
{
	for (int i = 0; i < sc->n; i++) {
		const struct mo_xform *w = &world[sc->joint[i]];
		double p[3];

		mo_mat_vec(w->r, sc->local[i], p);
		for (int a = 0; a < 3; a++)
			p[a] += w->t[a];
		trk_camera_project(cam, p, img[i], depth ? &depth[i] : NULL);
	}
}

/* Tracks from start to truth; returns the largest channel error (channel units). */
static double track(const struct scene *sc, const double *truth, double true_scale, double *values,
		    struct trk_camera *cam, int iterations)
{
	struct mo_motion *m = sc->skel;
	struct trk_body *body;
	struct trk_chain *chain;
	struct mo_xform *world = calloc((size_t)m->n_joints, sizeof(*world));
	double (*target)[2] = calloc(MAX_POINTS, sizeof(*target)), (*img)[2] = calloc(MAX_POINTS, sizeof(*img));
	double *depth = calloc(MAX_POINTS, sizeof(double)), *phi;
	struct trk_camera true_cam = *cam;
	double worst = 0;

	CHECK(trk_body_create(m, &body) == 0);
	CHECK(trk_chain_create(body, &chain) == 0);
	CHECK(trk_chain_n_unknowns(chain) == 1 + m->n_channels);
	phi = calloc((size_t)trk_chain_n_unknowns(chain), sizeof(double));
	true_cam.scale = true_scale;
	mo_fk(m, truth, world);
	project_all(sc, world, &true_cam, target, NULL);
	for (int it = 0; it < iterations; it++) {
		trk_chain_begin(chain, cam, values);
		project_all(sc, trk_chain_world(chain), cam, img, depth);
		for (int i = 0; i < sc->n; i++) {
			double e = sc->grad[i][0] * (target[i][0] - img[i][0]) +
				   sc->grad[i][1] * (target[i][1] - img[i][1]);

			trk_chain_add(chain, sc->joint[i], img[i], depth[i], sc->grad[i][0], sc->grad[i][1], e, 1.0);
		}
		CHECK(trk_chain_solve(chain, 0, phi) == 0);
		trk_chain_apply(chain, phi, values, cam);
	}
	for (int k = 0; k < m->n_channels; k++)
		worst = fmax(worst, fabs(values[k] - truth[k]));
	trk_chain_destroy(chain);
	trk_body_destroy(body);
	free(world);
	free(target);
	free(img);
	free(depth);
	free(phi);
	return worst;
}

static const uint8_t rot_zxy[3] = { MO_ZROT, MO_XROT, MO_YROT };
static const uint8_t rot_xz[2] = { MO_XROT, MO_ZROT };
static const uint8_t root6[6] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_YROT, MO_XROT };

/* Hips (no channels, or six) -> LeftUpLeg (3 rotations) [-> LeftLeg (2 rotations)] -> End. */
static struct scene *make_scene(int two_joints, int root_channels)
{
	struct scene *sc = calloc(1, sizeof(*sc));
	double o0[3] = { 0, 0, 0 }, hip[3] = { 1.5, -1.0, 0.3 }, thigh[3] = { 0.2, -8.0, 0.5 };
	double shin[3] = { -0.3, -7.5, -0.8 };
	struct mo_motion *m = mo_motion_create();
	int h = mo_motion_add_joint(m, "Hips", -1, o0, root_channels ? root6 : NULL,
				    root_channels ? 6 : 0, false);
	int u = mo_motion_add_joint(m, "LeftUpLeg", h, hip, rot_zxy, 3, false);
	int l = u;

	if (two_joints)
		l = mo_motion_add_joint(m, "LeftLeg", u, thigh, rot_xz, 2, false);
	mo_motion_add_joint(m, "LeftLeg_End", l, two_joints ? shin : thigh, NULL, 0, true);
	mo_motion_set_frames(m, 1);
	sc->skel = m;
	/* A blob at the hips (pins the scale and the root), then the moving segments. */
	add_segment(sc, h, hip, 1.2, 150);
	add_segment(sc, u, thigh, 0.8, 200);
	if (two_joints)
		add_segment(sc, l, shin, 0.6, 200);
	return sc;
}

static void free_scene(struct scene *sc)
{
	mo_motion_destroy(sc->skel);
	free(sc);
}

static int channel_is_rotation(const struct mo_motion *m, int k)
{
	int j = mo_channel_joint(m, k);

	return m->joints[j].channels[k - m->joints[j].first_channel] >= MO_XROT;
}

static void run(const char *label, int two_joints, int root_channels)
{
	struct scene *sc = make_scene(two_joints, root_channels);
	int nc = sc->skel->n_channels;
	double truth[16] = { 0 }, values[16] = { 0 };
	/* A camera looking along -z from 100 units, 6 px per unit, image y down; tilted by
	 * 11.5 degrees about x unless the root may translate (then the camera axis must be a
	 * world axis, so that the one invisible translation is a channel of its own). */
	double c = root_channels ? 1 : 0.98, sn = root_channels ? 0 : 0.199;
	struct trk_camera cam = { .r = { 1, 0, 0, 0, -c, -sn, 0, sn, -c },
				  .t = { 0.5, -1.0, 100 }, .scale = 6.0, .cx = 320, .cy = 240 };

	CHECK(nc <= 16);
	for (int k = 0; k < nc; k++) {
		int rot = channel_is_rotation(sc->skel, k);

		truth[k] = rot ? uniform(-40, 40) : uniform(-3, 3);
		/* Start a few degrees (or tenths of a unit) off, as between two video frames. */
		values[k] = truth[k] + (rot ? uniform(-4, 4) : uniform(-0.4, 0.4));
	}
	if (root_channels)
		values[2] = truth[2]; /* Zposition: along the camera axis, invisible to this camera */
	double true_scale = cam.scale * 1.01;
	double err = track(sc, truth, true_scale, values, &cam, 12);

	fprintf(stderr, "%s: %d channels, largest error after 12 iterations %.3g, scale error %.3g\n",
		label, nc, err, fabs(cam.scale - true_scale) / true_scale);
	/* Gauss-Newton on exact data converges quadratically: what is left is rounding. */
	CHECK(err < 1e-7);
	CHECK(fabs(cam.scale - true_scale) < 1e-9 * true_scale);
	free_scene(sc);
}

int main(void)
{
	run("one joint (3 rotations)", 0, 0);
	run("two joints (3 + 2 rotations)", 1, 0);
	run("two joints under a moving root (6 root channels)", 1, 1);
	return 0;
}
