/* SPDX-License-Identifier: MIT */
/* trk_chain: the rows of eq 2.23-2.26 recover known angles of one- and two-joint chains exactly,
 * and the per-segment moments give the same normal equations as the plain per-pixel sums.
 *
 * The "frames" are points on the segments' surfaces, each carrying an image gradient, in a
 * world where intensity is locally linear: a point that the true motion takes from x to x*
 * then shows It = g . (x* - x) (eq 2.2 holds without approximation). The true positions x*
 * come from forward kinematics (mo_fk, independent of the twist code) of the true channel
 * values, projected by the scaled orthographic camera; the rows come from the twists. Iterating
 * solve, update through the exponential map, re-linearize must then converge to the true
 * values themselves, not merely near them. No renderer is involved: images are
 * measured against `mocap render` in bench/track_bench.
 *
 * Second part: B^T B and B^T z against a plain reference written from tracker.h alone, on a
 * branching body (some segments unseen) and a real CMU skeleton; the solve against Gaussian
 * elimination of the whole matrix. */
#include "tracker/tracker.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "motion/rot.h"
#include "tests/check.h"
#include "tests/lib/pointlib.h"

static struct test_rng rng = { 0x853c49e6748fea9bULL };
static double uniform(double lo, double hi)
{
	return test_uniform(&rng, lo, hi);
}

static void project_all(const struct test_point_scene *sc, const struct mo_xform *world,
			const struct trk_camera *cam, double (*img)[2], double *depth)
{
	for (int i = 0; i < sc->n; i++) {
		double p[3];

		test_point_world(sc, world, i, p);
		trk_camera_project(cam, p, img[i], depth ? &depth[i] : NULL);
	}
}

/* Tracks from start to truth; returns the largest channel error (channel units). */
static double track(const struct test_point_scene *sc, const double *truth, double true_scale,
		    double *values, struct trk_camera *cam, int iterations)
{
	struct mo_motion *m = sc->skel;
	struct trk_body *body;
	struct trk_chain *chain;
	struct mo_xform *world = calloc((size_t)m->n_joints, sizeof(*world));
	double (*target)[2] = calloc(TEST_MAX_POINTS, sizeof(*target)),
	       (*img)[2] = calloc(TEST_MAX_POINTS, sizeof(*img));
	double *depth = calloc(TEST_MAX_POINTS, sizeof(double)), *phi;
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

static const uint8_t root6[6] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_YROT, MO_XROT };

static int channel_is_rotation(const struct mo_motion *m, int k)
{
	int j = mo_channel_joint(m, k);

	return m->joints[j].channels[k - m->joints[j].first_channel] >= MO_XROT;
}

static void run(const char *label, int two_joints, int root_channels)
{
	/* Hips (no channels, or six) -> LeftUpLeg (3 rotations) [-> LeftLeg (2 rotations)] -> End. */
	struct test_point_scene *sc = test_point_scene_create(&rng, two_joints, root_channels);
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
	test_point_scene_destroy(sc);
}

/* ---- the per-segment moments against the plain per-pixel sums ---------------------------
 *
 * trk_chain_add keeps per-segment 6 x 6 moments and folds them into B^T B when it is needed.
 * The reference here is the plain way, written from tracker.h's description alone: every
 * pixel's row of eq 2.24/2.26 built from the twists (trk_body_twists moved into the camera
 * frame), and w r r^T, w r it added to a dense matrix entry by entry. */

/* Ad of the camera transform, v to image units: the DOF's (v, w) in the camera frame. */
static void camera_twist(const struct trk_camera *cam, const double xi[6], double out[6])
{
	double v[3], w[3];

	mo_mat_vec(cam->r, xi, v);
	mo_mat_vec(cam->r, xi + 3, w);
	out[0] = cam->scale * (v[0] + cam->t[1] * w[2] - cam->t[2] * w[1]);
	out[1] = cam->scale * (v[1] + cam->t[2] * w[0] - cam->t[0] * w[2]);
	out[2] = cam->scale * (v[2] + cam->t[0] * w[1] - cam->t[1] * w[0]);
	for (int a = 0; a < 3; a++)
		out[3 + a] = w[a];
}

struct pixel {
	int joint;
	double img[2], depth, ix, iy, it, w;
};

static void reference_add(const struct trk_body *body, const double (*ctw)[6], const struct trk_camera *cam,
			  const struct pixel *p, double *btb, double *btz, double *zz)
{
	int nd = trk_body_n_dofs(body), n = 1 + nd;
	double x = p->img[0] - cam->cx, y = p->img[1] - cam->cy, z = p->depth;
	double *row = calloc((size_t)n, sizeof(double));

	row[0] = p->ix * x + p->iy * y;
	for (int k = 0; k < nd; k++)
		if (trk_body_dof_moves(body, k, p->joint)) {
			const double *v = ctw[k], *w = ctw[k] + 3;

			row[1 + k] = p->ix * (w[1] * z - w[2] * y + v[0]) + p->iy * (w[2] * x - w[0] * z + v[1]);
		}
	*zz += p->w * p->it * p->it;
	for (int a = 0; a < n; a++) {
		btz[a] += p->w * row[a] * p->it;
		for (int b = 0; b < n; b++)
			btb[(size_t)a * n + b] += p->w * row[a] * row[b];
	}
	free(row);
}

/* Largest difference from the reference, each entry against its own scale (Cauchy-Schwarz:
 * |A_ab| <= sqrt(A_aa A_bb), |(B^T z)_a| <= sqrt(A_aa z^T W z)), so that the entries of DOFs
 * the image barely sees (small diagonals) count as much as the large ones. */
static double normal_gap(const double *btb, const double *btz, const double *ref, const double *refz,
			 double zz, int n)
{
	double gap = 0;

	for (int i = 0; i < n; i++) {
		double di = ref[(size_t)i * n + i];

		if (!(di > 0)) {
			CHECK(btz[i] == 0 && btb[(size_t)i * n + i] == 0);
			continue;
		}
		gap = fmax(gap, fabs(btz[i] - refz[i]) / sqrt(di * zz));
		for (int j = 0; j < n; j++) {
			double dj = ref[(size_t)j * n + j];

			if (dj > 0)
				gap = fmax(gap, fabs(btb[(size_t)i * n + j] - ref[(size_t)i * n + j]) / sqrt(di * dj));
			else
				CHECK(btb[(size_t)i * n + j] == 0);
		}
	}
	return gap;
}

/* Gaussian elimination with partial pivoting of a x = b (n x n, destroyed). */
static void reference_solve(int n, double *a, double *b, double *x)
{
	for (int c = 0; c < n; c++) {
		int piv = c;

		for (int r = c + 1; r < n; r++)
			if (fabs(a[(size_t)r * n + c]) > fabs(a[(size_t)piv * n + c]))
				piv = r;
		for (int k = 0; k < n; k++) {
			double t = a[(size_t)c * n + k];

			a[(size_t)c * n + k] = a[(size_t)piv * n + k];
			a[(size_t)piv * n + k] = t;
		}
		double t = b[c];

		b[c] = b[piv];
		b[piv] = t;
		for (int r = c + 1; r < n; r++) {
			double f = a[(size_t)r * n + c] / a[(size_t)c * n + c];

			for (int k = c; k < n; k++)
				a[(size_t)r * n + k] -= f * a[(size_t)c * n + k];
			b[r] -= f * b[c];
		}
	}
	for (int r = n - 1; r >= 0; r--) {
		double v = b[r];

		for (int k = r + 1; k < n; k++)
			v -= a[(size_t)r * n + k] * x[k];
		x[r] = v / a[(size_t)r * n + r];
	}
}

/* Random pixels around the joints in `seen` (the others get none: their DOFs stay
 * unconstrained), B^T B and B^T z against the reference, folded in two halves (a fold, more
 * adds, another fold), then the solve against elimination on the whole matrix. */
static void check_moments(const char *label, const struct mo_motion *m, const unsigned char *seen, int count)
{
	struct trk_body *body;
	struct trk_chain *chain;
	int nj = m->n_joints, nd = m->n_channels, n = 1 + nd, unseen = 0;
	double *values = calloc((size_t)nd + 1, sizeof(double)), (*twist)[6] = calloc((size_t)nd + 1, sizeof(*twist));
	double (*ctw)[6] = calloc((size_t)nd + 1, sizeof(*ctw));
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	double *btb = calloc((size_t)n * n, sizeof(double)), *btz = calloc((size_t)n, sizeof(double));
	double *ref = calloc((size_t)n * n, sizeof(double)), *refz = calloc((size_t)n, sizeof(double));
	double *phi = calloc((size_t)n, sizeof(double)), *phi_ref = calloc((size_t)n, sizeof(double));
	double gap_half = INFINITY, gap, gap_phi = 0, max_phi = 0, maxd = 0, zz = 0;
	struct trk_camera cam = { .r = { 1, 0, 0, 0, -0.98, -0.199, 0, 0.199, -0.98 },
				  .t = { 0.5, -1.0, 100 }, .scale = 6.0, .cx = 320, .cy = 240 };
	int n_seen = 0, *seen_list = calloc((size_t)nj, sizeof(int));

	CHECK(trk_body_create(m, &body) == 0);
	CHECK(trk_chain_create(body, &chain) == 0);
	for (int j = 0; j < nj; j++)
		if (seen[j])
			seen_list[n_seen++] = j;
	CHECK(n_seen > 0);
	for (int k = 0; k < nd; k++)
		values[k] = trk_body_dof_rotation(body, k) ? uniform(-40, 40) : uniform(-3, 3);
	trk_chain_begin(chain, &cam, values);
	trk_body_twists(body, values, world, twist);
	for (int k = 0; k < nd; k++)
		camera_twist(&cam, twist[k], ctw[k]);
	for (int i = 0; i < count; i++) {
		struct pixel p;
		double local[3], x[3];

		p.joint = seen_list[i % n_seen];
		for (int a = 0; a < 3; a++)
			local[a] = uniform(-2, 2);
		mo_mat_vec(world[p.joint].r, local, x);
		for (int a = 0; a < 3; a++)
			x[a] += world[p.joint].t[a];
		trk_camera_project(&cam, x, p.img, &p.depth);
		p.ix = uniform(-20, 20);
		p.iy = uniform(-20, 20);
		p.it = uniform(-5, 5);
		/* Robust weights: most 1, some partial, some 0 (a rejected pixel adds nothing). */
		p.w = i % 7 == 3 ? 0 : i % 5 == 1 ? uniform(0, 1) : 1;
		trk_chain_add(chain, p.joint, p.img, p.depth, p.ix, p.iy, p.it, p.w);
		reference_add(body, ctw, &cam, &p, ref, refz, &zz);
		if (i == count / 2) {
			trk_chain_normal(chain, btb, btz);
			gap_half = normal_gap(btb, btz, ref, refz, zz, n);
		}
	}
	trk_chain_normal(chain, btb, btz);
	gap = normal_gap(btb, btz, ref, refz, zz, n);
	/* The solve: (B^T B + damping diag + 1e-12 max diag I) phi = B^T z on every unknown, by
	 * dense elimination, against trk_chain_solve (a factorization that skips the entries the
	 * kinematic tree keeps zero). */
	for (int i = 0; i < n; i++)
		maxd = fmax(maxd, ref[(size_t)i * n + i]);
	for (int i = 0; i < n; i++) {
		ref[(size_t)i * n + i] += 1e-3 * ref[(size_t)i * n + i] + 1e-12 * maxd;
		unseen += ref[(size_t)i * n + i] < 1e-11 * maxd;
	}
	CHECK(trk_chain_solve(chain, 1e-3, phi) == 0);
	reference_solve(n, ref, refz, phi_ref);
	for (int i = 0; i < n; i++) {
		gap_phi = fmax(gap_phi, fabs(phi[i] - phi_ref[i]));
		max_phi = fmax(max_phi, fabs(phi_ref[i]));
	}
	fprintf(stderr, "%s: %d unknowns (%d unseen), %d pixels: B^T B, B^T z relative gap %.2g "
		"(after half the pixels %.2g); phi gap / max |phi| %.2g\n",
		label, n, unseen, count, gap, gap_half, gap_phi / max_phi);
	/* Both sum the same products in double; the moments regroup them (f f^T per segment,
	 * then c_a^T M c_b), which rounds differently. Each entry against its own scale: a few
	 * thousand terms give about 1e-14; measured under 1e-13 (5e-12 before the features were
	 * taken about the root instead of the camera, whose depth offset the regrouping then
	 * cancelled). 1e-10 leaves room for other bodies and still fails on any missing, doubled
	 * or misplaced product (a 1e-6 error in one feature's sums shows as 1.6e-7). */
	CHECK(gap < 1e-10);
	CHECK(gap_half < 1e-10);
	/* The damped system is well conditioned here (random gradients); elimination and
	 * Cholesky agree to rounding times its condition. */
	CHECK(max_phi > 0);
	CHECK(gap_phi < 1e-8 * max_phi);
	/* An unseen DOF gets exactly 0. */
	for (int k = 0; k < nd; k++) {
		int moved = 0;

		for (int i = 0; i < n_seen; i++)
			moved |= trk_body_dof_moves(body, k, seen_list[i]);
		if (!moved)
			CHECK(phi[1 + k] == 0);
	}
	trk_chain_destroy(chain);
	trk_body_destroy(body);
	free(values);
	free(twist);
	free(ctw);
	free(world);
	free(btb);
	free(btz);
	free(ref);
	free(refz);
	free(phi);
	free(phi_ref);
	free(seen_list);
}

/* A branching body: hips (6 channels) with a spine of three joints, a neck and head, two arms
 * (shoulder 3, elbow 1, wrist 2) and two legs (hip 3, knee 1, ankle 2, toes with position
 * channels), end sites without channels. Siblings and subtrees exercise the fold's subtree
 * sums, which single chains cannot. */
static struct mo_motion *make_tree(void)
{
	static const uint8_t r3[3] = { MO_ZROT, MO_XROT, MO_YROT }, r1[1] = { MO_XROT }, r2[2] = { MO_ZROT, MO_YROT };
	static const uint8_t p2r1[3] = { MO_XPOS, MO_YPOS, MO_XROT };
	struct mo_motion *m = mo_motion_create();
	double o0[3] = { 0, 0, 0 }, up[3] = { 0, 3, 0.2 }, side[2][3] = { { 4, 2, 0 }, { -4, 2, 0 } };
	double down[3] = { 0.2, -5, 0 }, hip[2][3] = { { 1.5, -1, 0 }, { -1.5, -1, 0 } }, fwd[3] = { 0, -0.5, 2 };
	int root = mo_motion_add_joint(m, "Hips", -1, o0, root6, 6, false), sp = root;

	for (int i = 0; i < 3; i++) {
		char name[16];

		snprintf(name, sizeof(name), "Spine%d", i);
		sp = mo_motion_add_joint(m, name, sp, up, r3, 3, false);
	}
	int neck = mo_motion_add_joint(m, "Neck", sp, up, r2, 2, false);

	mo_motion_add_joint(m, "Head_End", neck, up, NULL, 0, true);
	for (int s = 0; s < 2; s++) {
		int a = mo_motion_add_joint(m, s ? "RightArm" : "LeftArm", sp, side[s], r3, 3, false);

		a = mo_motion_add_joint(m, s ? "RightForeArm" : "LeftForeArm", a, down, r1, 1, false);
		a = mo_motion_add_joint(m, s ? "RightHand" : "LeftHand", a, down, r2, 2, false);
		mo_motion_add_joint(m, s ? "RightHand_End" : "LeftHand_End", a, down, NULL, 0, true);
	}
	for (int s = 0; s < 2; s++) {
		int l = mo_motion_add_joint(m, s ? "RightUpLeg" : "LeftUpLeg", root, hip[s], r3, 3, false);

		l = mo_motion_add_joint(m, s ? "RightLeg" : "LeftLeg", l, down, r1, 1, false);
		l = mo_motion_add_joint(m, s ? "RightFoot" : "LeftFoot", l, down, r2, 2, false);
		l = mo_motion_add_joint(m, s ? "RightToe" : "LeftToe", l, fwd, p2r1, 3, false);
		mo_motion_add_joint(m, s ? "RightToe_End" : "LeftToe_End", l, fwd, NULL, 0, true);
	}
	mo_motion_set_frames(m, 1);
	return m;
}

static void run_moments(void)
{
	struct mo_motion *m = make_tree();
	unsigned char *seen = calloc((size_t)m->n_joints, 1);

	/* Every joint with pixels, end sites included (their pixels ride on their parent's DOFs). */
	memset(seen, 1, (size_t)m->n_joints);
	check_moments("tree, every joint seen", m, seen, 3000);
	/* Only some: the right arm and the left leg below the knee unseen, so their DOFs are
	 * unconstrained and the solve must give them 0. */
	for (int j = 0; j < m->n_joints; j++) {
		const char *nm = m->joints[j].name;

		seen[j] = strncmp(nm, "RightArm", 8) && strncmp(nm, "RightFore", 9) && strncmp(nm, "RightHand", 9) &&
			  strcmp(nm, "LeftFoot") && strncmp(nm, "LeftToe", 7);
	}
	check_moments("tree, right arm and left foot unseen", m, seen, 2000);
	free(seen);
	mo_motion_destroy(m);

	/* A real skeleton (CMU, 31 joints, 96 channels), every joint seen. */
	struct mo_motion *cmu = NULL;

	if (mo_bvh_read(test_data_path("bvh/cmu_07_01_walk.bvh"), NULL, &cmu) == 0) {
		seen = calloc((size_t)cmu->n_joints, 1);
		memset(seen, 1, (size_t)cmu->n_joints);
		check_moments("CMU walk skeleton", cmu, seen, 6000);
		free(seen);
		mo_motion_destroy(cmu);
	} else {
		fprintf(stderr, "note: %s not readable; the real-skeleton case did not run\n",
			test_data_path("bvh/cmu_07_01_walk.bvh"));
	}
}

int main(void)
{
	run("one joint (3 rotations)", 0, 0);
	run("two joints (3 + 2 rotations)", 1, 0);
	run("two joints under a moving root (6 root channels)", 1, 1);
	run_moments();
	return 0;
}
