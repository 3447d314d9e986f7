/* SPDX-License-Identifier: MIT */
/* track_bench: the image-driven chain tracker against ground truth on rendered clips.
 *
 * Cases: the render fixtures in tests/fixtures/ (320x240, made by `mocap render` from real
 * mocap) and the CMU walk rendered here at 640x480 through `mocap render`. Each clip is tracked
 * from the true pose of its first frame, frame to frame, with the renderer's capsule shapes
 * (times --radius-scale). Per clip: joint-angle error (rotation channels of joints that own a
 * capsule, degrees), 2D joint position error against the truth's uv (visible joints, pixels),
 * its growth over the clip (drift), statuses, lost/recovered frames and the IoU with the
 * silhouette, and tracking time per frame (thread CPU time, the machine is shared).
 * Diagnostics: --oracle starts every step from the true previous pose (the error of one step),
 * --guess-truth starts it at the true pose of the new frame (is the minimum there?), --ambient A
 * renders the clip again with another ambient share (1: no shading), --plain with untextured
 * clothing, --noise S with sensor noise of S grey levels (both at ambient 0.3, the renders'
 * own, so --ambient 0.3 alone is their reference). Per-DOF priors: --twist-anchor G pulls each
 * DOF towards the start pose with G times its twist share squared (trk_twist_share),
 * --twist-prior G multiplies the prior towards frame t by 1 + G share^2, --limits clamps to
 * trk_cmu_limits (CMU skeletons). --reference W adds the appearance anchor's rows (the start
 * frame's support, trk_track_config.reference) and --refresh DEG its keyframes; --bank N keeps a
 * bank of up to N references instead (reference_bank; --refresh is then the novelty that adds an
 * entry, --bank-points/-quality/-iou/-prefer its other settings), and -v prints per frame the
 * worst joint and whether the frame became a keyframe or was recovered. --bank-truth K fills the
 * bank with the true pose of every K-th frame instead of the tracker's own keyframes (what an
 * exact bank could do). --reference-k K sets the anchor rows' Tukey cut-off (grey levels).
 * --limb-search re-detects lost limbs from the silhouette (limb_search; --limb-lost, --limb-range
 * and --limb-margin its settings) and prints how many limbs were flagged and moved;
 * --limb-appearance W also checks each hypothesis against the limb's start-frame appearance
 * (limb_appearance, --limb-appearance-lost the share that flags a limb,
 * --limb-appearance-refresh takes it from the last good frame instead of the start). --coarse-min-pixels N lets a segment with N support pixels count at the coarser
 * levels (coarse_min_pixels; 12 otherwise, as at level 0); --fast-predict DEG starts a joint
 * that turned more than DEG degrees in the last step from its constant-velocity prediction
 * (fast_predict). The
 * silhouette's
 * background is the renders' flat level (--bg-level, 90).
 *
 * Cases 4 and 5 are the benchmark: 10 s (300 frames) at 640x480, 30 fps, textured,
 * perspective camera (mocap render --camera persp, focal 0.9 x width), the tracker's capsule
 * radii alternately 10-15 % fatter and thinner than the renderer's (--shapes-off 0 turns that
 * off). The CMU takes are shorter (walk 2.6 s, dance 9.4 s), so each is played from its frame
 * 1 (frame 0 is the calibration T-pose) forward and back until it lasts 10 s; the renders are
 * kept in $TMPDIR under a name hashed from the render options. The tracker gets the exact
 * perspective camera (rnd_camera_exact), or with --ortho the scaled orthographic one matched
 * at the body in frame 0 (the tracker as it was). Besides the line above, per clip: the mean
 * 2D error of the first and the last second, the angle RMS over the major joints' rotation
 * channels and per joint, and the root's mean 3D position error (world units). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "capture/capture.h"
#include "motion/motion.h"
#include "render/render.h"
#include "skeleton_solve/body_setup.h"
#include "tracker/tracker.h"

struct clip {
	const char *name, *video_xz, *truth, *bvh, *shape;
	double contrast;         /* noise texture contrast of the render (for --ambient) */
	const char *hold;        /* channels the tracker holds (trk_body_create_held) by default */
	unsigned seed;
	const char *render_args; /* non-NULL: render it first with these mocap render options */
	double seconds;          /* > 0: the take played forward and back (ping-pong) until it
				  * lasts this long, rendered once and kept in $TMPDIR */
	int shapes_off;          /* the tracker's capsule radii 10-15 % off the renderer's */
};

static double now_cpu(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

static double wrap180(double d)
{
	d = fmod(d, 360);
	if (d > 180)
		d -= 360;
	if (d < -180)
		d += 360;
	return d;
}

/* A number after "key": in a JSON text (the truth's render settings), or def. */
static double json_number(const char *path, const char *key, double def)
{
	FILE *fp = fopen(path, "r");
	static char buf[1 << 16];
	size_t n;
	char pat[64], *p;

	if (!fp)
		return def;
	n = fread(buf, 1, sizeof(buf) - 1, fp);
	fclose(fp);
	buf[n] = 0;
	snprintf(pat, sizeof(pat), "\"%s\":", key);
	p = strstr(buf, pat);
	return p ? atof(p + strlen(pat)) : def;
}

/* Renders the truth's poses again with another ambient share (1: no shading, so brightness
 * constancy holds), the same camera, texture and seed, to a mono Y4M. */
static int rerender(const struct clip *c, const struct mo_motion *m, const struct rnd_truth *truth,
		    const char *truth_path, double ambient, int plain, double noise, const char *out)
{
	struct rnd_body *rb = NULL;
	struct rnd_renderer *rr = NULL;
	struct rnd_look look;
	struct trk_body *tb = NULL;
	const struct rnd_camera *cam = &truth->camera;
	struct mo_xform *world = calloc((size_t)m->n_joints, sizeof(*world));
	uint8_t *luma = malloc((size_t)cam->width * cam->height);
	FILE *fp = fopen(out, "wb");
	int rc = -1;

	if (!fp || !world || !luma || rnd_body_create(m, 0, c->shape, &rb) || trk_body_create(m, &tb))
		goto done;
	rnd_look_default(&look);
	look.seed = c->seed;
	look.contrast = c->contrast;
	look.ambient = ambient;
	if (plain)
		look.texture = RND_TEX_PLAIN;
	look.texture_period = json_number(truth_path, "texture_period", 0);
	if (rnd_renderer_create(rb, &look, cam->width, cam->height, &rr))
		goto done;
	fprintf(fp, "YUV4MPEG2 W%u H%u F30:1 Ip A1:1 Cmono\n", cam->width, cam->height);
	for (size_t f = 0; f < truth->n_frames; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .noise_sigma = noise, .frame_key = f };

		trk_body_pose(tb, truth->channels + f * (size_t)truth->n_channels, world);
		rnd_render_image(rr, cam, &smp, 1, &ex, luma);
		fprintf(fp, "FRAME\n");
		fwrite(luma, 1, (size_t)cam->width * cam->height, fp);
	}
	rc = 0;
done:
	if (fp && fclose(fp))
		rc = -1;
	rnd_renderer_destroy(rr);
	rnd_body_destroy(rb);
	trk_body_destroy(tb);
	free(world);
	free(luma);
	return rc;
}

/* CMU's hip-joint and clavicle bones: three rotations each, zero in every take. The planar
 * figure: its depth and out-of-plane root rotations, which its camera cannot see. --hold ""
 * holds nothing. */
#define HOLD_CMU "*HipJoint,*Shoulder"
#define HOLD_PLANAR "Pelvis.Zposition,Pelvis.Xrotation,Pelvis.Yrotation"

struct opts {
	double radius_scale, robust, prior, scale_prior, silhouette, coverage, fg_threshold, sil_cutoff, bg_level, ambient;
	double twist_anchor, twist_prior, reference, refresh; /* per-DOF priors: gain times trk_twist_share^2 */
	double bank_quality, bank_iou, bank_prefer;       /* --bank-quality, --bank-iou, --bank-prefer */
	int bank, bank_points;                            /* --bank N, --bank-points P */
	int bank_truth;                                   /* --bank-truth K: entries at the truth */
	double reference_k;                               /* --reference-k K: the anchor's Tukey cut-off */
	int limb_search;                                  /* --limb-search: per-limb re-detection */
	double limb_lost, limb_range, limb_margin;        /* --limb-lost, --limb-range, --limb-margin */
	double limb_appearance;                           /* --limb-appearance W */
	double limb_appearance_lost;                      /* --limb-appearance-lost A */
	int coarse_min_pixels;                            /* --coarse-min-pixels N */
	int limb_appearance_refresh;                      /* --limb-appearance-refresh */
	double fast_predict;                              /* --fast-predict DEG */
	double noise;                     /* --noise: sensor noise sigma of the new render */
	int predict, iterations, verbose, oracle, guess_truth, limits, plain;
	int ortho;                        /* --ortho: the scaled orthographic camera on any render */
	int shapes_off;                   /* --shapes-off 0/1; -1: per clip */
	const char *mocap, *tmp, *hold;
};

/* The take from its frame 1 forward, then backward, then forward... (no jump in any channel:
 * the body walks back the way it came) until it lasts `seconds`; written as a BVH for mocap
 * render. */
static int pingpong_bvh(const char *src, double seconds, const char *out)
{
	struct mo_motion *m = NULL, *pp;
	int rc = -1;

	if (mo_bvh_read(src, NULL, &m) || m->n_frames < 3)
		goto done;
	/* Frame 0 of a CMU take is its calibration T-pose, not part of the motion. */
	size_t len = m->n_frames - 1, n = (size_t)ceil(seconds / m->frame_time) + 2, period = 2 * (len - 1);

	pp = mo_motion_clone(m);
	mo_motion_set_frames(pp, n);
	for (size_t f = 0; f < n; f++) {
		size_t p = f % period, g = 1 + (p < len ? p : period - p);

		memcpy(mo_frame(pp, f), mo_frame(m, g), (size_t)m->n_channels * sizeof(double));
	}
	rc = mo_bvh_write(pp, out) ? -1 : 0;
	mo_motion_destroy(pp);
done:
	mo_motion_destroy(m);
	return rc;
}

/* Radius factor of capsule i for --shapes-off: alternately fatter and thinner by 10-15 %. */
static double shape_factor(int i)
{
	double mag = 0.10 + 0.05 * (double)((i * 7) % 5) / 4;

	return i % 2 ? 1 + mag : 1 - mag;
}

static unsigned long hash_str(const char *str)
{
	unsigned long h = 5381;

	while (*str)
		h = h * 33 + (unsigned char)*str++;
	return h;
}

static int file_exists(const char *path)
{
	FILE *fp = fopen(path, "rb");

	if (fp)
		fclose(fp);
	return fp != NULL;
}

static int run_clip(const struct clip *c, const struct opts *o)
{
	char video[512], truth_path[512], cmd[4096], uri[600], bvh_path[512];
	const char *bvh = c->bvh;
	int cached = 0;
	struct mo_motion *m = NULL;
	struct rnd_truth *truth = NULL;
	struct rnd_body *rb = NULL;
	struct trk_body *tb = NULL, *tbr = NULL;
	struct trk_track *tt = NULL;
	struct trk_bg *bg = NULL;
	struct cap_source *src = NULL;
	const struct frame *f;
	double *share = NULL, *anchor = NULL, *dprior = NULL, *lo = NULL, *hi = NULL;
	int rc = -1, nlim = 0;

	snprintf(video, sizeof(video), "%s/track_bench_%s.y4m", o->tmp, c->name);
	if (c->seconds > 0) {
		/* Long clips: rendered once per render command, kept (renders take minutes). */
		unsigned long h;

		snprintf(bvh_path, sizeof(bvh_path), "%s/track_bench_%s.bvh", o->tmp, c->name);
		if (pingpong_bvh(c->bvh, c->seconds, bvh_path)) {
			fprintf(stderr, "%s: cannot write %s\n", c->name, bvh_path);
			return -1;
		}
		bvh = bvh_path;
		h = hash_str(c->render_args) ^ (unsigned long)(c->seconds * 1000);
		snprintf(video, sizeof(video), "%s/track_bench_%s_%lx.y4m", o->tmp, c->name, h);
		snprintf(truth_path, sizeof(truth_path), "%s/track_bench_%s_%lx.json", o->tmp, c->name, h);
		snprintf(cmd, sizeof(cmd), "%s render '%s' -q -o '%s.tmp' --truth '%s.tmp' %s && mv '%s.tmp' '%s' && mv '%s.tmp' '%s'",
			 o->mocap, bvh, video, truth_path, c->render_args, video, video, truth_path, truth_path);
		cached = 1;
		if (file_exists(video) && file_exists(truth_path))
			snprintf(cmd, sizeof(cmd), "true");
	} else if (c->render_args) {
		snprintf(truth_path, sizeof(truth_path), "%s/track_bench_%s.json", o->tmp, c->name);
		snprintf(cmd, sizeof(cmd), "%s render '%s' -q -o '%s' --truth '%s' %s", o->mocap, c->bvh, video,
			 truth_path, c->render_args);
	} else {
		snprintf(truth_path, sizeof(truth_path), "%s", c->truth);
		snprintf(cmd, sizeof(cmd), "xz -dc '%s' > '%s'", c->video_xz, video);
	}
	if (system(cmd) != 0) {
		fprintf(stderr, "%s: '%s' failed\n", c->name, cmd);
		return -1;
	}
	if (mo_bvh_read(bvh, NULL, &m) || rnd_truth_read(truth_path, &truth) ||
	    truth->n_channels != m->n_channels || !truth->n_frames)
		goto done;
	if (rnd_body_create(m, 0, c->shape, &rb) || trk_body_create(m, &tb))
		goto done;
	/* --plain and --noise render again too, at the renders' ambient 0.3 unless told. */
	if (o->ambient >= 0 || o->plain || o->noise > 0) {
		/* Beside a kept render, not over it. */
		if (cached) {
			snprintf(video, sizeof(video), "%s/track_bench_%s_again.y4m", o->tmp, c->name);
			cached = 0;
		}
		if (rerender(c, m, truth, truth_path, o->ambient >= 0 ? o->ambient : 0.3, o->plain, o->noise, video)) {
			fprintf(stderr, "%s: cannot render again\n", c->name);
			goto done;
		}
	}

	int nj = m->n_joints, nc = m->n_channels, n_caps = rb->n_segments < 254 ? rb->n_segments : 254;
	struct trk_capsule *caps = calloc((size_t)n_caps, sizeof(*caps));
	unsigned char *major = calloc((size_t)nc, 1), *owns = calloc((size_t)nj, 1);
	double *values = calloc((size_t)nc, sizeof(double));
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	size_t nf = truth->n_frames;
	double *e2d = calloc(nf, sizeof(double)), *eang = calloc(nf, sizeof(double));
	double *all2d = calloc(nf * (size_t)nj, sizeof(double)), *ms = calloc(nf, sizeof(double));
	size_t n2d = 0, n = 0, st[4] = { 0 }, nlost = 0, nrec = 0, nkey = 0, nbank = 0, nlimb = 0, nlimb_moved = 0;
	size_t nlimb_frames[3] = { 0 };
	double dlimb[3] = { 0 }; /* frames with a re-detection, flagged only, neither: sum of 2D changes */
	double iou_sum = 0, sq_sum = 0, root_sum = 0;
	size_t sq_n = 0;
	/* Angle RMS per major joint (its rotation channels), over frames 1.. */
	static const char *const major_names[] = { "Spine", "Neck", "LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg",
						   "LeftArm", "RightArm", "LeftForeArm", "RightForeArm" };
	enum { N_MAJOR = sizeof(major_names) / sizeof(major_names[0]) };
	double jsq[N_MAJOR] = { 0 };
	size_t jn[N_MAJOR] = { 0 };
	int *major_of = calloc((size_t)nc + 1, sizeof(int));
	double *j2d = calloc((size_t)nj, sizeof(double)); /* per joint: summed 2D error, count */
	size_t *j2dn = calloc((size_t)nj, sizeof(size_t));
	struct trk_camera cam, cam0;
	uint8_t *prev = NULL;
	int *map = NULL, nfree;
	double *rv = NULL, *tv = NULL;
	const struct rnd_camera *rcam = &truth->camera;

	body_capsules(rb, o->radius_scale, caps, n_caps);
	for (int i = 0; i < n_caps; i++) {
		if (o->shapes_off > 0 || (o->shapes_off < 0 && c->shapes_off))
			caps[i].radius *= shape_factor(i);
		owns[caps[i].joint] = 1;
	}
	for (int k = 0; k < nc; k++) {
		major[k] = trk_body_dof_rotation(tb, k) && owns[trk_body_dof_joint(tb, k)];
		major_of[k] = -1;
		for (int i = 0; i < N_MAJOR; i++)
			if (trk_body_dof_rotation(tb, k) && !strcmp(m->joints[trk_body_dof_joint(tb, k)].name, major_names[i]))
				major_of[k] = i;
	}
	memcpy(values, truth->channels, (size_t)nc * sizeof(double));
	/* The exact camera (perspective for perspective renders), or with --ortho the scaled
	 * orthographic one matched at the body's depth in frame 0 (the tracker before it had a
	 * perspective camera). */
	memset(&cam, 0, sizeof(cam));
	trk_body_pose(tb, values, world);
	if (o->ortho)
		rnd_camera_scaled_ortho(rcam, world[0].t, cam.r, cam.t, &cam.scale);
	else
		rnd_camera_exact(rcam, world[0].t, cam.r, cam.t, &cam.scale, &cam.focal);
	cam.cx = rcam->cx;
	cam.cy = rcam->cy;
	cam0 = cam;
	/* The tracker's body: the skeleton without the held channels; rv its values. */
	nfree = 0;
	map = calloc((size_t)nc + 1, sizeof(int));
	rv = calloc((size_t)nc + 1, sizeof(double));
	tv = calloc((size_t)nc + 1, sizeof(double));
	if (trk_body_create_held(m, o->hold ? o->hold : c->hold, values, &tbr, map, &nfree))
		goto cleanup;
#define TO_RV(full) do { for (int k_ = 0; k_ < nfree; k_++) rv[k_] = (full)[map[k_]]; } while (0)
#define FROM_RV() do { for (int k_ = 0; k_ < nfree; k_++) values[map[k_]] = rv[k_]; } while (0)
	TO_RV(values);
	/* Per-DOF priors and joint limits of the tracker's DOFs. */
	share = calloc((size_t)nc + 1, sizeof(double));
	anchor = calloc((size_t)nc + 1, sizeof(double));
	dprior = calloc((size_t)nc + 1, sizeof(double));
	lo = calloc((size_t)nc + 1, sizeof(double));
	hi = calloc((size_t)nc + 1, sizeof(double));
	trk_twist_share(m, map, nfree, share);
	for (int k = 0; k < nfree; k++) {
		anchor[k] = o->twist_anchor * share[k] * share[k];
		dprior[k] = 1 + o->twist_prior * share[k] * share[k];
	}
	nlim = o->limits ? trk_cmu_limits(m, map, nfree, lo, hi) : 0;
	snprintf(uri, sizeof(uri), "file:%s", video);
	if (cap_open(&(struct cap_config){ .uri = uri }, &src))
		goto cleanup;
	while (n < nf && cap_next(src, -1, &f) == 0) {
		struct trk_track_result res = { 0 };

		if (!tt) {
			struct trk_track_config cfg = { .width = f->width, .height = f->height,
							.iterations = (unsigned)o->iterations,
							.robust_k = o->robust, .predict = o->predict,
							.prior = o->prior, .scale_prior = o->scale_prior,
							.silhouette = o->silhouette, .fg_threshold = o->fg_threshold,
							.sil_cutoff = o->sil_cutoff, .coverage = o->coverage,
							.anchor = o->twist_anchor > 0 ? anchor : NULL, .reference = o->reference, .reference_refresh = o->refresh,
							.reference_bank = (unsigned)o->bank, .reference_points = (unsigned)o->bank_points,
							.reference_quality = o->bank_truth > 0 ? 2 : o->bank_quality, .reference_iou = o->bank_iou,
							.reference_prefer = o->bank_prefer, .reference_cutoff = o->reference_k,
							.limb_search = o->limb_search, .limb_lost = o->limb_lost,
							.limb_range = o->limb_range, .limb_margin = o->limb_margin,
							.limb_appearance = o->limb_appearance,
							.limb_appearance_lost = o->limb_appearance_lost,
							.coarse_min_pixels = (unsigned)o->coarse_min_pixels,
							.limb_appearance_refresh = o->limb_appearance_refresh,
							.fast_predict = o->fast_predict,
							.dof_prior = o->twist_prior > 0 ? dprior : NULL,
							.lo = nlim ? lo : NULL, .hi = nlim ? hi : NULL };

			/* The renders' background is flat (mocap render's default, 90): what frames
			 * of the empty scene would teach the model. */
			if (o->silhouette > 0 && !bg) {
				if (trk_bg_create(f->width, f->height, &bg)) {
					cap_release(src, f);
					goto cleanup;
				}
				trk_bg_set_flat(bg, o->bg_level);
			}
			if (trk_track_create(&cfg, tbr, caps, n_caps, &tt) || trk_track_set_background(tt, bg) ||
			    trk_track_start(tt, f, rv, &cam)) {
				cap_release(src, f);
				goto cleanup;
			}
		} else {
			double t0 = now_cpu();

			if (o->oracle) {
				/* Per-step error: frame n-1 from its true pose, so nothing accumulates. */
				struct frame pf = *f;

				pf.luma = prev;
				pf.stride = f->width;
				TO_RV(truth->channels + (n - 1) * (size_t)nc);
				trk_track_start(tt, &pf, rv, &cam0);
				cam = cam0;
			}
			if (o->guess_truth) {
				TO_RV(truth->channels + n * (size_t)nc);
				trk_track_guess(tt, rv, &cam);
			}
			trk_track_step(tt, f, rv, &cam, &res);
			FROM_RV();
			if (o->bank_truth > 0 && n % (size_t)o->bank_truth == 0) {
				/* The oracle bank: entries at the true pose, every K frames. */
				for (int k = 0; k < nfree; k++)
					tv[k] = truth->channels[n * (size_t)nc + (size_t)map[k]];
				nkey += trk_track_bank_add(tt, tv) == 0;
			}
			ms[n] = 1e3 * (now_cpu() - t0);
			st[res.status]++;
			nlost += res.lost;
			nrec += res.recovered;
			nlimb += res.limbs_lost;
			nlimb_moved += res.limbs_redetected;
			nkey += res.keyframe;
			nbank = res.bank_entries;
			iou_sum += res.iou;
		}
		if (!prev)
			prev = malloc((size_t)f->width * f->height);
		for (unsigned y = 0; y < f->height; y++)
			memcpy(prev + (size_t)y * f->width, f->luma + (size_t)y * f->stride, f->width);
		cap_release(src, f);
		/* errors of frame n */
		double sa = 0, s2 = 0, worst = 0;
		int na = 0, np = 0, worst_j = 0;

		for (int k = 0; k < nc; k++) {
			double e = wrap180(values[k] - truth->channels[n * (size_t)nc + (size_t)k]);

			if (major[k]) {
				sa += fabs(e);
				na++;
				if (n) {
					sq_sum += e * e;
					sq_n++;
				}
			}
			if (n && major_of[k] >= 0) {
				jsq[major_of[k]] += e * e;
				jn[major_of[k]]++;
			}
		}
		trk_body_pose(tb, values, world);
		if (n)
			root_sum += sqrt(pow(world[0].t[0] - truth->xyz[n * (size_t)nj * 3 + 0], 2) +
					 pow(world[0].t[1] - truth->xyz[n * (size_t)nj * 3 + 1], 2) +
					 pow(world[0].t[2] - truth->xyz[n * (size_t)nj * 3 + 2], 2));
		for (int j = 0; j < nj; j++) {
			double uv[2];
			const double *tuv = truth->uv + (n * (size_t)nj + (size_t)j) * 2;

			if (!truth->visible[n * (size_t)nj + (size_t)j] || isnan(tuv[0]))
				continue;
			trk_camera_project(&cam, world[j].t, uv, NULL);
			double d = hypot(uv[0] - tuv[0], uv[1] - tuv[1]);

			s2 += d;
			np++;
			if (d > worst) {
				worst = d;
				worst_j = j;
			}
			if (n) {
				all2d[n2d++] = d;
				j2d[j] += d;
				j2dn[j]++;
			}
		}
		eang[n] = na ? sa / na : 0;
		e2d[n] = np ? s2 / np : 0;
		if (n > 0) {
			/* Does a re-detection help? The frame's 2D change, by what the search did. */
			int kind = res.limbs_redetected ? 0 : res.limbs_lost ? 1 : 2;

			dlimb[kind] += e2d[n] - e2d[n - 1];
			nlimb_frames[kind]++;
		}
		if (o->verbose)
			printf("  %s frame %3zu: %-14s it %3u rms %6.2f q %.2f iou %.2f%s%s  angle %6.2f deg  2D %6.2f px"
			       " (worst %s %.1f)  %.1f ms\n",
			       c->name, n, n ? trk_status_name(res.status) : "start", res.iterations,
			       res.rms_residual, res.quality, res.iou, res.keyframe ? " key" : "", res.recovered ? " rec" : "",
			       eang[n], e2d[n], m->joints[worst_j].name, worst, ms[n]);
		n++;
	}
	if (n < 2)
		goto cleanup;
	{
		double ma = 0, xa = 0, m2 = 0, x2 = 0, mt = 0, xt = 0, first = 0, last = 0, first_s = 0, last_s = 0;
		size_t q = n / 6 ? n / 6 : 1;
		/* One second of frames (at most a third of the clip). */
		size_t sec = (size_t)lround(1 / (truth->frame_time > 0 ? truth->frame_time : 1 / 30.0));

		if (sec > (n - 1) / 3)
			sec = (n - 1) / 3 ? (n - 1) / 3 : 1;
		for (size_t i = 1; i <= sec; i++)
			first_s += e2d[i] / (double)sec;
		for (size_t i = n - sec; i < n; i++)
			last_s += e2d[i] / (double)sec;

		for (size_t i = 1; i < n; i++) {
			ma += eang[i];
			xa = fmax(xa, eang[i]);
			m2 += e2d[i];
			x2 = fmax(x2, e2d[i]);
			mt += ms[i];
			xt = fmax(xt, ms[i]);
		}
		for (size_t i = 1; i <= q; i++)
			first += e2d[i] / (double)q;
		for (size_t i = n - q; i < n; i++)
			last += e2d[i] / (double)q;
		qsort(all2d, n2d, sizeof(double), cmp_double);
		printf("%-22s %4ux%-4u %3zu frames  angle mean %5.2f max %6.2f deg | 2D mean %6.2f p95 %6.2f max %6.2f px"
		       " | first 1/6 %6.2f last 1/6 %6.2f px | conv %zu maxit %zu degen %zu oov %zu | lost %zu recovered %zu iou %.2f"
		       " | %.1f ms/frame (max %.1f)\n",
		       c->name, rcam->width, rcam->height, n, ma / (double)(n - 1), xa, m2 / (double)(n - 1),
		       n2d ? all2d[(size_t)(0.95 * (double)(n2d - 1))] : 0, x2, first, last, st[TRK_CONVERGED],
		       st[TRK_MAX_ITERATIONS], st[TRK_DEGENERATE], st[TRK_OUT_OF_VIEW], nlost, nrec,
		       iou_sum / (double)(n - 1), mt / (double)(n - 1), xt);
		printf("  %s: %s camera | first second %.2f px, last second %.2f px (x%.2f) | angle RMS %.2f deg | root %.3f units off"
		       " (mean 3D) | shapes %s\n  angle RMS per joint:",
		       c->name, cam.focal > 0 ? "perspective" : "scaled orthographic", first_s, last_s,
		       first_s > 0 ? last_s / first_s : 0, sq_n ? sqrt(sq_sum / (double)sq_n) : 0,
		       root_sum / (double)(n - 1),
		       (o->shapes_off > 0 || (o->shapes_off < 0 && c->shapes_off)) ? "10-15 % off" : "the renderer's");
		for (int i = 0; i < N_MAJOR; i++)
			if (jn[i])
				printf(" %s %.1f", major_names[i], sqrt(jsq[i] / (double)jn[i]));
		printf("\n");
		/* Which joints carry the 2D error: the five worst by their mean, and the share of the
		 * total that the hands' joints (Hand, Finger, Thumb in the name) carry. */
		{
			double tot = 0, hands = 0;

			printf("  %s: worst joints in 2D (mean px):", c->name);
			for (int j = 0; j < nj; j++) {
				tot += j2d[j];
				if (strstr(m->joints[j].name, "Hand") || strstr(m->joints[j].name, "Finger") ||
				    strstr(m->joints[j].name, "Thumb"))
					hands += j2d[j];
			}
			for (int w = 0; w < 5; w++) {
				int bj = -1;

				for (int j = 0; j < nj; j++)
					if (j2dn[j] && (bj < 0 || j2d[j] / (double)j2dn[j] > j2d[bj] / (double)j2dn[bj]))
						bj = j;
				if (bj < 0)
					break;
				printf(" %s %.1f", m->joints[bj].name, j2d[bj] / (double)j2dn[bj]);
				j2dn[bj] = 0; /* taken */
			}
			printf(" | hands' share of the 2D error %.0f %%\n", tot > 0 ? 100 * hands / tot : 0);
		}
		if (o->reference > 0)
			printf("  %s: %zu keyframes, %zu bank entries at the end\n", c->name, nkey, nbank);
		if (o->limb_search)
			printf("  %s: limb search: %zu limbs flagged lost, %zu re-detected (over all frames) | mean 2D change"
			       " of a frame: with a re-detection %+.2f px (%zu), flagged only %+.2f (%zu), else %+.2f (%zu)\n",
			       c->name, nlimb, nlimb_moved, nlimb_frames[0] ? dlimb[0] / (double)nlimb_frames[0] : 0,
			       nlimb_frames[0], nlimb_frames[1] ? dlimb[1] / (double)nlimb_frames[1] : 0, nlimb_frames[1],
			       nlimb_frames[2] ? dlimb[2] / (double)nlimb_frames[2] : 0, nlimb_frames[2]);
		rc = 0;
	}
cleanup:
	free(major_of);
	free(j2d);
	free(j2dn);
	free(map);
	free(rv);
	free(tv);
	free(share);
	free(anchor);
	free(dprior);
	free(lo);
	free(hi);
	free(prev);
	free(caps);
	free(major);
	free(owns);
	free(values);
	free(world);
	free(e2d);
	free(eang);
	free(all2d);
	free(ms);
done:
	cap_close(src);
	trk_track_destroy(tt);
	trk_bg_destroy(bg);
	trk_body_destroy(tb);
	trk_body_destroy(tbr);
	rnd_body_destroy(rb);
	rnd_truth_destroy(truth);
	mo_motion_destroy(m);
	if (!cached)
		remove(video);
	return rc;
}

int main(int argc, char **argv)
{
	struct opts o = { .radius_scale = 1, .iterations = 8, .mocap = "build/mocap", .bg_level = 90, .ambient = -1,
			  .shapes_off = -1 };
	const char *data = getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "/work/shared/data";
	char walk[512], dance[512];
	int only = -1;

	o.tmp = getenv("TMPDIR") ? getenv("TMPDIR") : "/tmp";
	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--radius-scale") && i + 1 < argc)
			o.radius_scale = atof(argv[++i]);
		else if (!strcmp(argv[i], "--scale-prior") && i + 1 < argc)
			o.scale_prior = atof(argv[++i]);
		else if (!strcmp(argv[i], "--prior") && i + 1 < argc)
			o.prior = atof(argv[++i]);
		else if (!strcmp(argv[i], "--robust") && i + 1 < argc)
			o.robust = atof(argv[++i]);
		else if (!strcmp(argv[i], "--iterations") && i + 1 < argc)
			o.iterations = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--mocap") && i + 1 < argc)
			o.mocap = argv[++i];
		else if (!strcmp(argv[i], "--case") && i + 1 < argc)
			only = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--predict"))
			o.predict = 1;
		else if (!strcmp(argv[i], "--silhouette") && i + 1 < argc)
			o.silhouette = atof(argv[++i]);
		else if (!strcmp(argv[i], "--coverage") && i + 1 < argc)
			o.coverage = atof(argv[++i]);
		else if (!strcmp(argv[i], "--fg-threshold") && i + 1 < argc)
			o.fg_threshold = atof(argv[++i]);
		else if (!strcmp(argv[i], "--sil-cutoff") && i + 1 < argc)
			o.sil_cutoff = atof(argv[++i]);
		else if (!strcmp(argv[i], "--bg-level") && i + 1 < argc)
			o.bg_level = atof(argv[++i]);
		else if (!strcmp(argv[i], "--hold") && i + 1 < argc)
			o.hold = argv[++i];
		else if (!strcmp(argv[i], "--ambient") && i + 1 < argc)
			o.ambient = atof(argv[++i]);
		else if (!strcmp(argv[i], "--twist-anchor") && i + 1 < argc)
			o.twist_anchor = atof(argv[++i]);
		else if (!strcmp(argv[i], "--twist-prior") && i + 1 < argc)
			o.twist_prior = atof(argv[++i]);
		else if (!strcmp(argv[i], "--reference") && i + 1 < argc)
			o.reference = atof(argv[++i]);
		else if (!strcmp(argv[i], "--refresh") && i + 1 < argc)
			o.refresh = atof(argv[++i]);
		else if (!strcmp(argv[i], "--bank") && i + 1 < argc)
			o.bank = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--reference-k") && i + 1 < argc)
			o.reference_k = atof(argv[++i]);
		else if (!strcmp(argv[i], "--bank-truth") && i + 1 < argc)
			o.bank_truth = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--bank-points") && i + 1 < argc)
			o.bank_points = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--bank-quality") && i + 1 < argc)
			o.bank_quality = atof(argv[++i]);
		else if (!strcmp(argv[i], "--bank-iou") && i + 1 < argc)
			o.bank_iou = atof(argv[++i]);
		else if (!strcmp(argv[i], "--bank-prefer") && i + 1 < argc)
			o.bank_prefer = atof(argv[++i]);
		else if (!strcmp(argv[i], "--limb-search"))
			o.limb_search = 1;
		else if (!strcmp(argv[i], "--limb-lost") && i + 1 < argc)
			o.limb_lost = atof(argv[++i]);
		else if (!strcmp(argv[i], "--limb-range") && i + 1 < argc)
			o.limb_range = atof(argv[++i]);
		else if (!strcmp(argv[i], "--limb-margin") && i + 1 < argc)
			o.limb_margin = atof(argv[++i]);
		else if (!strcmp(argv[i], "--limb-appearance") && i + 1 < argc)
			o.limb_appearance = atof(argv[++i]);
		else if (!strcmp(argv[i], "--limb-appearance-lost") && i + 1 < argc)
			o.limb_appearance_lost = atof(argv[++i]);
		else if (!strcmp(argv[i], "--limb-appearance-refresh"))
			o.limb_appearance_refresh = 1;
		else if (!strcmp(argv[i], "--coarse-min-pixels") && i + 1 < argc)
			o.coarse_min_pixels = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--fast-predict") && i + 1 < argc)
			o.fast_predict = atof(argv[++i]);
		else if (!strcmp(argv[i], "--plain"))
			o.plain = 1;
		else if (!strcmp(argv[i], "--noise") && i + 1 < argc)
			o.noise = atof(argv[++i]);
		else if (!strcmp(argv[i], "--ortho"))
			o.ortho = 1;
		else if (!strcmp(argv[i], "--shapes-off") && i + 1 < argc)
			o.shapes_off = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--limits"))
			o.limits = 1;
		else if (!strcmp(argv[i], "--oracle"))
			o.oracle = 1;
		else if (!strcmp(argv[i], "--guess-truth"))
			o.guess_truth = 1;
		else if (!strcmp(argv[i], "-v"))
			o.verbose = 1;
		else {
			fprintf(stderr, "usage: track_bench [--radius-scale F] [--prior W] [--scale-prior W] [--robust K] [--iterations N] [--predict] [--oracle] [--guess-truth]"
				" [--silhouette W] [--coverage W] [--fg-threshold T] [--sil-cutoff PX] [--bg-level L] [--ambient A] [--hold PATTERNS]"
				" [--twist-anchor G] [--twist-prior G] [--reference W] [--refresh DEG] [--bank N] [--bank-points P] [--bank-quality Q] [--bank-iou U] [--bank-prefer DEG] [--bank-truth K] [--reference-k K] [--limb-search] [--limb-lost Q] [--limb-range DEG] [--limb-margin M] [--limb-appearance W] [--limb-appearance-lost A] [--limb-appearance-refresh] [--coarse-min-pixels N] [--fast-predict DEG] [--limits] [--plain] [--noise SIGMA] [--ortho] [--shapes-off 0|1]"
				" [--case I] [--mocap PATH] [-v]\n");
			return 2;
		}
	}
	snprintf(walk, sizeof(walk), "%s/bvh/cmu_07_01_walk.bvh", data);
	snprintf(dance, sizeof(dance), "%s/bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh", data);
	const struct clip clips[] = {
		{ "planar_hop", "tests/fixtures/planar_hop_320x240.y4m.xz", "tests/fixtures/planar_hop_320x240.truth.json",
		  "tests/fixtures/planar_hop.bvh", "tests/fixtures/planar_hop.shape", 0.6, HOLD_PLANAR, 3, NULL, 0, 0 },
		{ "walk_cmu07", "tests/fixtures/walk_cmu07_320x240.y4m.xz", "tests/fixtures/walk_cmu07_320x240.truth.json",
		  walk, NULL, 0.5, HOLD_CMU, 7, NULL, 0, 0 },
		{ "dance_cmu05", "tests/fixtures/dance_cmu05_320x240.y4m.xz", "tests/fixtures/dance_cmu05_320x240.truth.json",
		  dance, NULL, 0.5, HOLD_CMU, 11, NULL, 0, 0 },
		{ "walk_cmu07_640", NULL, NULL, walk, NULL, 0.5, HOLD_CMU, 7, "--size 640x480 --fps 30 --frames 1:61 --view 30,5 --seed 7", 0, 0 },
		/* The benchmark: 10 s at 640x480, 30 fps, textured, perspective, the
		 * tracker's shapes 10-15 % off. The takes last 2.6 s (walk) and 9.4 s (dance), so
		 * they are played forward and back. */
		{ "walk_persp_10s", NULL, NULL, walk, NULL, 0.5, HOLD_CMU, 7,
		  "--size 640x480 --fps 30 --frames 0:300 --camera persp --view 30,5 --seed 7", 10, 1 },
		{ "dance_persp_10s", NULL, NULL, dance, NULL, 0.5, HOLD_CMU, 11,
		  "--size 640x480 --fps 30 --frames 0:300 --camera persp --view 20,5 --seed 11", 10, 1 },
	};
	int fails = 0;

	printf("track_bench: radius scale %.2f, robust %.1f, iterations %d/level, predict %d, prior %g, scale prior %g,"
	       " silhouette %g coverage %g (threshold %g, cut-off %g), twist anchor %g, twist prior %g, limits %d, plain %d, noise %g, hold %s%s%s\n",
	       o.radius_scale, o.robust, o.iterations, o.predict, o.prior, o.scale_prior, o.silhouette, o.coverage,
	       o.fg_threshold, o.sil_cutoff, o.twist_anchor, o.twist_prior, o.limits, o.plain, o.noise, o.hold ? (*o.hold ? o.hold : "nothing") : "per clip", o.oracle ? ", oracle (every step from the true previous pose)" : "",
	       o.guess_truth ? ", steps start at the true pose" : "");
	if (o.reference > 0)
		printf("track_bench: reference (appearance anchor at frame 0) weight %g, keyframe refresh %g deg, bank %d (points %d, quality %g, IoU %g, prefer %g deg)\n",
		       o.reference, o.refresh, o.bank, o.bank_points, o.bank_quality, o.bank_iou, o.bank_prefer);
	if (o.ortho)
		printf("track_bench: --ortho: the scaled orthographic tracker camera, matched at the body in frame 0\n");
	for (size_t i = 0; i < sizeof(clips) / sizeof(clips[0]); i++)
		if (only < 0 || (size_t)only == i)
			fails += run_clip(&clips[i], &o) != 0;
	return fails ? 1 : 0;
}
