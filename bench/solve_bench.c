/* SPDX-License-Identifier: MIT */
/* solve_bench: joint locations by the planar multi-frame factorization (thesis 2.3-2.4)
 * against ground truth, on the planar hop figure rendered here by render/.
 *
 * The figure, shapes and camera are the planar_hop fixture's (tests/fixtures/), rendered at
 * 640x480 (and 320x240) from the fixture's BVH starting at frame 20 (mid-hop: the leg and tail
 * turn). The solver starts from a prior whose bones are alternately 20 % long and short, posed
 * with the true channel values of the first frame (the thesis took its initial model from
 * markers). Per case: which joints are solved and each one's image distance at the first frame
 * from where the true skeleton puts it (pixels), against the prior's; and the solve's thread
 * CPU time (the machine is shared). Speed: 100 frames (the hop resampled at 0.85 source frames
 * per frame).
 *
 * --3d [N ...]: the 3D image side (skel_solve3d) on the CMU walk and dance rendered at 640x480.
 * --chain [N ...]: skel_chain_solve on the same renders (CHAIN_METHOD=0 the offset rows, 1 the
 * length search (default), 2 both; CHAIN_PASSES, CHAIN_ALL, CHAIN_CONSECUTIVE, CHAIN_RESET,
 * CHAIN_SIL, CHAIN_MARGIN, CHAIN_OFFSET_PRIOR, CHAIN_SPLIT, CHAIN_NOVERIFY, CHAIN_SEARCH (sweeps),
 * CHAIN_COARSE (of them at half size), CHAIN_FULL (1: none at half size) set the
 * config's fields): bone lengths, hinge axes, and the tracker's 2D joint error over the frames
 * with the perturbed, the solved and the true skeleton (same settings). CHAIN_TRACK_RUNS=3 also
 * prints that comparison at tracker priors 1e-3 x (1, 1.03, 0.97) on stderr (the tracks are
 * chaotic); SOLVE_BENCH_SOLVE_N=K solves on the first K frames only and tracks all N. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "motion/motion.h"
#include "motion/rot.h"
#include "render/render.h"
#include "skeleton_solve/body_setup.h"
#include "skeleton_solve/skeleton_solve.h"
#include "tracker/tracker.h"

#define MAX_FRAMES 100

static const char *const report_joints[] = { "Tail", "TailTip", "Thigh", "Knee", "Ankle", "Head", "Arm" };
#define N_REPORT (int)(sizeof(report_joints) / sizeof(report_joints[0]))

struct scene {
	struct mo_motion *m, *prior;
	struct rnd_body *rb, *prior_body;
	struct rnd_renderer *rr;
	struct rnd_camera cam;
	struct trk_camera tcam;
	struct trk_capsule *caps;
	int n_caps;
	unsigned w, h;
	uint8_t *img[MAX_FRAMES];
	struct frame fr[MAX_FRAMES];
	const struct frame *fp[MAX_FRAMES];
	double first, step;
};

static double now_cpu(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int scene_create(struct scene *s, const char *root, unsigned scale)
{
	char bvh[1024], shape[1024], truth_path[1024];
	struct rnd_truth *truth;
	struct rnd_look look;

	memset(s, 0, sizeof(*s));
	snprintf(bvh, sizeof(bvh), "%s/tests/fixtures/planar_hop.bvh", root);
	snprintf(shape, sizeof(shape), "%s/tests/fixtures/planar_hop.shape", root);
	snprintf(truth_path, sizeof(truth_path), "%s/tests/fixtures/planar_hop_320x240.truth.json", root);
	if (mo_bvh_read(bvh, NULL, &s->m) || rnd_truth_read(truth_path, &truth))
		return -1;
	s->cam = truth->camera;
	rnd_truth_destroy(truth);
	s->w = s->cam.width * scale;
	s->h = s->cam.height * scale;
	s->cam.width = s->w;
	s->cam.height = s->h;
	s->cam.scale_px *= scale;
	s->cam.cx = (s->cam.cx + 0.5) * scale - 0.5;
	s->cam.cy = (s->cam.cy + 0.5) * scale - 0.5;
	memcpy(s->tcam.r, s->cam.r, sizeof(s->tcam.r));
	mo_mat_vec(s->cam.r, s->cam.pos, s->tcam.t);
	for (int i = 0; i < 3; i++)
		s->tcam.t[i] = -s->tcam.t[i];
	s->tcam.scale = s->cam.scale_px;
	s->tcam.cx = s->cam.cx;
	s->tcam.cy = s->cam.cy;
	if (rnd_body_create(s->m, 0, shape, &s->rb))
		return -1;
	rnd_look_default(&look);
	look.texture = RND_TEX_NOISE;
	look.contrast = 0.6;
	look.seed = 3;
	if (rnd_renderer_create(s->rb, &look, s->w, s->h, &s->rr))
		return -1;
	s->prior = mo_motion_clone(s->m);
	for (int k = 1, n = 0; k < s->m->n_joints; k++) {
		if (s->prior->joints[k].end_site)
			continue;
		double f = (n++ & 1) ? 0.8 : 1.2;
		for (int i = 0; i < 3; i++)
			s->prior->joints[k].offset[i] *= f;
	}
	if (rnd_body_create(s->prior, 20, shape, &s->prior_body))
		return -1;
	s->n_caps = s->prior_body->n_segments;
	s->caps = calloc((size_t)s->n_caps, sizeof(*s->caps));
	body_capsules(s->prior_body, 1, s->caps, s->n_caps);
	for (int f = 0; f < MAX_FRAMES; f++)
		s->img[f] = malloc((size_t)s->w * s->h);
	return 0;
}

static void scene_destroy(struct scene *s)
{
	for (int f = 0; f < MAX_FRAMES; f++)
		free(s->img[f]);
	free(s->caps);
	rnd_body_destroy(s->prior_body);
	rnd_renderer_destroy(s->rr);
	rnd_body_destroy(s->rb);
	mo_motion_destroy(s->prior);
	mo_motion_destroy(s->m);
}

/* Renders n frames from source frame `first` in steps of `step` with sensor noise sigma. */
static void render(struct scene *s, int n, double first, double step, double noise)
{
	struct mo_xform *world = calloc((size_t)s->m->n_joints, sizeof(*world));
	struct mo_xform *scratch = calloc((size_t)s->m->n_joints, sizeof(*scratch));

	s->first = first;
	s->step = step;
	for (int f = 0; f < n; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .noise_sigma = noise, .frame_key = (uint64_t)f + 1 };
		rnd_pose_at(s->m, first + step * f, world, scratch);
		rnd_render_image(s->rr, &s->cam, &smp, 1, &ex, s->img[f]);
		s->fr[f] = (struct frame){ .luma = s->img[f], .width = s->w, .height = s->h, .stride = s->w };
		s->fp[f] = &s->fr[f];
	}
	free(world);
	free(scratch);
}

/* Solves n frames; prints one table row. Returns the solve's CPU ms. */
static double solve_row(struct scene *s, int n, double noise, const char *label)
{
	/* SOLVE_BENCH_REFINE=N: the Gauss-Newton refinement, N steps at most */
	struct skel_planar_config cfg = { .width = s->w, .height = s->h,
					  .refine = getenv("SOLVE_BENCH_REFINE") ? (unsigned)atoi(getenv("SOLVE_BENCH_REFINE")) : 0 };
	struct skel_planar *sp;
	int nj = s->m->n_joints;
	struct skel_joint_fit *fits = calloc((size_t)nj, sizeof(*fits));
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	/* the first frame's pose: integral source frames, so mo_frame gives it */
	const double *values0 = mo_frame(s->m, (size_t)s->first);

	if (skel_planar_create(&cfg, &sp)) {
		free(fits);
		free(world);
		return -1;
	}
	double t0 = now_cpu();
	int r = skel_planar_solve(sp, s->fp, n, s->prior, values0, &s->tcam, s->caps, s->n_caps, fits, NULL);
	double ms = 1e3 * (now_cpu() - t0);
	mo_fk(s->m, values0, world);
	printf("| %-10s | %3d | %4.1f |", label, n, noise);
	int solved = 0, within = 0;
	double worst = 0;
	for (int i = 0; i < N_REPORT; i++) {
		int k = mo_find_joint(s->m, report_joints[i]);
		double uv[2];
		trk_camera_project(&s->tcam, world[k].t, uv, NULL);
		double e = hypot(fits[k].uv[0] - uv[0], fits[k].uv[1] - uv[1]);
		if (r == 0 && fits[k].status == SKEL_SOLVED) {
			printf(" %5.2f |", e);
			solved++;
			within += e < 1.0 * s->w / 640.0;
			worst = fmax(worst, e);
		} else {
			printf(" %-5.5s |", r ? "refus" : skel_status_name(fits[k].status));
		}
	}
	printf(" %d (%d) | %7.1f |\n", solved, within, ms);
	skel_planar_destroy(sp);
	free(fits);
	free(world);
	return ms;
}


/* Tracks frames[0..n) of the render with the chain tracker (bench/track_bench's settings, the
 * defaults of mocap track) on skeleton skel with capsules caps, from the true channel values
 * of the first frame; returns the 2D joint error against the true skeleton (mean over the
 * joints and frames 1..n-1, the mean over the last frame, and the mean over the joints mask
 * selects) in *mean, *last and *mean_mask. */
static int track_error(struct scene *s, int n, const struct mo_motion *skel, const struct trk_body *body,
		       const int *map, int n_free, const struct trk_capsule *caps, int n_caps, const int *mask,
		       double *mean, double *last, double *mean_mask, double *ms_per_frame)
{
	struct trk_track_config cfg = { .width = s->w, .height = s->h, .iterations = 8, .prior = 1e-3,
					.scale_prior = 1e6 };
	struct trk_track *tt = NULL;
	int nj = s->m->n_joints, nc = s->m->n_channels;
	struct mo_xform *wt = calloc((size_t)nj, sizeof(*wt)), *we = calloc((size_t)nj, sizeof(*we));
	struct mo_xform *scratch = calloc((size_t)nj, sizeof(*scratch));
	double *values = calloc((size_t)nc, sizeof(double)), *rv = calloc((size_t)nc + 1, sizeof(double));
	struct trk_camera cam = s->tcam;
	double sum = 0, cpu = 0, msum = 0;
	long cnt = 0, mcnt = 0;
	int rc = -1;

	memcpy(values, mo_frame(s->m, (size_t)s->first), (size_t)nc * sizeof(double));
	for (int k = 0; k < n_free; k++)
		rv[k] = values[map[k]];
	if (trk_track_create(&cfg, body, caps, n_caps, &tt) || trk_track_start(tt, s->fp[0], rv, &cam))
		goto done;
	for (int f = 1; f < n; f++) {
		struct trk_track_result res;
		double t0 = now_cpu(), fsum = 0;

		trk_track_step(tt, s->fp[f], rv, &cam, &res);
		cpu += now_cpu() - t0;
		for (int k = 0; k < n_free; k++)
			values[map[k]] = rv[k];
		mo_fk(skel, values, we);
		rnd_pose_at(s->m, s->first + s->step * f, wt, scratch);
		for (int j = 0; j < nj; j++) {
			double a[2], b[2];

			trk_camera_project(&cam, we[j].t, a, NULL);
			trk_camera_project(&s->tcam, wt[j].t, b, NULL);
			double e = hypot(a[0] - b[0], a[1] - b[1]);

			fsum += e;
			if (mask[j]) {
				msum += e;
				mcnt++;
			}
		}
		sum += fsum;
		cnt += nj;
		*last = fsum / nj;
		if (getenv("SOLVE_BENCH_DEBUG"))
			fprintf(stderr, "f%d %s it %u rms %.1f px %zu err %.2f\n", f, trk_status_name(res.status),
				res.iterations, res.rms_residual, res.pixels, fsum / nj);
	}
	*mean = sum / (double)cnt;
	*mean_mask = mcnt ? msum / (double)mcnt : NAN;
	*ms_per_frame = 1e3 * cpu / (n - 1);
	rc = 0;
done:
	trk_track_destroy(tt);
	free(wt);
	free(we);
	free(scratch);
	free(values);
	free(rv);
	return rc;
}

/* The figure: the tracker's 2D joint error on the same render with the perturbed
 * (prior) skeleton, with the skeleton skel_solve_take solved from the first n_solve frames,
 * and with the true one (the floor). n frames from source frame 20. */
static void tracker_figure(struct scene *s, int n, int n_solve, double step)
{
	/* The figure moves in the image plane: the root's turns out of it are held (at 0), as
	 * mocap track --hold would. */
	static const char hold[] = "Pelvis.Xrotation,Pelvis.Yrotation";
	struct skel_planar_config cfg = { .width = s->w, .height = s->h };
	struct skel_planar *sp = NULL;
	struct skel_take take = { 0 };
	struct trk_body *tb_prior = NULL, *tb_true = NULL;
	struct trk_capsule *caps_true = calloc((size_t)s->rb->n_segments, sizeof(*caps_true));
	int *map = calloc((size_t)s->m->n_channels + 1, sizeof(int)), *map_true = calloc((size_t)s->m->n_channels + 1, sizeof(int));
	int n_free = 0, n_free_true = 0;
	double mean, last, ms, mm;
	int *mask = calloc((size_t)s->m->n_joints, sizeof(int));

	body_capsules(s->rb, 1, caps_true, s->rb->n_segments);
	render(s, n, 20, step, 0);
	double t0 = now_cpu();
	int r = skel_planar_create(&cfg, &sp) ? -1
		: skel_solve_take(sp, s->fp, n_solve, s->prior, mo_frame(s->m, 20), &s->tcam, s->caps, s->n_caps,
				  hold, &take);
	double solve_ms = 1e3 * (now_cpu() - t0);
	if (r && r != -ENODATA) {
		printf("skel_solve_take failed (%d)\n", r);
		goto done;
	}
	for (int k = 0; k < s->m->n_joints; k++)
		mask[k] = take.fits[k].status == SKEL_SOLVED;
	if (trk_body_create_held(s->prior, hold, mo_frame(s->m, 20), &tb_prior, map, &n_free) ||
	    trk_body_create_held(s->m, hold, mo_frame(s->m, 20), &tb_true, map_true, &n_free_true))
		goto done;
	printf("tracker on the %ux%u hop, %d frames from source frame 20 at %.2f source frames per frame,\n"
	       "started at the true pose, %s held;\n"
	       "skeleton solved by skel_solve_take on the first %d frames (%d joints solved, %.0f ms CPU).\n"
	       "2D joint error against the truth, px: all %d joints (End Sites included), and the solved ones:\n\n",
	       s->w, s->h, n, step, hold, n_solve, take.n_solved, solve_ms, s->m->n_joints);
	printf("| skeleton | mean error | last frame | solved joints | track ms/frame |\n|---|---|---|---|---|\n");
	if (!track_error(s, n, s->prior, tb_prior, map, n_free, s->caps, s->n_caps, mask, &mean, &last, &mm, &ms))
		printf("| prior (bones +-20 %%) | %.2f | %.2f | %.2f | %.1f |\n", mean, last, mm, ms);
	if (!track_error(s, n, take.skel, take.body, take.map, take.n_free, take.caps, take.n_caps, mask, &mean, &last, &mm, &ms))
		printf("| solved | %.2f | %.2f | %.2f | %.1f |\n", mean, last, mm, ms);
	if (!track_error(s, n, s->m, tb_true, map_true, n_free_true, caps_true, s->rb->n_segments, mask, &mean, &last, &mm, &ms))
		printf("| true | %.2f | %.2f | %.2f | %.1f |\n", mean, last, mm, ms);
	printf("\n");
done:
	skel_take_release(&take);
	skel_planar_destroy(sp);
	trk_body_destroy(tb_prior);
	trk_body_destroy(tb_true);
	free(caps_true);
	free(map);
	free(map_true);
	free(mask);
}

static void header(const struct scene *s, size_t first)
{
	struct mo_xform *world = calloc((size_t)s->prior->n_joints, sizeof(*world));
	mo_fk(s->m, mo_frame(s->m, first), world);
	struct mo_xform *pw = calloc((size_t)s->prior->n_joints, sizeof(*pw));
	mo_fk(s->prior, mo_frame(s->m, first), pw);
	printf("| case       |   N | noise |");
	for (int i = 0; i < N_REPORT; i++)
		printf(" %-5.5s |", report_joints[i]);
	printf(" solved (<1px@640) | CPU ms |\n|---|---|---|");
	for (int i = 0; i < N_REPORT; i++)
		printf("---|");
	printf("---|---|\n| prior      |     |      |");
	for (int i = 0; i < N_REPORT; i++) {
		int k = mo_find_joint(s->m, report_joints[i]);
		double a[2], b[2];
		trk_camera_project(&s->tcam, world[k].t, a, NULL);
		trk_camera_project(&s->tcam, pw[k].t, b, NULL);
		printf(" %5.2f |", hypot(a[0] - b[0], a[1] - b[1]));
	}
	printf("  |  |\n");
	free(world);
	free(pw);
}

/* ---- --3d: the 3D image side on real motion (CMU walk and dance) ------------------------ */

/* Bones whose length the 3D solve recovers (both ends are solved joints): named by the joint
 * at their far end (its OFFSET is the bone), and the hinges whose axes are compared. */
static const char *const bones3d[] = { "LeftLeg", "LeftFoot", "RightLeg", "RightFoot",
				       "LeftForeArm", "LeftHand", "RightForeArm", "RightHand" };
#define N_BONES3D (int)(sizeof(bones3d) / sizeof(bones3d[0]))
static const char *const hinges3d[] = { "LeftLeg", "RightLeg", "LeftForeArm", "RightForeArm" };
#define N_HINGES3D (int)(sizeof(hinges3d) / sizeof(hinges3d[0]))

static double norm3(const double v[3])
{
	return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

/* The truth's hinge axis of joint k (world, frame `first`): the rank-1 fit of the true
 * relative rotations M_p,j^-1 M_k,j over the frames the solve sees (a real knee is not an
 * exact hinge; *conf gets how close to one it is). */
static int true_axis(const struct mo_motion *m, int k, double first, double step, int n, double axis[3],
		     double *conf)
{
	int nj = m->n_joints, p = m->joints[k].parent, t = n - 1;
	struct mo_xform *w0 = calloc((size_t)nj, sizeof(*w0)), *wj = calloc((size_t)nj, sizeof(*wj));
	struct mo_xform *scratch = calloc((size_t)nj, sizeof(*scratch));
	double *a = calloc((size_t)5 * (size_t)t, sizeof(double));
	struct skel_hinge h;

	rnd_pose_at(m, first, w0, scratch);
	for (int j = 1; j < n; j++) {
		double rp[9], rk[9], rel[9], tmp[9], rv[3];
		rnd_pose_at(m, first + step * j, wj, scratch);
		/* segment motions in world: W_j W_0^-1; relative: R_p0 R_pj^T R_kj R_k0^T */
		mo_mat_transpose(wj[p].r, tmp);
		mo_mat_mul(w0[p].r, tmp, rp);
		mo_mat_transpose(w0[k].r, tmp);
		mo_mat_mul(wj[k].r, tmp, rk);
		mo_mat_mul(rp, rk, rel);
		mo_mat_to_rotvec(rel, rv);
		for (int i = 0; i < 3; i++)
			a[i * t + j - 1] = rv[i];
	}
	int r = skel_factor_hinge(a, 5, t, NULL, NULL, &h, NULL);
	memcpy(axis, h.omega, sizeof(h.omega));
	*conf = h.confidence;
	free(w0);
	free(wj);
	free(scratch);
	free(a);
	return r;
}

struct scene3d {
	struct mo_motion *m, *prior;
	struct rnd_body *rb, *pb;
	struct rnd_renderer *rr;
	struct rnd_camera cam;
	struct trk_camera tcam;
	struct rnd_look look; /* the renderer borrows it */
	struct trk_capsule *caps;
	int n_caps;
	unsigned w, h;
	uint8_t *img[MAX_FRAMES];
	struct frame fr[MAX_FRAMES];
	const struct frame *fp[MAX_FRAMES];
};

static int scene3d_create(struct scene3d *s, const char *bvh, unsigned w, unsigned h, double first,
			  double last, double az)
{
	double lo[3], hi[3];

	memset(s, 0, sizeof(*s));
	if (mo_bvh_read(bvh, NULL, &s->m))
		return -1;
	s->w = w;
	s->h = h;
	if (rnd_body_create(s->m, (size_t)first, NULL, &s->rb))
		return -1;
	/* the prior: every bone alternately 20 % long and short */
	s->prior = mo_motion_clone(s->m);
	double pert = getenv("SOLVE_BENCH_PERTURB") ? atof(getenv("SOLVE_BENCH_PERTURB")) : 0.2;
	for (int k = 1, n = 0; k < s->m->n_joints; k++) {
		double f = (n++ & 1) ? 1 - pert : 1 + pert;
		for (int i = 0; i < 3; i++)
			s->prior->joints[k].offset[i] *= f;
	}
	if (rnd_body_create(s->prior, (size_t)first, NULL, &s->pb))
		return -1;
	s->n_caps = s->pb->n_segments < 254 ? s->pb->n_segments : 254;
	s->caps = calloc((size_t)s->n_caps, sizeof(*s->caps));
	body_capsules(s->pb, 1, s->caps, s->n_caps);
	s->cam = (struct rnd_camera){ .proj = RND_ORTHO, .width = w, .height = h };
	rnd_body_bounds(s->rb, s->m, (size_t)first, (size_t)last + 1, 4, lo, hi);
	rnd_camera_frame_box(&s->cam, az, 10, lo, hi, 0.05);
	rnd_camera_scaled_ortho(&s->cam, s->cam.pos, s->tcam.r, s->tcam.t, &s->tcam.scale);
	s->tcam.cx = s->cam.cx;
	s->tcam.cy = s->cam.cy;
	rnd_look_default(&s->look);
	s->look.texture = RND_TEX_NOISE;
	s->look.contrast = 0.6;
	s->look.seed = 5;
	/* a finer pattern than the default 4 % of stature: the segments' fits need texture */
	s->look.texture_period = getenv("SOLVE_BENCH_TEX") ? atof(getenv("SOLVE_BENCH_TEX")) * s->rb->stature : 0;
	if (rnd_renderer_create(s->rb, &s->look, w, h, &s->rr))
		return -1;
	for (int f = 0; f < MAX_FRAMES; f++)
		s->img[f] = malloc((size_t)w * h);
	return 0;
}

static void scene3d_destroy(struct scene3d *s)
{
	for (int f = 0; f < MAX_FRAMES; f++)
		free(s->img[f]);
	free(s->caps);
	rnd_renderer_destroy(s->rr);
	rnd_body_destroy(s->pb);
	rnd_body_destroy(s->rb);
	mo_motion_destroy(s->prior);
	mo_motion_destroy(s->m);
}

static void scene3d_render(struct scene3d *s, int n, double first, double step)
{
	struct mo_xform *world = calloc((size_t)s->m->n_joints, sizeof(*world));
	struct mo_xform *scratch = calloc((size_t)s->m->n_joints, sizeof(*scratch));

	for (int f = 0; f < n; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .frame_key = (uint64_t)f + 1 };
		rnd_pose_at(s->m, first + step * f, world, scratch);
		rnd_render_image(s->rr, &s->cam, &smp, 1, &ex, s->img[f]);
		s->fr[f] = (struct frame){ .luma = s->img[f], .width = s->w, .height = s->h, .stride = s->w };
		s->fp[f] = &s->fr[f];
	}
	free(world);
	free(scratch);
}

/* One row: bone length errors (%, solved; the prior is +-20 %), hinge axis errors (degrees),
 * joints solved, CPU ms. */
static void solve3d_row(struct scene3d *s, const char *label, int n, double first, double step)
{
	int nj = s->m->n_joints, solved = 0;
	/* the kinds: knees and elbows hinges, hips and shoulders balls, the rest AUTO */
	enum skel_joint_kind *kinds = calloc((size_t)nj, sizeof(*kinds));
	for (int k = 0; k < nj; k++) {
		const char *nm = s->m->joints[k].name;
		if (!strcmp(nm, "LeftLeg") || !strcmp(nm, "RightLeg") || !strcmp(nm, "LeftForeArm") ||
		    !strcmp(nm, "RightForeArm"))
			kinds[k] = SKEL_KIND_HINGE;
		else if (!strcmp(nm, "LeftUpLeg") || !strcmp(nm, "RightUpLeg") || !strcmp(nm, "LeftArm") ||
			 !strcmp(nm, "RightArm"))
			kinds[k] = SKEL_KIND_BALL;
	}
	struct skel_solve3d_config cfg = { .width = s->w, .height = s->h, .kinds = kinds,
					    .window = getenv("SOLVE_BENCH_WINDOW") ? (unsigned)atoi(getenv("SOLVE_BENCH_WINDOW")) : 0 };
	struct skel_solve3d *sv;
	struct skel_joint3d *fits = calloc((size_t)nj, sizeof(*fits));
	struct mo_motion *out = NULL;
	/* values0: the pose at the first frame (integral source frames) */
	const double *values0 = mo_frame(s->m, (size_t)first);

	if (skel_solve3d_create(&cfg, &sv)) {
		free(fits);
		free(kinds);
		return;
	}
	double t0 = now_cpu();
	int r = skel_solve3d_solve(sv, s->fp, n, s->prior, values0, &s->tcam, s->caps, s->n_caps, fits, &out);
	double ms = 1e3 * (now_cpu() - t0);
	for (int k = 0; k < nj; k++)
		solved += fits[k].status == SKEL_SOLVED;
	printf("| %-6s | %3d |", label, n);
	double worst = 0;
	for (int i = 0; i < N_BONES3D; i++) {
		int k = mo_find_joint(s->m, bones3d[i]), p = k >= 0 ? s->m->joints[k].parent : -1;
		if (k < 0 || r || fits[k].status != SKEL_SOLVED || fits[p].status != SKEL_SOLVED) {
			printf("   -   |");
			continue;
		}
		double e = 100 * (norm3(out->joints[k].offset) / norm3(s->m->joints[k].offset) - 1);
		worst = fmax(worst, fabs(e));
		printf(" %+5.1f |", e);
	}
	printf(" %4.1f |", worst);
	for (int i = 0; i < N_HINGES3D; i++) {
		int k = mo_find_joint(s->m, hinges3d[i]);
		double ax[3], conf;
		if (k < 0 || r || fits[k].status != SKEL_SOLVED || fits[k].ball ||
		    true_axis(s->m, k, first, step, n, ax, &conf)) {
			printf("   -   |");
			continue;
		}
		double c = fabs(ax[0] * fits[k].axis[0] + ax[1] * fits[k].axis[1] + ax[2] * fits[k].axis[2]);
		printf(" %5.1f |", acos(fmin(1, c)) * 180 / M_PI);
	}
	{
		/* every solved joint's image distance at frame 0 from the truth, against the prior's */
		struct mo_xform *wt = calloc((size_t)nj, sizeof(*wt));
		double se = 0, sp = 0;
		mo_fk(s->m, values0, wt);
		for (int k = 0; k < nj; k++) {
			double a[2], b[2], c[2];
			if (fits[k].status != SKEL_SOLVED)
				continue;
			trk_camera_project(&s->tcam, fits[k].pos, a, NULL);
			trk_camera_project(&s->tcam, fits[k].prior_pos, b, NULL);
			trk_camera_project(&s->tcam, wt[k].t, c, NULL);
			se += hypot(a[0] - c[0], a[1] - c[1]);
			sp += hypot(b[0] - c[0], b[1] - c[1]);
		}
		free(wt);
		if (solved)
			printf(" %2d | %5.1f (%5.1f) | %7.1f |\n", solved, se / solved, sp / solved, ms);
		else
			printf(" %2d |   -   | %7.1f |\n", solved, ms);
	}
	if (getenv("SOLVE_BENCH_DEBUG")) {
		struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
		mo_fk(s->m, values0, world);
		for (int k = 0; k < nj; k++) {
			double d[3], dp[3];
			for (int i = 0; i < 3; i++) {
				d[i] = (fits[k].pos[i] - world[k].t[i]) * s->tcam.scale;
				dp[i] = (fits[k].prior_pos[i] - world[k].t[i]) * s->tcam.scale;
			}
			fprintf(stderr, "%-14s %-12s %s par %2d conf %.3f px %4zu rms %5.2f err %6.2f px (prior %6.2f) rot %.1f\n",
				s->m->joints[k].name, skel_status_name(fits[k].status), fits[k].ball ? "ball " : "hinge",
				fits[k].parent_segment, fits[k].hinge.confidence, fits[k].pixels, fits[k].rms_residual,
				norm3(d), norm3(dp), fits[k].hinge.max_rotation_rad * 180 / M_PI);
		}
		free(world);
	}
	mo_motion_destroy(out);
	skel_solve3d_destroy(sv);
	free(fits);
	free(kinds);
}

static int bench3d(const char *data, unsigned w, unsigned h, const int *ns, int n_ns)
{
	static const struct {
		const char *label, *file;
		double first, step, az;
	} clips[] = {
		{ "walk", "bvh/cmu_07_01_walk.bvh", 1, 2, 80 }, /* frame 0 is a T-pose; from the side */
		{ "dance", "bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh", 200, 4, 30 },
	};

	printf("### 3D image side, %ux%u, prior bones +-20 %%\n\n", w, h);
	printf("bone length error of the solved skeleton (%%, the prior's is +-20; '-': an end unsolved),\n"
	       "hinge axis error against the truth's rank-1 axis (degrees), joints solved and their mean\n"
	       "image distance at frame 0 from the truth (the prior's in brackets), solve CPU ms (one thread)\n\n");
	printf("| clip | N |");
	for (int i = 0; i < N_BONES3D; i++)
		printf(" %-5.5s |", bones3d[i]);
	printf(" worst %% |");
	for (int i = 0; i < N_HINGES3D; i++)
		printf(" ax %-5.5s |", hinges3d[i]);
	printf(" solved | their image error px (prior's) | CPU ms |\n|---|---|");
	for (int i = 0; i < N_BONES3D + 1 + N_HINGES3D + 3; i++)
		printf("---|");
	printf("\n");
	for (size_t c = 0; c < sizeof(clips) / sizeof(clips[0]); c++) {
		char path[1024];
		struct scene3d s;
		int most = 0;
		for (int i = 0; i < n_ns; i++)
			most = ns[i] > most ? ns[i] : most;
		snprintf(path, sizeof(path), "%s/%s", data, clips[c].file);
		/* framed on the longest case's range so every row sees the same image scale */
		if (scene3d_create(&s, path, w, h, clips[c].first, clips[c].first + clips[c].step * (MAX_FRAMES - 1),
				   getenv("SOLVE_BENCH_AZ") ? atof(getenv("SOLVE_BENCH_AZ")) : clips[c].az)) {
			fprintf(stderr, "solve_bench: cannot set up %s\n", path);
			return 1;
		}
		scene3d_render(&s, most, clips[c].first, getenv("SOLVE_BENCH_STEP") ? atof(getenv("SOLVE_BENCH_STEP")) : clips[c].step);
		if (getenv("SOLVE_BENCH_PGM")) {
			FILE *fp = fopen(getenv("SOLVE_BENCH_PGM"), "wb");
			if (fp) {
				fprintf(fp, "P5\n%u %u\n255\n", w, h);
				fwrite(s.img[0], 1, (size_t)w * h, fp);
				fclose(fp);
			}
		}
		for (int i = 0; i < n_ns; i++)
			solve3d_row(&s, clips[c].label, ns[i], clips[c].first, clips[c].step);
		scene3d_destroy(&s);
	}
	printf("\n");
	return 0;
}

/* ---- --chain: offsets through the tracker's chain (skel_chain_solve) on the CMU renders -- */

#define HOLD_CMU "*HipJoint,*Shoulder"

/* the tracker's prior for the 2D error figures: the tracks are chaotic, so CHAIN_TRACK_RUNS=3
 * repeats them at 1e-3 x (1, 1.03, 0.97) as track_bench does, for their spread */
static double chain_figure_prior = 1e-3;

static struct trk_track_config chain_track_config(unsigned w, unsigned h)
{
	/* mocap track's defaults with the silhouette (the renders' flat background), scale held */
	struct trk_track_config c = { .width = w, .height = h, .iterations = 8, .prior = chain_figure_prior,
				      .scale_prior = 1e6, .silhouette = 1, .coverage = 0.3 };
	return c;
}

/* Tracks frames[0..n) of the render on skeleton skel (capsules caps) from the true pose of
 * frame 0 with the chain settings; the mean 2D joint error against the truth over frames
 * 1..n-1 and all joints but End Sites (px), and frames lost. */
static int chain_track_error(struct scene3d *s, struct trk_bg *bg, int n, double first, double step,
			     const struct mo_motion *skel, const struct trk_capsule *caps, int n_caps, double *mean,
			     double *last, int *lost, double *fit)
{
	struct trk_track_config cfg = chain_track_config(s->w, s->h);
	struct trk_track *tt = NULL;
	struct trk_body *tb = NULL;
	int nj = s->m->n_joints, nc = s->m->n_channels, n_free = 0, rc = -1, cnt = 0;
	int *map = calloc((size_t)nc + 1, sizeof(int));
	struct mo_xform *wt = calloc((size_t)nj, sizeof(*wt)), *we = calloc((size_t)nj, sizeof(*we));
	struct mo_xform *scratch = calloc((size_t)nj, sizeof(*scratch));
	double *values = calloc((size_t)nc, sizeof(double)), *rv = calloc((size_t)nc + 1, sizeof(double));
	struct trk_camera cam = s->tcam;
	double sum = 0, iou = 0, rms = 0;

	*lost = 0;
	memcpy(values, mo_frame(s->m, (size_t)first), (size_t)nc * sizeof(double));
	if (trk_body_create_held(skel, HOLD_CMU, values, &tb, map, &n_free))
		goto done;
	for (int k = 0; k < n_free; k++)
		rv[k] = values[map[k]];
	if (trk_track_create(&cfg, tb, caps, n_caps, &tt) || trk_track_set_background(tt, bg) ||
	    trk_track_start(tt, s->fp[0], rv, &cam))
		goto done;
	for (int f = 1; f < n; f++) {
		struct trk_track_result res;
		double fsum = 0;
		int fc = 0;

		trk_track_step(tt, s->fp[f], rv, &cam, &res);
		*lost += res.lost;
		iou += res.iou;
		rms += res.rms_residual;
		for (int k = 0; k < n_free; k++)
			values[map[k]] = rv[k];
		mo_fk(skel, values, we);
		rnd_pose_at(s->m, first + step * f, wt, scratch);
		for (int j = 0; j < nj; j++) {
			double a[2], b[2];
			if (s->m->joints[j].end_site)
				continue;
			trk_camera_project(&cam, we[j].t, a, NULL);
			trk_camera_project(&s->tcam, wt[j].t, b, NULL);
			fsum += hypot(a[0] - b[0], a[1] - b[1]);
			fc++;
		}
		sum += fsum;
		cnt += fc;
		*last = fsum / fc;
	}
	*mean = sum / cnt;
	fit[0] = iou / (n - 1);
	fit[1] = rms / (n - 1);
	rc = 0;
done:
	trk_track_destroy(tt);
	trk_body_destroy(tb);
	free(map);
	free(wt);
	free(we);
	free(scratch);
	free(values);
	free(rv);
	return rc;
}

static void chain_row(struct scene3d *s, struct trk_bg *bg, const char *label, int n, double first, double step)
{
	int nj = s->m->n_joints, solved = 0, measured = 0, within = 0, better = 0;
	struct skel_chain_config cfg = {
		.track = chain_track_config(s->w, s->h), .bg = bg, .hold = HOLD_CMU,
		.passes = getenv("CHAIN_PASSES") ? (unsigned)atoi(getenv("CHAIN_PASSES")) : 0,
		.reset = getenv("CHAIN_RESET") ? atoi(getenv("CHAIN_RESET")) : 0,
		.all_at_once = getenv("CHAIN_ALL") ? atoi(getenv("CHAIN_ALL")) : 0,
		.joint_margin = getenv("CHAIN_MARGIN") ? atof(getenv("CHAIN_MARGIN")) : 0,
		.max_split = getenv("CHAIN_SPLIT") ? atof(getenv("CHAIN_SPLIT")) : 0,
		.method = getenv("CHAIN_METHOD") ? (enum skel_chain_method)atoi(getenv("CHAIN_METHOD")) : SKEL_CHAIN_SEARCH,
		.abort_margin = getenv("CHAIN_ABORT") ? atof(getenv("CHAIN_ABORT")) : 0,
		.search_sweeps = getenv("CHAIN_SEARCH") ? (unsigned)atoi(getenv("CHAIN_SEARCH")) : 0,
		.search_coarse = getenv("CHAIN_COARSE") ? (unsigned)atoi(getenv("CHAIN_COARSE")) : 0,
		.search_full_size = getenv("CHAIN_FULL") ? atoi(getenv("CHAIN_FULL")) : 0,
		.consecutive = getenv("CHAIN_CONSECUTIVE") ? atoi(getenv("CHAIN_CONSECUTIVE")) : 0,
		.limits = getenv("CHAIN_LIMITS") ? atoi(getenv("CHAIN_LIMITS")) : 0,
		.offset_prior = getenv("CHAIN_OFFSET_PRIOR") ? atof(getenv("CHAIN_OFFSET_PRIOR")) : 0,
	};
	struct skel_chain_fit *fits = calloc((size_t)nj, sizeof(*fits));
	struct mo_motion *out = NULL;
	const double *values0 = mo_frame(s->m, (size_t)first);
	double worst = 0, sum_abs = 0, sum_prior = 0;
	struct skel_chain_summary sumr;

	cfg.no_verify = getenv("CHAIN_NOVERIFY") ? atoi(getenv("CHAIN_NOVERIFY")) : 0;
	if (getenv("CHAIN_SIL"))
		cfg.track.silhouette = atof(getenv("CHAIN_SIL"));
	if (getenv("CHAIN_COV"))
		cfg.track.coverage = atof(getenv("CHAIN_COV"));
	double t0 = now_cpu();
	/* SOLVE_BENCH_SOLVE_N=K: solve on the first K frames only (the appliance's warm-up), and
	 * still track all n with the answer */
	int n_solve = getenv("SOLVE_BENCH_SOLVE_N") && atoi(getenv("SOLVE_BENCH_SOLVE_N")) >= 3 &&
				      atoi(getenv("SOLVE_BENCH_SOLVE_N")) < n ? atoi(getenv("SOLVE_BENCH_SOLVE_N")) : n;
	int r = skel_chain_solve(&cfg, s->fp, n_solve, s->prior, values0, &s->tcam, s->caps, s->n_caps, fits, &sumr, &out);
	double ms = 1e3 * (now_cpu() - t0);
	if (r && r != -ENODATA) {
		printf("| %s | %d | skel_chain_solve failed (%d) |\n", label, n, r);
		free(fits);
		return;
	}
	for (int k = 0; k < nj; k++) {
		double lt = norm3(s->m->joints[k].offset);
		if (fits[k].status != SKEL_SOLVED)
			continue;
		solved++;
		if (lt < 1e-9)
			continue;
		double e = 100 * (norm3(out->joints[k].offset) / lt - 1);
		double ep = 100 * (norm3(s->prior->joints[k].offset) / lt - 1);
		measured++;
		within += fabs(e) <= 5;
		better += fabs(e) < fabs(ep);
		worst = fmax(worst, fabs(e));
		sum_abs += fabs(e);
		sum_prior += fabs(ep);
	}
	if (getenv("SOLVE_BENCH_FIT"))
		fprintf(stderr, "%s %d verify prior %.4f solved %.4f reverted %d evaluations %d\n", label, n, sumr.fit_prior, sumr.fit_solved,
			sumr.reverted, sumr.evaluations);
	printf("| %-5s | %3d | %2d | %d of %d | %d | %5.1f (%4.1f) | %5.1f |", label, n, solved, within, measured, better,
	       measured ? sum_abs / measured : 0, measured ? sum_prior / measured : 0, worst);
	for (int i = 0; i < N_HINGES3D; i++) {
		/* rank-1 axis (the rows) / bend axis (every method), degrees from the truth's */
		int k = mo_find_joint(s->m, hinges3d[i]);
		double ax[3], conf;
		if (k < 0 || true_axis(s->m, k, first, step, n, ax, &conf)) {
			printf("   -   |");
			continue;
		}
		double c = fabs(ax[0] * fits[k].axis[0] + ax[1] * fits[k].axis[1] + ax[2] * fits[k].axis[2]);
		double cb = fabs(ax[0] * fits[k].bend_axis[0] + ax[1] * fits[k].bend_axis[1] + ax[2] * fits[k].bend_axis[2]);
		if (fits[k].status == SKEL_SOLVED && fits[k].axis_confidence >= 0.5)
			printf(" %.1f /", acos(fmin(1, c)) * 180 / M_PI);
		else
			printf(" - /");
		/* the bend axis with its planarity and the bend it saw (not judged here: the
		 * doc's table says where it means something) */
		printf(" %.1f (%.2f, %.0f deg) |", acos(fmin(1, cb)) * 180 / M_PI, fits[k].bend_confidence,
		       fits[k].bend_deg);
	}
	/* the tracker's 2D error with the perturbed skeleton and the solved one (same settings) */
	struct trk_capsule *cs = calloc((size_t)s->n_caps, sizeof(*cs));
	double mp = NAN, lp = NAN, msv = NAN, ls = NAN;
	int lostp = 0, losts = 0;
	memcpy(cs, s->caps, (size_t)s->n_caps * sizeof(*cs));
	skel_capsules_follow(s->prior, out, cs, s->n_caps);
	double t1 = now_cpu();
	double fp[2], fs[2], ft[2];
	chain_track_error(s, bg, n, first, step, s->prior, s->caps, s->n_caps, &mp, &lp, &lostp, fp);
	double track_ms = 1e3 * (now_cpu() - t1) / (n - 1);
	chain_track_error(s, bg, n, first, step, out, cs, s->n_caps, &msv, &ls, &losts, fs);
	/* the floor: the true skeleton with the renderer's own capsules */
	struct trk_capsule *ct = calloc((size_t)s->rb->n_segments, sizeof(*ct));
	double mt = NAN, ltr = NAN;
	int lostt = 0, nct = s->rb->n_segments < 254 ? s->rb->n_segments : 254;
	body_capsules(s->rb, 1, ct, nct);
	chain_track_error(s, bg, n, first, step, s->m, ct, nct, &mt, &ltr, &lostt, ft);
	if (getenv("SOLVE_BENCH_FIT"))
		fprintf(stderr, "%s %d fit iou/rms prior %.4f %.3f solved %.4f %.3f true %.4f %.3f\n", label, n, fp[0], fp[1],
			fs[0], fs[1], ft[0], ft[1]);
	if (getenv("CHAIN_TRACK_RUNS") && atoi(getenv("CHAIN_TRACK_RUNS")) > 1) {
		/* the same comparison at the perturbed tracker priors: is the gain beyond the spread? */
		static const double f[] = { 1.03, 0.97 };
		fprintf(stderr, "%s %d 2D px perturbed / solved / true at prior 1e-3: %.2f / %.2f / %.2f\n", label, n, mp,
			msv, mt);
		for (int run = 0; run < 2; run++) {
			double a, b, c, l;
			int lo;
			chain_figure_prior = 1e-3 * f[run];
			chain_track_error(s, bg, n, first, step, s->prior, s->caps, s->n_caps, &a, &l, &lo, fp);
			chain_track_error(s, bg, n, first, step, out, cs, s->n_caps, &b, &l, &lo, fs);
			chain_track_error(s, bg, n, first, step, s->m, ct, nct, &c, &l, &lo, ft);
			fprintf(stderr, "%s %d 2D px perturbed / solved / true at prior %.2fe-3: %.2f / %.2f / %.2f\n", label,
				n, f[run], a, b, c);
		}
		chain_figure_prior = 1e-3;
	}
	free(ct);
	printf(" %.2f / %.2f (%.2f) | %.2f / %.2f (%.2f) | %d / %d (%d) | %7.0f | %.1f |\n", mp, msv, mt, lp, ls, ltr, lostp,
	       losts, lostt, ms, track_ms);
	if (getenv("SOLVE_BENCH_DEBUG"))
		for (int k = 0; k < nj; k++) {
			double lt = norm3(s->m->joints[k].offset);
			if (fits[k].status == SKEL_NO_MOTION && !fits[k].pairs)
				continue;
			fprintf(stderr, "%-14s %-12s free %d cond %.3f pairs %3d rot %7.1f rms %.4f step %.4f px %5zu |e| %.3f split %.3f len %+6.1f %% (prior %+5.1f) axconf %.2f\n",
				s->m->joints[k].name, skel_status_name(fits[k].status), fits[k].q_free, fits[k].conditioning,
				fits[k].pairs, fits[k].rotation_deg, fits[k].rms_residual, fits[k].rms_step, fits[k].pixels,
				fits[k].last_e, fits[k].split, lt > 0 ? 100 * (norm3(out->joints[k].offset) / lt - 1) : 0,
				lt > 0 ? 100 * (norm3(s->prior->joints[k].offset) / lt - 1) : 0, fits[k].axis_confidence);
		}
	free(cs);
	mo_motion_destroy(out);
	free(fits);
}

static int bench_chain(const char *data, unsigned w, unsigned h, const int *ns, int n_ns)
{
	static const struct {
		const char *label, *file;
		double first, step, az;
	} clips[] = {
		{ "walk", "bvh/cmu_07_01_walk.bvh", 1, 2, 80 },
		{ "dance", "bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh", 200, 4, 30 },
	};

	printf("### Offsets through the chain (skel_chain_solve), %ux%u, prior bones +-20 %%\n\n", w, h);
	printf("solved joints; bone lengths (the solved joints' OFFSETs) within 5 %% of the truth, of those\n"
	       "measurable; how many beat the prior; mean |error| %% (the prior's); worst %%; hinge axis error\n"
	       "(degrees; the truth's rank-1 confidence); the tracker's mean 2D joint error over the frames,\n"
	       "px, and at the last frame, with the perturbed / the solved skeleton, frames lost; solve CPU ms;\n"
	       "tracking ms/frame (prior skeleton)\n\n");
	printf("| clip | N | solved | within 5 %% | beat prior | mean %% (prior) | worst %% |");
	for (int i = 0; i < N_HINGES3D; i++)
		printf(" ax %s |", hinges3d[i]);
	printf(" 2D px perturbed / solved (true) | last frame | lost | solve ms | track ms/f |\n|---|---|---|---|---|---|---|");
	for (int i = 0; i < N_HINGES3D + 5; i++)
		printf("---|");
	printf("\n");
	for (size_t c = 0; c < sizeof(clips) / sizeof(clips[0]); c++) {
		char path[1024];
		struct scene3d s;
		struct trk_bg *bg = NULL;
		int most = 0;
		double step = getenv("SOLVE_BENCH_STEP") ? atof(getenv("SOLVE_BENCH_STEP")) : clips[c].step;
		/* CHAIN_CLIP=walk|dance: that clip only */
		if (getenv("CHAIN_CLIP") && strcmp(getenv("CHAIN_CLIP"), clips[c].label))
			continue;
		for (int i = 0; i < n_ns; i++)
			most = ns[i] > most ? ns[i] : most;
		snprintf(path, sizeof(path), "%s/%s", data, clips[c].file);
		if (scene3d_create(&s, path, w, h, clips[c].first, clips[c].first + step * (MAX_FRAMES - 1),
				   getenv("SOLVE_BENCH_AZ") ? atof(getenv("SOLVE_BENCH_AZ")) : clips[c].az) ||
		    trk_bg_create(w, h, &bg)) {
			fprintf(stderr, "solve_bench: cannot set up %s\n", path);
			return 1;
		}
		trk_bg_set_flat(bg, s.look.bg_level);
		scene3d_render(&s, most, clips[c].first, step);
		for (int i = 0; i < n_ns; i++)
			chain_row(&s, bg, clips[c].label, ns[i], clips[c].first, step);
		trk_bg_destroy(bg);
		scene3d_destroy(&s);
	}
	printf("\n");
	return 0;
}

int main(int argc, char **argv)
{
	/* --tracker: only the tracker figure (solved against perturbed skeleton) */
	int only_tracker = argc > 1 && !strcmp(argv[1], "--tracker");
	/* --speed: only the 100-frame 640x480 solve, three times (for profiling) */
	int only_speed = argc > 1 && !strcmp(argv[1], "--speed");
	double tracker_step = argc > 2 ? atof(argv[2]) : 0.5;
	int tracker_solve = argc > 3 ? atoi(argv[3]) : 10;
	const char *root = getenv("MOCAP_ROOT") ? getenv("MOCAP_ROOT") : ".";
	static const int frames[] = { 2, 4, 8, 10, 30 };
	static const double noises[] = { 0, 2, 5 };
	struct scene s;

	if (argc > 1 && !strcmp(argv[1], "--chain")) {
		/* --chain [N ...]: skel_chain_solve on the CMU walk and dance at 640x480 */
		const char *data = getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "../shared/data";
		int ns[8], n_ns = 0;
		for (int i = 2; i < argc && n_ns < 8; i++)
			if (atoi(argv[i]) >= 3 && atoi(argv[i]) <= MAX_FRAMES)
				ns[n_ns++] = atoi(argv[i]);
		if (!n_ns) {
			static const int def[] = { 30, 60, 100 };
			memcpy(ns, def, sizeof(def));
			n_ns = 3;
		}
		unsigned w = getenv("SOLVE_BENCH_W") ? (unsigned)atoi(getenv("SOLVE_BENCH_W")) : 640;
		return bench_chain(data, w, w * 3 / 4, ns, n_ns);
	}
	if (argc > 1 && !strcmp(argv[1], "--3d")) {
		/* --3d [N ...]: the 3D image side on the CMU walk and dance at 640x480 */
		const char *data = getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "../shared/data";
		int ns[8], n_ns = 0;
		for (int i = 2; i < argc && n_ns < 8; i++)
			if (atoi(argv[i]) >= 2 && atoi(argv[i]) <= MAX_FRAMES)
				ns[n_ns++] = atoi(argv[i]);
		if (!n_ns) {
			static const int def[] = { 10, 30, 60, 100 };
			memcpy(ns, def, sizeof(def));
			n_ns = 4;
		}
		unsigned w = getenv("SOLVE_BENCH_W") ? (unsigned)atoi(getenv("SOLVE_BENCH_W")) : 640;
		return bench3d(data, w, w * 3 / 4, ns, n_ns);
	}
	printf("solve_bench: planar hop figure, prior bones +-20 %%, from source frame 20; error = image\n"
	       "distance at the first frame from the true joint (px); unsolved joints show their status\n\n");
	for (unsigned scale = 2; scale >= 1; scale--) {
		if (scene_create(&s, root, scale)) {
			fprintf(stderr, "solve_bench: cannot set up the scene (run from the repo root)\n");
			return 1;
		}
		if (only_speed) {
			if (scale == 2) {
				render(&s, 100, 0, 0.85, 0);
				header(&s, 0);
				for (int rep = 0; rep < 3; rep++)
					solve_row(&s, 100, 0, "100 frames");
			}
			scene_destroy(&s);
			continue;
		}
		if (only_tracker) {
			tracker_figure(&s, 60, tracker_solve, tracker_step);
			scene_destroy(&s);
			continue;
		}
		printf("### %ux%u\n\n", s.w, s.h);
		header(&s, 20);
		for (size_t ni = 0; ni < sizeof(noises) / sizeof(noises[0]); ni++) {
			if (scale == 1 && ni > 0)
				break;
			render(&s, 30, 20, 1, noises[ni]);
			for (size_t fi = 0; fi < sizeof(frames) / sizeof(frames[0]); fi++) {
				char label[32];
				snprintf(label, sizeof(label), "hop@%u", s.w);
				solve_row(&s, frames[fi], noises[ni], label);
			}
		}
		printf("\n");
		/* speed: 100 frames, the hop at 0.85 source frames per frame */
		render(&s, 100, 0, 0.85, 0);
		printf("speed, %ux%u, from source frame 0:\n\n", s.w, s.h);
		header(&s, 0);
		double ms = solve_row(&s, 100, 0, "100 frames");
		printf("100 frames at %ux%u: %.1f ms CPU (goal 100 ms)\n\n", s.w, s.h, ms);
		tracker_figure(&s, 60, tracker_solve, tracker_step);
		scene_destroy(&s);
	}
	return 0;
}
