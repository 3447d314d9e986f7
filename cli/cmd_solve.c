/* SPDX-License-Identifier: MIT */
/* mocap solve: this dancer's joint locations from the first frames of a video (thesis 2.3),
 * written as the BVH skeleton the tracker then uses. */
#define LOG_TAG "solve"
#include "cli/cli.h"
#include "cli/real_video.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "capture/capture.h"
#include "common/atomic_file.h"
#include "common/json.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "motion/rot.h"
#include "render/render.h"
#include "skeleton_solve/body_setup.h"
#include "skeleton_solve/skeleton_solve.h"
#include "tracker/tracker.h"

static const char usage_text[] =
    "usage: mocap solve F.y4m --init-bvh B.bvh (--camera C.json | --calibrate N | --init-box BOX) [options]\n"
    "                   -o SKELETON.bvh\n"
    "Solves the joint locations of the filmed body from frame pairs of the video by the\n"
    "multi-frame factorization of thesis 2.3 (planar case: motion in the image plane), starting\n"
    "from the skeleton and pose of B.bvh, and writes B's hierarchy with the solved offsets.\n"
    "  -o, --output SKELETON.bvh  the skeleton (one frame: the starting pose; written atomically)\n"
    "      --init-bvh B.bvh       the prior skeleton (names, hierarchy, offsets to correct)\n"
    "      --init-frame N         the pose of frame N of B.bvh is the pose at the first frame\n"
    "                             used (0)\n"
    "      --camera C.json        the camera, from a file in the render truth format\n"
    "      --calibrate N          kiosk start, as mocap track --calibrate: video frames 0..N-1\n"
    "                             are the empty scene (the background); the camera is fitted\n"
    "                             to the dancer's silhouette at the first frame used, in the\n"
    "                             pose of --init-frame (facing the camera); --frames then\n"
    "                             counts from frame N\n"
    "      --init-box X0,Y0,X1,Y1 real video (no camera file, no empty frames): the camera put\n"
    "                             the body of --init-frame on the dancer's box at the first\n"
    "                             frame used (pixels), as mocap track --init-box\n"
    "      --fg-threshold T       --calibrate: a pixel is the dancer's if it differs from the\n"
    "                             background by T grey levels + 3 sigma (10, as mocap track)\n"
    "      --frames A:B           video frames A (inclusive) to B (exclusive) are used (0:10);\n"
    "                             at least 3, and the limbs must move in them\n"
    "      --shape FILE           capsule radius overrides, as mocap render --shape\n"
    "      --joint-margin F       pixels nearer a joint than F times its bone are used by no\n"
    "                             segment (0.3; lower for small figures)\n"
    "      --min-pixels N         segments with fewer support pixels are not followed (70)\n"
    "      --refine N             then at most N Gauss-Newton steps refining every solved\n"
    "                             joint's place and angles on the brightness of all frames\n"
    "                             (0: none, the default; gains on 30+ frames, costs 2-3x)\n"
    "      --chain[=METHOD]       3D instead: the segments followed by the tracker itself\n"
    "                             (the whole chain, the camera as given, perspective too),\n"
    "                             the offsets from a search of bone lengths on how well the\n"
    "                             tracker then covers the silhouette (METHOD search, the\n"
    "                             default), from the motions with free offsets (rows), or\n"
    "                             both; each search step tracks every frame again: seconds\n"
    "                             to minutes (docs/skeleton_solve.md)\n"
    "      --sweeps N             --chain search or both: N sweeps over the bones, the step\n"
    "                             10 % and halved each sweep (4)\n"
    "      --coarse N             --chain search or both: the first N sweeps on the frames at\n"
    "                             half size, a fifth of the time each (N - 1 of them: 3); 0:\n"
    "                             every sweep at full size\n"
    "      --background flat:L    with --chain (not --calibrate, which has its own): the empty\n"
    "                             scene is level L, so the tracker follows the silhouette;\n"
    "      --background take[:N[:METHOD]]  or estimated from F.y4m itself, as mocap track's\n"
    "                             (real video without empty frames)\n"
    "      --report R.json        per joint: status, solved and prior image position,\n"
    "                             confidence (1 - s2/s1), axis, pixels, offsets\n"
    "  -q, --quiet                no summary line\n";

struct options {
	const char *video, *init, *camera, *out, *shape, *report;
	long init_frame, first, last, min_pixels, calibrate, refine;
	long sweeps, coarse;                        /* 0 / -1: the library's defaults */
	double joint_margin, fg_threshold, bg_flat; /* bg_flat < 0: none */
	double box[4];                              /* --init-box */
	int have_box;
	struct take_background take;                /* --background take[...] */
	int quiet, chain;                           /* chain: 1 + enum skel_chain_method; 0 planar */
};

static int parse(int argc, char **argv, struct options *o)
{
	static const struct option opts[] = {
		{ "output", required_argument, NULL, 'o' },	{ "init-bvh", required_argument, NULL, 'i' },
		{ "init-frame", required_argument, NULL, 'n' }, { "camera", required_argument, NULL, 'c' },
		{ "frames", required_argument, NULL, 'f' },	{ "shape", required_argument, NULL, 's' },
		{ "report", required_argument, NULL, 'r' },	{ "calibrate", required_argument, NULL, 'C' },
		{ "joint-margin", required_argument, NULL, 'm' }, { "min-pixels", required_argument, NULL, 'p' },
		{ "fg-threshold", required_argument, NULL, 'T' }, { "refine", required_argument, NULL, 'R' },
		{ "chain", optional_argument, NULL, 'X' },	{ "background", required_argument, NULL, 'B' },
		{ "sweeps", required_argument, NULL, 'S' },	{ "coarse", required_argument, NULL, 'K' },
		{ "init-box", required_argument, NULL, 'I' },
		{ "quiet", no_argument, NULL, 'q' },		{ NULL, 0, NULL, 0 },
	};
	int c;

	memset(o, 0, sizeof(*o));
	o->last = 10;
	o->fg_threshold = 10;
	o->bg_flat = -1;
	o->coarse = -1;
	optind = 1;
	while ((c = getopt_long(argc, argv, "o:q", opts, NULL)) != -1) {
		switch (c) {
		case 'o': o->out = optarg; break;
		case 'i': o->init = optarg; break;
		case 'c': o->camera = optarg; break;
		case 's': o->shape = optarg; break;
		case 'r': o->report = optarg; break;
		case 'q': o->quiet = 1; break;
		case 'n':
			if (cli_parse_long("--init-frame", optarg, 0, 1L << 30, &o->init_frame))
				return 2;
			break;
		case 'p':
			if (cli_parse_long("--min-pixels", optarg, 10, 1L << 24, &o->min_pixels))
				return 2;
			break;
		case 'm':
			if (cli_parse_double("--joint-margin", optarg, &o->joint_margin))
				return 2;
			if (!(o->joint_margin >= 0 && o->joint_margin < 0.5))
				return cli_usage_error("solve", "--joint-margin %s: expected 0 <= F < 0.5", optarg);
			if (o->joint_margin == 0)
				o->joint_margin = -1; /* none */
			break;
		case 'f': {
			char *end;
			o->first = strtol(optarg, &end, 10);
			if (end == optarg || *end != ':' || o->first < 0)
				return cli_usage_error("solve", "--frames %s: expected A:B", optarg);
			const char *b = end + 1;
			o->last = strtol(b, &end, 10);
			if (end == b || *end || o->last < o->first + 3 || o->last - o->first > 1000)
				return cli_usage_error("solve", "--frames %s: expected A:B with 3 <= B - A <= 1000",
						       optarg);
			break;
		}
		case 'C':
			if (cli_parse_long("--calibrate", optarg, 1, 100000, &o->calibrate))
				return 2;
			break;
		case 'R':
			if (cli_parse_long("--refine", optarg, 0, 100, &o->refine))
				return 2;
			break;
		case 'S':
			if (cli_parse_long("--sweeps", optarg, 1, 8, &o->sweeps))
				return 2;
			break;
		case 'K':
			if (cli_parse_long("--coarse", optarg, 0, 8, &o->coarse))
				return 2;
			break;
		case 'X':
			if (!optarg || !strcmp(optarg, "search"))
				o->chain = 1 + SKEL_CHAIN_SEARCH;
			else if (!strcmp(optarg, "rows"))
				o->chain = 1 + SKEL_CHAIN_RELATION;
			else if (!strcmp(optarg, "both"))
				o->chain = 1 + SKEL_CHAIN_BOTH;
			else
				return cli_usage_error("solve", "--chain=%s: expected search, rows or both", optarg);
			break;
		case 'I':
			if (init_box_parse("solve", optarg, o->box))
				return 2;
			o->have_box = 1;
			break;
		case 'B': {
			char *end;
			o->take.on = 0; /* the last --background counts */
			o->bg_flat = -1;
			if (!strncmp(optarg, "take", 4) && (!optarg[4] || optarg[4] == ':')) {
				if (take_background_parse("solve", optarg, &o->take))
					return 2;
				break;
			}
			if (strncmp(optarg, "flat:", 5))
				return cli_usage_error("solve", "--background %s: expected flat:LEVEL or take[:N[:METHOD]]",
						       optarg);
			o->bg_flat = strtod(optarg + 5, &end);
			if (end == optarg + 5 || *end || !(o->bg_flat >= 0 && o->bg_flat <= 255))
				return cli_usage_error("solve", "--background %s: a level in 0..255", optarg);
			break;
		}
		case 'T':
			if (cli_parse_double("--fg-threshold", optarg, &o->fg_threshold))
				return 2;
			if (!(o->fg_threshold > 0))
				return cli_usage_error("solve", "--fg-threshold %s: expected T > 0", optarg);
			break;
		default:
			return cli_usage_error("solve", "unknown option '%s' (see mocap solve --help)", argv[optind - 1]);
		}
	}
	if (optind + 1 != argc)
		return cli_usage_error("solve", "expected one video F.y4m (see mocap solve --help)");
	o->video = argv[optind];
	if (!o->out)
		return cli_usage_error("solve", "no output: give -o SKELETON.bvh");
	if (!o->init)
		return cli_usage_error("solve", "no prior skeleton: give --init-bvh B.bvh");
	if (!o->camera && !o->calibrate && !o->have_box)
		return cli_usage_error("solve", "no camera: give --camera C.json, --calibrate N or --init-box BOX");
	if (!!o->camera + !!o->calibrate + o->have_box > 1)
		return cli_usage_error("solve", "--camera, --calibrate and --init-box each give the camera: one of them");
	if ((o->bg_flat >= 0 || o->take.on) && (!o->chain || o->calibrate))
		return cli_usage_error("solve", "--background goes with --chain, and not with --calibrate (it "
				       "learns its own)");
	if (o->chain && o->refine)
		return cli_usage_error("solve", "--refine refines the planar solve: not with --chain");
	if ((o->sweeps || o->coarse >= 0) && (!o->chain || o->chain - 1 == SKEL_CHAIN_RELATION))
		return cli_usage_error("solve", "--sweeps and --coarse set the length search: with --chain "
				       "(search or both)");
	if (o->sweeps && o->coarse > o->sweeps)
		return cli_usage_error("solve", "--coarse %ld: more than the %ld sweeps", o->coarse, o->sweeps);
	return 0;
}

static void write_vec(FILE *fp, const double *v, int n)
{
	fputc('[', fp);
	for (int i = 0; i < n; i++)
		fprintf(fp, "%s%.6g", i ? "," : "", v[i]);
	fputc(']', fp);
}

static void write_report(FILE *fp, const struct options *o, const struct mo_motion *prior,
			 const struct mo_motion *solved, const struct skel_joint_fit *fits, double ms,
			 const struct trk_camera *cam)
{
	fputs("{\n\"format\":\"mocap-solve-report\",\"version\":1,\n\"video\":", fp);
	json_write_string(fp, o->video);
	fputs(",\"prior\":", fp);
	json_write_string(fp, o->init);
	fprintf(fp, ",\"frames\":[%ld,%ld],\"init_frame\":%ld,\"model\":\"planar\",\"solve_ms\":%.1f,\n",
		o->first, o->last, o->init_frame, ms);
	/* the camera the solve used: the file's, or the one --calibrate fitted */
	fprintf(fp, "\"refine\":%ld,\"calibrate\":%ld,\"camera\":{\"scale\":%.6g,\"cx\":%.6g,\"cy\":%.6g},\n",
		o->refine, o->calibrate,
		cam->scale, cam->cx, cam->cy);
	fputs("\"units\":{\"uv\":\"pixels at the first frame used\",\"offset\":\"BVH file units\"},\n"
	      "\"joints\":[\n", fp);
	for (int k = 0; k < prior->n_joints; k++) {
		const struct skel_joint_fit *f = &fits[k];
		fprintf(fp, " {\"name\":");
		json_write_string(fp, prior->joints[k].name);
		fprintf(fp, ",\"status\":\"%s\",\"parent_segment\":", skel_status_name(f->status));
		if (f->parent_segment >= 0)
			json_write_string(fp, prior->joints[f->parent_segment].name);
		else
			fputs("null", fp);
		fputs(",\"uv\":", fp);
		write_vec(fp, f->uv, 2);
		fputs(",\"prior_uv\":", fp);
		write_vec(fp, f->prior_uv, 2);
		fprintf(fp, ",\"confidence\":%.6g,\"axis_camera\":", f->hinge.confidence);
		write_vec(fp, f->hinge.omega, 3);
		fprintf(fp, ",\"max_rotation_deg\":%.4g,\"pixels\":%zu,\"rms_residual\":%.4g,\"refine_cost\":",
			f->hinge.max_rotation_rad * 180 / M_PI, f->pixels, f->rms_residual);
		write_vec(fp, f->refine_cost, 2);
		fprintf(fp, ",\"refine_shift\":%.6g,\"prior_offset\":", f->refine_shift);
		write_vec(fp, prior->joints[k].offset, 3);
		fputs(",\"offset\":", fp);
		write_vec(fp, solved->joints[k].offset, 3);
		fprintf(fp, "}%s\n", k + 1 < prior->n_joints ? "," : "");
	}
	fputs("]}\n", fp);
}

/* The solved skeleton to o->out, atomically, with one frame: the starting pose, so the file
 * shows the solved skeleton as it was filmed. Returns 0 or -1 (said). */
static int write_skeleton(const struct options *o, struct mo_motion *solved, const double *values0)
{
	struct atomic_file out = { 0 };

	mo_motion_set_frames(solved, 1);
	memcpy(mo_frame(solved, 0), values0, (size_t)solved->n_channels * sizeof(double));
	if (atomic_file_open(&out, o->out))
		return -1;
	if (mo_bvh_write_stream(solved, out.fp) || atomic_file_commit(&out)) {
		fprintf(stderr, "mocap solve: %s: cannot write the skeleton\n", o->out);
		atomic_file_abort(&out);
		return -1;
	}
	return 0;
}

static void write_chain_report(FILE *fp, const struct options *o, const struct mo_motion *prior,
			       const struct skel_chain_fit *fits, const struct skel_chain_summary *sum, double ms,
			       const struct trk_camera *cam)
{
	static const char *const method[] = { "rows", "search", "both" };

	fputs("{\n\"format\":\"mocap-solve-report\",\"version\":1,\n\"video\":", fp);
	json_write_string(fp, o->video);
	fputs(",\"prior\":", fp);
	json_write_string(fp, o->init);
	fprintf(fp, ",\"frames\":[%ld,%ld],\"init_frame\":%ld,\"model\":\"chain\",\"method\":\"%s\","
		"\"solve_ms\":%.1f,\n", o->first, o->last, o->init_frame, method[o->chain - 1], ms);
	fprintf(fp, "\"calibrate\":%ld,\"camera\":{\"scale\":%.6g,\"cx\":%.6g,\"cy\":%.6g,\"focal\":%.6g},\n",
		o->calibrate, cam->scale, cam->cx, cam->cy, cam->focal);
	/* how well the plain tracker followed the frames on each skeleton: mean IoU with the
	 * silhouette, or minus the mean rms residual without a background */
	fprintf(fp, "\"fit\":{\"measure\":\"%s\",\"prior\":%.6g,\"solved\":%.6g,\"reverted\":%d,"
		"\"tracking_runs\":%d,\"tracking_runs_half_size\":%d},\n",
		o->calibrate || o->bg_flat >= 0 || o->take.on ? "mean_iou" : "minus_rms_residual", sum->fit_prior,
		sum->fit_solved, sum->reverted, sum->evaluations, sum->evaluations_coarse);
	fputs("\"units\":{\"offset\":\"BVH file units\",\"axis\":\"world, at the first frame used\","
	      "\"bend_axis\":\"world, at the first frame used\"},\n"
	      "\"joints\":[\n", fp);
	for (int k = 0; k < prior->n_joints; k++) {
		const struct skel_chain_fit *f = &fits[k];
		fprintf(fp, " {\"name\":");
		json_write_string(fp, prior->joints[k].name);
		fprintf(fp, ",\"status\":\"%s\",\"pixels\":%zu,\"pairs\":%d,\"max_rotation_deg\":%.4g,"
			"\"q_free\":%d,\"conditioning\":%.4g,\"axis\":", skel_status_name(f->status), f->pixels,
			f->pairs, f->rotation_deg, f->q_free, f->conditioning);
		write_vec(fp, f->axis, 3);
		fprintf(fp, ",\"axis_confidence\":%.4g,\"bend_axis\":", f->axis_confidence);
		write_vec(fp, f->bend_axis, 3);
		fprintf(fp, ",\"bend_confidence\":%.4g,\"bend_deg\":%.4g,\"prior_offset\":", f->bend_confidence,
			f->bend_deg);
		write_vec(fp, prior->joints[k].offset, 3);
		fputs(",\"offset\":", fp);
		write_vec(fp, f->offset, 3);
		fprintf(fp, "}%s\n", k + 1 < prior->n_joints ? "," : "");
	}
	fputs("]}\n", fp);
}

/* --chain: skel_chain_solve with mocap track's settings (the silhouette where there is a
 * background), the skeleton and the report written as for the planar side. */
static int run_chain(const struct options *o, const struct body_model *bm, const struct frame *const *fp,
		     int n, const double *values0, const struct trk_camera *cam, struct trk_bg *bg,
		     unsigned w, unsigned h)
{
	const struct mo_motion *m = bm->skel;
	struct skel_chain_config cfg = {
		.method = (enum skel_chain_method)(o->chain - 1), .bg = bg, .hold = bm->held,
		.track = { .width = w, .height = h, .iterations = 8, .prior = 1e-3, .scale_prior = 1e6,
			   .silhouette = bg ? 1 : 0, .coverage = bg ? 0.3 : 0, .fg_threshold = o->fg_threshold },
		.min_pixels = o->min_pixels > 0 ? (size_t)o->min_pixels : 0,
		.search_sweeps = (unsigned)o->sweeps,
		.search_coarse = o->coarse > 0 ? (unsigned)o->coarse : 0,
		.search_full_size = o->coarse == 0,
	};
	struct skel_chain_fit *fits = xcalloc((size_t)m->n_joints, sizeof(*fits));
	struct skel_chain_summary sum = { 0 };
	struct mo_motion *solved = NULL;
	struct atomic_file rep = { 0 };
	struct timespec t0, t1;
	int rc = 1;

	if (!o->quiet && isatty(STDERR_FILENO))
		fprintf(stderr, "solve: %s on %d frames: every step tracks them all again...\r",
			o->chain - 1 == SKEL_CHAIN_RELATION ? "offset rows" : "bone-length search", n);
	clock_gettime(CLOCK_MONOTONIC, &t0);
	int r = skel_chain_solve(&cfg, fp, n, m, values0, cam, bm->caps, bm->n_caps, fits, &sum, &solved);
	clock_gettime(CLOCK_MONOTONIC, &t1);
	double ms = 1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-6 * (double)(t1.tv_nsec - t0.tv_nsec);
	if (r == -ENODATA) {
		fprintf(stderr, "mocap solve: %s: frames %ld:%ld: no joint could be solved (do the limbs move?)\n",
			o->video, o->first, o->last);
		for (int k = 0; k < m->n_joints; k++)
			if (fits[k].pixels)
				fprintf(stderr, "  %s: %s, %zu pixels, largest turn %.1f degrees\n", m->joints[k].name,
					skel_status_name(fits[k].status), fits[k].pixels, fits[k].rotation_deg);
		goto done;
	}
	if (r) {
		fprintf(stderr, "mocap solve: %s: the chain solve failed: %s\n", o->video, strerror(-r));
		goto done;
	}
	if (write_skeleton(o, solved, values0))
		goto done;
	if (o->report) {
		if (atomic_file_open(&rep, o->report))
			goto done;
		write_chain_report(rep.fp, o, m, fits, &sum, ms, cam);
		if (atomic_file_commit(&rep))
			goto done;
	}
	if (!o->quiet)
		fprintf(stderr, "solve: %d frames, %d joints solved (chain; fit %.4g -> %.4g, %d tracking runs, "
			"%d at half size), %.1f s -> %s\n", n, sum.n_solved, sum.fit_prior, sum.fit_solved,
			sum.evaluations, sum.evaluations_coarse, ms * 1e-3, o->out);
	rc = 0;
done:
	atomic_file_abort(&rep);
	mo_motion_destroy(solved);
	free(fits);
	return rc;
}

static int run(const struct options *o)
{
	struct mo_motion *m = NULL, *solved = NULL;
	struct body_model bm = { 0 };
	struct cap_source *src = NULL;
	struct skel_planar *sp = NULL;
	struct skel_joint_fit *fits = NULL;
	struct atomic_file rep = { 0 };
	struct mo_xform *world = NULL;
	uint8_t **luma = NULL;
	struct frame *frames = NULL;
	const struct frame **fp = NULL;
	int rc = 1, n = (int)(o->last - o->first), got = 0;
	char *uri = NULL, why[1200];
	/* The prior skeleton, its camera and capsules: the setup mocap track and mocapd use. */
	struct body_options bo = { .skeleton = o->init, .camera = o->camera, .shape = o->shape,
				   .init_frame = (size_t)o->init_frame, .no_chain = true,
				   .camera_later = o->calibrate > 0 || o->have_box };
	struct trk_bg *bg = NULL;
	uint8_t *fg = NULL;
	unsigned fw = 0, fh = 0;

	if (body_model_load(&bo, &bm, why, sizeof(why))) {
		fprintf(stderr, "mocap solve: %s\n", why);
		goto done;
	}
	m = bm.skel;
	const struct rnd_camera *rcam = bm.camera;
	const double *values0 = mo_frame(m, (size_t)o->init_frame);
	struct trk_camera cam = { 0 }; /* focal 0: scaled orthographic unless set */
	world = xcalloc((size_t)m->n_joints, sizeof(*world));
	mo_fk(m, values0, world);
	if (rcam)
		/* the planar side needs the scaled orthographic camera; the chain's tracker takes
		 * the render camera itself, perspective included */
		body_model_camera(&bm, world[0].t, rcam->width, rcam->height, o->chain ? 1 : 0, &cam);

	size_t ulen = strlen(o->video) + 8;
	uri = xmalloc(ulen);
	snprintf(uri, ulen, "file:%s", o->video);
	if (cap_open(&(struct cap_config){ .uri = uri }, &src))
		goto done;
	luma = xcalloc((size_t)n, sizeof(*luma));
	frames = xcalloc((size_t)n, sizeof(*frames));
	fp = xcalloc((size_t)n, sizeof(*fp));
	for (long vidx = 0; vidx < o->last + o->calibrate; vidx++) {
		const struct frame *f;
		long idx = vidx - o->calibrate; /* the take's frame (the video's without --calibrate) */
		int r = cap_next(src, -1, &f);
		if (r == -ENODATA)
			break;
		if (r) {
			fprintf(stderr, "mocap solve: %s: cannot read frame %ld\n", o->video, vidx);
			goto done;
		}
		if ((o->calibrate || o->bg_flat >= 0 || o->take.on) && !bg) {
			if (trk_bg_create(f->width, f->height, &bg) ||
			    (o->take.on && take_background_load("solve", o->video, &o->take, f->width, f->height, bg,
								NULL, o->quiet))) {
				cap_release(src, f);
				goto done;
			}
			if (o->bg_flat >= 0)
				trk_bg_set_flat(bg, o->bg_flat);
			fg = xcalloc((size_t)f->width * f->height, 1);
		}
		if (idx < 0) {
			/* the empty scene: the background model, not a frame of the solve */
			r = trk_bg_add(bg, f);
			cap_release(src, f);
			if (r) {
				fprintf(stderr, "mocap solve: %s: frame %ld: frame size changed\n", o->video, vidx);
				goto done;
			}
			continue;
		}
		if (o->have_box && idx == o->first &&
		    init_box_camera("solve", o->box, bm.caps, bm.n_caps, world, f->width, f->height, &cam)) {
			cap_release(src, f);
			goto done;
		}
		if (o->calibrate && idx == o->first) {
			/* the dancer in the pose of --init-frame: the camera from the silhouette */
			int nfg = trk_bg_foreground(bg, f, o->fg_threshold, fg);
			if (nfg < 0 || body_fit_camera(bm.caps, bm.n_caps, world, fg, f->width, f->height, &cam)) {
				fprintf(stderr, "mocap solve: %s: frame %ld: no dancer to calibrate on "
					"(%d foreground pixels after %ld empty frames)\n", o->video, vidx, nfg,
					o->calibrate);
				cap_release(src, f);
				goto done;
			}
		}
		if (!rcam && !fw) {
			fw = f->width;
			fh = f->height;
		}
		if (!rcam && (f->width != fw || f->height != fh)) {
			fprintf(stderr, "mocap solve: %s: frame %ld: frame size changed\n", o->video, vidx);
			cap_release(src, f);
			goto done;
		}
		if (rcam && (f->width != rcam->width || f->height != rcam->height)) {
			fprintf(stderr, "mocap solve: %s: frames are %ux%u, the camera of %s is %ux%u\n", o->video,
				f->width, f->height, o->camera, rcam->width, rcam->height);
			cap_release(src, f);
			goto done;
		}
		if (idx >= o->first) {
			size_t bytes = (size_t)f->width * f->height;
			luma[got] = xmalloc(bytes);
			for (unsigned y = 0; y < f->height; y++)
				memcpy(luma[got] + (size_t)y * f->width, f->luma + (size_t)y * f->stride, f->width);
			frames[got] = (struct frame){ .luma = luma[got], .width = f->width, .height = f->height,
						      .stride = f->width };
			fp[got] = &frames[got];
			got++;
		}
		cap_release(src, f);
	}
	if (got < n) {
		if (o->calibrate)
			fprintf(stderr, "mocap solve: %s: --calibrate %ld --frames %ld:%ld, but the video ends "
				"after %ld frames\n", o->video, o->calibrate, o->first, o->last,
				o->calibrate + o->first + got);
		else
			fprintf(stderr, "mocap solve: %s: --frames %ld:%ld, but the video ends after %ld frames\n",
				o->video, o->first, o->last, o->first + got);
		goto done;
	}

	if (o->chain) {
		rc = run_chain(o, &bm, fp, n, values0, &cam, bg, rcam ? rcam->width : fw, rcam ? rcam->height : fh);
		goto done;
	}
	struct skel_planar_config cfg = { .width = rcam ? rcam->width : fw, .height = rcam ? rcam->height : fh,
					  .joint_margin = o->joint_margin, .min_pixels = (size_t)o->min_pixels,
					  .refine = (unsigned)o->refine };
	struct timespec t0, t1;
	fits = xcalloc((size_t)m->n_joints, sizeof(*fits));
	if (skel_planar_create(&cfg, &sp))
		goto done;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	int r = skel_planar_solve(sp, fp, n, m, values0, &cam, bm.caps, bm.n_caps, fits, &solved);
	clock_gettime(CLOCK_MONOTONIC, &t1);
	double ms = 1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-6 * (double)(t1.tv_nsec - t0.tv_nsec);
	if (r) {
		fprintf(stderr, "mocap solve: %s: frames %ld:%ld: no joint could be solved (do the limbs move?)\n",
			o->video, o->first, o->last);
		for (int k = 0; k < m->n_joints; k++)
			if (fits[k].pixels || fits[k].status != SKEL_NO_MOTION)
				fprintf(stderr, "  %s: %s, %zu pixels, confidence %.3f\n", m->joints[k].name,
					skel_status_name(fits[k].status), fits[k].pixels, fits[k].hinge.confidence);
		goto done;
	}
	if (write_skeleton(o, solved, values0))
		goto done;
	if (o->report) {
		if (atomic_file_open(&rep, o->report))
			goto done;
		write_report(rep.fp, o, m, solved, fits, ms, &cam);
		if (atomic_file_commit(&rep))
			goto done;
	}
	if (!o->quiet) {
		int ns = 0;
		for (int k = 0; k < m->n_joints; k++)
			ns += fits[k].status == SKEL_SOLVED;
		fprintf(stderr, "solve: %d frames, %d joints solved, %.1f ms -> %s\n", n, ns, ms, o->out);
	}
	rc = 0;
done:
	atomic_file_abort(&rep);
	cap_close(src);
	skel_planar_destroy(sp);
	trk_bg_destroy(bg);
	free(fg);
	for (int i = 0; luma && i < n; i++)
		free(luma[i]);
	free(luma);
	free(frames);
	free(fp);
	free(fits);
	free(world);
	free(uri);
	mo_motion_destroy(solved);
	body_model_destroy(&bm);
	return rc;
}

int cmd_solve(int argc, char **argv)
{
	struct options o;
	int rc;

	if (cli_wants_help(argc, argv)) {
		fputs(usage_text, stdout);
		return 0;
	}
	rc = parse(argc, argv, &o);
	return rc ? rc : run(&o);
}
