/* SPDX-License-Identifier: MIT */
/* mocap track: joint angles from a video by the kinematic-chain twist tracker, written as BVH. */
#define LOG_TAG "track"
#include "cli/cli.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "capture/capture.h"
#include "cli/real_video.h"
#include "common/atomic_file.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "render/render.h"
#include "skeleton_solve/body_setup.h"
#include "tracker/tracker.h"

static const char usage_text[] =
    "usage: mocap track F.y4m --init SKEL.bvh (--truth T.json | --camera C.json | --calibrate N)\n"
    "                   -o TAKE.bvh [options]\n"
    "\n"
    "Tracks a body through the frames of F.y4m, frame to frame, with the gradient\n"
    "kinematic-chain tracker (thesis 2.2.4), from a known pose of the first frame, and\n"
    "writes the channel values of every frame as BVH on the skeleton of SKEL.bvh.\n"
    "With a background (--background, or --calibrate) the model's outline is also held\n"
    "to the foreground silhouette every frame (drift control), lost frames are detected\n"
    "and the track recovers from the last good pose.\n"
    "\n"
    "      --calibrate N         kiosk start: frames 0..N-1 are the empty scene (background\n"
    "                            model), frame N shows the dancer in the pose of frame\n"
    "                            --init-frame of SKEL.bvh (A- or T-pose), facing the camera;\n"
    "                            the camera's scale comes from the silhouette's height and\n"
    "                            its position from the silhouette's box. The take starts at N\n"
    "      --init-box X0,Y0,X1,Y1  a hand-given start without a camera or background: the\n"
    "                            dancer's box in the first frame (pixels), fitted as with\n"
    "                            --calibrate, in the pose of --init-frame of SKEL.bvh\n"
    "      --background B        flat:LEVEL, E.y4m (frames of the empty scene), or\n"
    "                            take[:N[:METHOD]]: estimated from F.y4m itself, for video\n"
    "                            without empty frames (a fixed camera, a person who moves):\n"
    "                            N frames (64) spread over the take, per pixel the value of\n"
    "                            its longest still run (METHOD run, the default), the value it\n"
    "                            shows most often (mode) or the median (median); pixels seldom\n"
    "                            uncovered take the value nearest the scene around them filled\n"
    "                            in, with a weaker test (METHOD-nofill: per pixel only); each\n"
    "                            frame's exposure (automatic gain) is divided out (-nogain: not)\n"
    "      --save-background OUT.y4m  with take: the estimate as 3 frames: the background,\n"
    "                            the support (255: every kept frame agrees), 3 x the spread\n"
    "      --align-background    with take: a camera that shifts by a few pixels; the kept\n"
    "                            frames are registered to their per-pixel median before the\n"
    "                            estimate, and every tracked frame's shift and gain against the\n"
    "                            estimate is fitted (without the last frame's foreground) and\n"
    "                            the background moved onto the frame before its foreground test\n"
    "      --silhouette W        weight of the silhouette rows (1 with a background)\n"
    "      --coverage W          weight of the rows that pull the model over foreground it\n"
    "                            misses, relative to the silhouette's (0.3)\n"
    "      --fg-threshold T      foreground: more than T grey levels from the background (10)\n"
    "      --hold PATTERNS       channels held at their first value (JOINT.CHANNEL globs,\n"
    "                            comma-separated; default: *HipJoint,*Shoulder if the\n"
    "                            skeleton has them, the CMU bones that never move; \"\" none)\n"
    "      --overlay OUT.y4m     the frames with the model's outline, bones and joints drawn\n"
    "                            (with a background also the foreground's outline, dotted)\n"
    "  -o, --output TAKE.bvh     the take (written atomically)\n"
    "      --init SKEL.bvh       skeleton and body shapes (capsules as mocap render makes them)\n"
    "      --skeleton S.bvh      bone lengths from S.bvh (mocap solve's output): every joint's\n"
    "                            OFFSET copied by name into the --init skeleton, whose\n"
    "                            channels and pose are kept; the capsules follow\n"
    "      --init-frame N        the pose of frame N of SKEL.bvh starts the track (0);\n"
    "                            with --truth, frame N of the truth file\n"
    "      --truth T.json        a render truth file: its camera, and the channel values of\n"
    "                            its first (or --init-frame) frame as the starting pose\n"
    "      --camera C.json       camera only, from a file in the render truth format\n"
    "      --shape FILE          capsule radius overrides, as mocap render --shape\n"
    "      --radius-scale F      multiply every capsule radius by F (1)\n"
    "      --iterations N        Gauss-Newton iterations per pyramid level at most (8)\n"
    "      --robust K            Tukey weights on It with cut-off K grey levels (0: least squares)\n"
    "      --predict             start each frame from a constant-velocity prediction\n"
    "      --prior W             weight of the pull towards the previous frame's pose (0.001)\n"
    "      --free-scale          let the camera scale change (default: held, as for a dancer\n"
    "                            at a constant distance from the camera)\n"
    "      --twist-anchor G      pull of each limb's twist about its own axis (which the image\n"
    "                            barely sees) towards the starting pose (0: none; 0.001\n"
    "                            helped the rendered walks and hurt the dance)\n"
    "      --reference W[,DEG]   weight of the rows that hold every segment to its appearance in\n"
    "                            the first frame (drift control without a background; 0: off,\n"
    "                            3 measured best); with DEG the reference is taken again from\n"
    "                            a good frame once a joint has turned DEG degrees from it\n"
    "      --reference-bank N    keep up to N (2-16) references with --reference: the first\n"
    "                            frame and good frames whose view of some segment is new (DEG\n"
    "                            of --reference, 20), each segment held to the nearest view\n"
    "      --limb-search         with a background: a limb (arm, leg) whose segments slid off\n"
    "                            the silhouette is searched again, the rest of the body held\n"
    "      --no-limits           no anatomical joint limits (default: CMU joint names limited)\n"
    "      --log L.jsonl         per frame: status, iterations, residual, quality, IoU with the\n"
    "                            silhouette, lost/recovered, per-joint quality, 2D joints, channels\n"
    "  -q, --quiet               no progress line\n";

struct options {
	const char *video, *out, *init, *skeleton, *truth, *camera, *shape, *log, *background, *hold, *overlay;
	const char *save_bg;
	struct take_background take; /* --background take[...] */
	long init_frame, iterations, calibrate;
	double box[4];
	int have_box;
	double radius_scale, robust, prior, silhouette, coverage, fg_threshold, twist_anchor;
	double reference, reference_refresh;
	long reference_bank;
	int no_limits, limb_search;
	int predict, quiet, free_scale;
	int align_bg; /* --align-background */
};


static int parse(int argc, char **argv, struct options *o)
{
	enum { O_INIT = 256, O_INIT_FRAME, O_TRUTH, O_CAMERA, O_SHAPE, O_RSCALE, O_ITER, O_ROBUST, O_PREDICT, O_LOG, O_PRIOR, O_FREE,
	       O_CALIB, O_BG, O_SIL, O_COV, O_FGT, O_HOLD, O_OVERLAY, O_BOX, O_SKELETON,
	       O_ANCHOR, O_NOLIM, O_REF, O_BANK, O_LIMB, O_SAVEBG, O_ALIGN };
	static const struct option opts[] = {
		{ "output", required_argument, NULL, 'o' },     { "init", required_argument, NULL, O_INIT },
		{ "init-frame", required_argument, NULL, O_INIT_FRAME },
		{ "truth", required_argument, NULL, O_TRUTH },  { "camera", required_argument, NULL, O_CAMERA },
		{ "shape", required_argument, NULL, O_SHAPE },  { "radius-scale", required_argument, NULL, O_RSCALE },
		{ "iterations", required_argument, NULL, O_ITER },
		{ "robust", required_argument, NULL, O_ROBUST }, { "predict", no_argument, NULL, O_PREDICT },
		{ "prior", required_argument, NULL, O_PRIOR }, { "free-scale", no_argument, NULL, O_FREE },
		{ "log", required_argument, NULL, O_LOG },      { "quiet", no_argument, NULL, 'q' },
		{ "calibrate", required_argument, NULL, O_CALIB }, { "background", required_argument, NULL, O_BG },
		{ "silhouette", required_argument, NULL, O_SIL }, { "coverage", required_argument, NULL, O_COV },
		{ "fg-threshold", required_argument, NULL, O_FGT }, { "hold", required_argument, NULL, O_HOLD },
		{ "overlay", required_argument, NULL, O_OVERLAY }, { "init-box", required_argument, NULL, O_BOX },
		{ "skeleton", required_argument, NULL, O_SKELETON },
		{ "twist-anchor", required_argument, NULL, O_ANCHOR }, { "no-limits", no_argument, NULL, O_NOLIM },
		{ "reference", required_argument, NULL, O_REF },
		{ "reference-bank", required_argument, NULL, O_BANK },
		{ "limb-search", no_argument, NULL, O_LIMB },
		{ "save-background", required_argument, NULL, O_SAVEBG },
		{ "align-background", no_argument, NULL, O_ALIGN },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	memset(o, 0, sizeof(*o));
	o->radius_scale = 1;
	o->iterations = 8;
	o->prior = 1e-3;
	o->twist_anchor = 0;
	o->silhouette = -1;
	o->coverage = 0.3;
	o->fg_threshold = 10;
	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, "o:q", opts, NULL)) != -1) {
		switch (c) {
		case 'o': o->out = optarg; break;
		case 'q': o->quiet = 1; break;
		case O_INIT: o->init = optarg; break;
		case O_SKELETON: o->skeleton = optarg; break;
		case O_INIT_FRAME:
			if (cli_parse_long("--init-frame", optarg, 0, 1L << 30, &o->init_frame))
				return 2;
			break;
		case O_TRUTH: o->truth = optarg; break;
		case O_CAMERA: o->camera = optarg; break;
		case O_SHAPE: o->shape = optarg; break;
		case O_RSCALE:
			if (cli_parse_double("--radius-scale", optarg, &o->radius_scale))
				return 2;
			if (!(o->radius_scale > 0 && o->radius_scale < 10))
				return cli_usage_error("track", "--radius-scale %s: expected a number in (0, 10)", optarg);
			break;
		case O_ITER:
			if (cli_parse_long("--iterations", optarg, 1, 1000, &o->iterations))
				return 2;
			break;
		case O_ROBUST:
			if (cli_parse_double("--robust", optarg, &o->robust))
				return 2;
			if (o->robust < 0)
				return cli_usage_error("track", "--robust %s: expected K >= 0", optarg);
			break;
		case O_PREDICT: o->predict = 1; break;
		case O_FREE: o->free_scale = 1; break;
		case O_NOLIM: o->no_limits = 1; break;
		case O_ANCHOR:
			if (cli_parse_double("--twist-anchor", optarg, &o->twist_anchor))
				return 2;
			if (o->twist_anchor < 0)
				return cli_usage_error("track", "--twist-anchor %s: expected G >= 0", optarg);
			break;
		case O_REF: {
			char *end, *end2 = NULL;

			o->reference = strtod(optarg, &end);
			o->reference_refresh = *end == ',' ? strtod(end + 1, &end2) : 0;
			if (end == optarg || (*end && (*end != ',' || end2 == end + 1 || *end2)) ||
			    !(o->reference >= 0) || !(o->reference_refresh >= 0) || !isfinite(o->reference) ||
			    !isfinite(o->reference_refresh))
				return cli_usage_error("track", "--reference %s: expected W or W,DEG, numbers >= 0", optarg);
			break;
		}
		case O_BANK:
			if (cli_parse_long("--reference-bank", optarg, 0, TRK_REF_BANK_MAX, &o->reference_bank))
				return 2;
			break;
		case O_PRIOR:
			if (cli_parse_double("--prior", optarg, &o->prior))
				return 2;
			if (o->prior < 0)
				return cli_usage_error("track", "--prior %s: expected W >= 0", optarg);
			break;
		case O_LOG: o->log = optarg; break;
		case O_LIMB: o->limb_search = 1; break;
		case O_CALIB:
			if (cli_parse_long("--calibrate", optarg, 1, 100000, &o->calibrate))
				return 2;
			break;
		case O_BG:
			o->background = optarg;
			o->take.on = 0; /* the last --background counts */
			if (!strncmp(optarg, "take", 4) && (!optarg[4] || optarg[4] == ':') &&
			    take_background_parse("track", optarg, &o->take))
				return 2;
			break;
		case O_SAVEBG: o->save_bg = optarg; break;
		case O_ALIGN: o->align_bg = 1; break;
		case O_HOLD: o->hold = optarg; break;
		case O_OVERLAY: o->overlay = optarg; break;
		case O_BOX:
			if (init_box_parse("track", optarg, o->box))
				return 2;
			o->have_box = 1;
			break;
		case O_SIL:
		case O_COV:
		case O_FGT: {
			const char *name = c == O_SIL ? "--silhouette" : c == O_COV ? "--coverage" : "--fg-threshold";
			double *v = c == O_SIL ? &o->silhouette : c == O_COV ? &o->coverage : &o->fg_threshold;

			if (cli_parse_double(name, optarg, v))
				return 2;
			if (*v < 0)
				return cli_usage_error("track", "%s %s: expected a number >= 0", name, optarg);
			break;
		}
		default:
			return cli_usage_error("track", "unknown option '%s' (see mocap track --help)", argv[optind - 1]);
		}
	}
	if (optind != argc - 1)
		return cli_usage_error("track", "expected one video F.y4m (see mocap track --help)");
	o->video = argv[optind];
	if (!o->out)
		return cli_usage_error("track", "no output: give -o TAKE.bvh");
	if (!o->init)
		return cli_usage_error("track", "no initial pose: give --init SKEL.bvh (with --truth or --camera)");
	if (!o->truth && !o->camera && !o->calibrate && !o->have_box)
		return cli_usage_error("track", "no camera: give --truth T.json, --camera C.json, --calibrate N or --init-box");
	if ((o->calibrate || o->have_box) && (o->truth || o->camera || (o->calibrate && o->background) ||
					      (o->calibrate && o->have_box)))
		return cli_usage_error("track", "--calibrate and --init-box find the camera (--calibrate also the "
					       "background): not with --truth, --camera, each other, or --calibrate --background");
	/* options that would do nothing are refused rather than ignored */
	if (o->reference_bank > 1 && !(o->reference > 0))
		return cli_usage_error("track", "--reference-bank keeps references: give --reference W too");
	if (o->align_bg && !o->take.on)
		return cli_usage_error("track", "--align-background registers frames to the take's background: give "
				       "--background take");
	if (o->save_bg && !o->take.on)
		return cli_usage_error("track", "--save-background writes the take's estimate: give --background take");
	if (o->limb_search && !o->background && !o->calibrate)
		return cli_usage_error("track", "--limb-search searches the silhouette: give --background or "
				       "--calibrate too");
	return 0;
}

static void log_frame(FILE *fp, size_t index, const struct trk_track_result *res, const struct trk_camera *cam,
		      const struct mo_motion *m, const double *values, const struct mo_xform *world,
		      const struct trk_track *tt, int sil, const double *shift)
{
	fprintf(fp, "{\"frame\":%zu,\"status\":\"%s\",\"iterations\":%u,\"rms\":%.4g,\"quality\":%.4g,"
		"\"pixels\":%zu,\"scale\":%.9g", index, res ? trk_status_name(res->status) : "start",
		res ? res->iterations : 0, res ? res->rms_residual : 0, res ? res->quality : 1,
		res ? res->pixels : 0, cam->scale);
	if (shift)
		fprintf(fp, ",\"shift\":[%.3f,%.3f],\"gain\":%.4f", shift[0], shift[1], shift[2]);
	if (sil && res) {
		fprintf(fp, ",\"iou\":%.4f,\"lost\":%s,\"recovered\":%s", res->iou, res->lost ? "true" : "false",
			res->recovered ? "true" : "false");
		if (res->limbs_lost)
			fprintf(fp, ",\"limbs_lost\":%u,\"limbs_redetected\":%u", res->limbs_lost, res->limbs_redetected);
		fprintf(fp, ",\"segment_quality\":[");
		for (int j = 0; j < m->n_joints; j++) {
			double q = trk_track_segment_quality(tt, j);

			if (q < 0)
				fprintf(fp, "%snull", j ? "," : "");
			else
				fprintf(fp, "%s%.3f", j ? "," : "", q);
		}
		fprintf(fp, "]");
	}
	fprintf(fp, ",\"uv\":[");
	for (int j = 0; j < m->n_joints; j++) {
		double uv[2];

		trk_camera_project(cam, world[j].t, uv, NULL);
		fprintf(fp, "%s[%.3f,%.3f]", j ? "," : "", uv[0], uv[1]);
	}
	fprintf(fp, "],\"channels\":[");
	for (int k = 0; k < m->n_channels; k++)
		fprintf(fp, "%s%.9g", k ? "," : "", values[k]);
	fprintf(fp, "]}\n");
}

/* The empty scene from --background: flat:LEVEL or the frames of a Y4M file. */
static int load_background(const char *spec, unsigned w, unsigned h, struct trk_bg *bg)
{
	struct cap_source *src = NULL;
	const struct frame *f;
	char *uri;
	size_t n = 0;
	int rc = -1;

	if (!strncmp(spec, "flat:", 5)) {
		double level;

		if (cli_parse_double("--background flat:", spec + 5, &level))
			return -1;
		if (!(level >= 0 && level <= 255)) {
			fprintf(stderr, "mocap track: --background %s: a level in 0..255\n", spec);
			return -1;
		}
		trk_bg_set_flat(bg, level);
		return 0;
	}
	uri = xmalloc(strlen(spec) + 8);
	sprintf(uri, "file:%s", spec);
	if (cap_open(&(struct cap_config){ .uri = uri }, &src))
		goto done;
	while (cap_next(src, -1, &f) == 0) {
		if (f->width != w || f->height != h) {
			fprintf(stderr, "mocap track: %s: background frames are %ux%u, the video's %ux%u\n", spec,
				f->width, f->height, w, h);
			cap_release(src, f);
			goto done;
		}
		trk_bg_add(bg, f);
		cap_release(src, f);
		n++;
	}
	if (!n) {
		fprintf(stderr, "mocap track: %s: no background frames\n", spec);
		goto done;
	}
	rc = 0;
done:
	cap_close(src);
	free(uri);
	return rc;
}

static void put(uint8_t *img, unsigned w, unsigned h, long x, long y, uint8_t v)
{
	if (x >= 0 && y >= 0 && x < (long)w && y < (long)h)
		img[(size_t)y * w + (size_t)x] = v;
}

/* The overlay: the model's outline (white, from the support map at the estimate), bones
 * (black lines) and joints (white squares with a black dot) over the frame. */
static void draw_overlay(uint8_t *img, const struct frame *f, const uint8_t *labels, const uint8_t *fg,
			 const struct mo_motion *m, const struct mo_xform *world, const struct trk_camera *cam)
{
	unsigned w = f->width, h = f->height;

	for (unsigned y = 0; y < h; y++)
		memcpy(img + (size_t)y * w, f->luma + (size_t)y * f->stride, w);
	/* The foreground's outline dotted black and white (visible on any scene), under the
	 * model's: where the two part is where the silhouette pulls. */
	for (unsigned y = 1; fg && y + 1 < h; y++)
		for (unsigned x = 1; x + 1 < w; x++) {
			size_t k = (size_t)y * w + x;

			if (fg[k] && (!fg[k - 1] || !fg[k + 1] || !fg[k - w] || !fg[k + w]))
				img[k] = (x + y) % 2 ? 0 : 255;
		}
	for (unsigned y = 1; y + 1 < h; y++)
		for (unsigned x = 1; x + 1 < w; x++) {
			size_t k = (size_t)y * w + x;

			if (labels[k] && (!labels[k - 1] || !labels[k + 1] || !labels[k - w] || !labels[k + w]))
				img[k] = 255;
		}
	for (int j = 0; j < m->n_joints; j++) {
		double a[2], b[2];
		int p = m->joints[j].parent;

		trk_camera_project(cam, world[j].t, a, NULL);
		if (p >= 0) {
			trk_camera_project(cam, world[p].t, b, NULL);
			int steps = (int)fmin(2000, ceil(hypot(a[0] - b[0], a[1] - b[1])));

			for (int i = 0; i <= steps; i++) {
				double u = steps ? (double)i / steps : 0;

				put(img, w, h, lround(b[0] + u * (a[0] - b[0])), lround(b[1] + u * (a[1] - b[1])), 0);
			}
		}
	}
	for (int j = 0; j < m->n_joints; j++) {
		double a[2];

		trk_camera_project(cam, world[j].t, a, NULL);
		for (int dy = -1; dy <= 1; dy++)
			for (int dx = -1; dx <= 1; dx++)
				put(img, w, h, lround(a[0]) + dx, lround(a[1]) + dy, dx || dy ? 255 : 0);
	}
}

static int run(const struct options *o)
{
	struct mo_motion *m = NULL;
	struct body_model bm = { 0 };
	struct trk_capsule *caps = NULL;
	struct trk_body *tb = NULL;
	struct trk_track *tt = NULL;
	struct trk_bg *bg = NULL;
	struct trk_bgalign *ba = NULL; /* --align-background */
	double shift[3] = { 0, 0, 1 }, shift_lo[2] = { 0, 0 }, shift_hi[2] = { 0, 0 }, align_ms = 0;
	size_t align_failed = 0;
	struct cap_source *src = NULL;
	struct atomic_file out = { 0 }, logf = { 0 }, ovf = { 0 };
	struct mo_xform *world = NULL;
	struct trk_camera cam = { 0 }; /* focal 0: scaled orthographic unless set */
	double *values = NULL, *rv = NULL, *anchor = NULL, *lo = NULL, *hi = NULL;
	const int *map = NULL;
	int n_free = 0, n_limited = 0;
	uint8_t *fg = NULL, *labels = NULL, *ovimg = NULL;
	float *depth = NULL;
	char *uri = NULL, why[1200];
	size_t n = 0, index = 0, unconverged = 0, lost = 0, recovered = 0;
	int rc = 1, n_caps = 0, sil = 0;
	const struct frame *f;
	bool tty = !o->quiet && isatty(2);
	struct timespec t0, t1;
	const struct rnd_camera *rc_cam = NULL;
	/* Skeleton (with --skeleton's solved offsets), truth or camera, capsules, held
	 * channels and the chain: the one setup mocap solve and mocapd use too. With --truth,
	 * --init-frame counts the truth's frames: a take recorded from a looping replay starts
	 * wherever the clip was. */
	struct body_options bo = { .skeleton = o->init, .solved = o->skeleton, .truth = o->truth,
				   .camera = o->camera, .shape = o->shape, .radius_scale = o->radius_scale,
				   .init_frame = (size_t)o->init_frame, .hold = o->hold,
				   .camera_later = o->calibrate || o->have_box };

	if (body_model_load(&bo, &bm, why, sizeof(why))) {
		fprintf(stderr, "mocap track: %s\n", why);
		goto done;
	}
	m = mo_motion_clone(bm.skel);  /* the take: this hierarchy, the tracked frames */
	caps = bm.caps, n_caps = bm.n_caps;
	tb = bm.body, map = bm.map, n_free = bm.n_free;
	values = xcalloc((size_t)m->n_channels + 1, sizeof(double));
	rv = xcalloc((size_t)m->n_channels + 1, sizeof(double));
	body_model_start_pose(&bm, bm.init_frame, values);
	world = xcalloc((size_t)m->n_joints, sizeof(*world));
	mo_fk(m, values, world);
	if (bm.camera) {
		rc_cam = bm.camera;
		body_model_camera(&bm, world[0].t, rc_cam->width, rc_cam->height, 1, &cam);
	}
	for (int k = 0; k < n_free; k++)
		rv[k] = values[map[k]];
	/* Per-DOF pulls and joint limits (bench/track_bench --twist-anchor, --limits;
	 * docs/tracker.md). The limits are on by default: on the rendered CMU walk they lowered
	 * the 2D error and on every CMU clip the angle error; the anchor is off, it cost the
	 * dance 3 px. */
	anchor = xcalloc((size_t)n_free + 1, sizeof(double));
	lo = xcalloc((size_t)n_free + 1, sizeof(double));
	hi = xcalloc((size_t)n_free + 1, sizeof(double));
	trk_twist_share(m, map, n_free, anchor);
	for (int k = 0; k < n_free; k++)
		anchor[k] = o->twist_anchor * anchor[k] * anchor[k];
	if (!o->no_limits)
		n_limited = trk_cmu_limits(m, map, n_free, lo, hi);

	size_t ulen = strlen(o->video) + 8;

	uri = xmalloc(ulen);
	snprintf(uri, ulen, "file:%s", o->video);
	if (cap_open(&(struct cap_config){ .uri = uri }, &src))
		goto done;
	if (o->log && atomic_file_open(&logf, o->log))
		goto done;
	if (o->overlay && atomic_file_open(&ovf, o->overlay))
		goto done;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	for (;; index++) {
		int r = cap_next(src, -1, &f);
		struct trk_track_result res;

		if (r == -ENODATA)
			break;
		if (r) {
			fprintf(stderr, "mocap track: %s: cannot read frame %zu\n", o->video, index);
			goto done;
		}
		if (!bg && (o->calibrate || o->background)) {
			if (trk_bg_create(f->width, f->height, &bg) ||
			    (o->take.on && !o->align_bg &&
			     take_background_load("track", o->video, &o->take, f->width, f->height, bg, o->save_bg,
						  o->quiet)) ||
			    (o->align_bg && take_background_align("track", o->video, &o->take, f->width, f->height, bg,
								  o->save_bg, o->quiet, &ba)) ||
			    (o->background && !o->take.on && load_background(o->background, f->width, f->height, bg))) {
				cap_release(src, f);
				goto done;
			}
			fg = xcalloc((size_t)f->width * f->height, 1);
		}
		if (o->calibrate && index < (size_t)o->calibrate) {
			/* The empty scene: the background model, not part of the take. */
			r = trk_bg_add(bg, f);
			cap_release(src, f);
			if (r) {
				fprintf(stderr, "mocap track: %s: frame %zu: frame size changed\n", o->video, index);
				goto done;
			}
			continue;
		}
		if (ba) {
			/* The background moved onto this frame before the tracker's foreground test. */
			struct trk_bgalign_result ar;
			struct timespec a0, a1;

			clock_gettime(CLOCK_MONOTONIC, &a0);
			if (trk_bgalign_frame(ba, f, o->fg_threshold, bg, &ar)) {
				fprintf(stderr, "mocap track: %s: frame %zu: cannot register it to the background\n",
					o->video, index);
				cap_release(src, f);
				goto done;
			}
			clock_gettime(CLOCK_MONOTONIC, &a1);
			align_ms += 1e3 * (double)(a1.tv_sec - a0.tv_sec) + 1e-6 * (double)(a1.tv_nsec - a0.tv_nsec);
			align_failed += ar.status != TRK_CONVERGED && ar.status != TRK_MAX_ITERATIONS;
			shift[0] = ar.dx;
			shift[1] = ar.dy;
			shift[2] = ar.gain;
			for (int a = 0; a < 2; a++) {
				shift_lo[a] = !index || shift[a] < shift_lo[a] ? shift[a] : shift_lo[a];
				shift_hi[a] = !index || shift[a] > shift_hi[a] ? shift[a] : shift_hi[a];
			}
		}
		if (!tt) {
			sil = bg && (o->silhouette < 0 || o->silhouette > 0);
			struct trk_track_config cfg = { .width = f->width, .height = f->height,
							.iterations = (unsigned)o->iterations,
							.robust_k = o->robust, .predict = o->predict,
							.prior = o->prior,
							.scale_prior = o->free_scale ? 0 : 1e6,
							.silhouette = sil ? (o->silhouette < 0 ? 1 : o->silhouette) : 0,
							.coverage = o->coverage, .fg_threshold = o->fg_threshold,
							.anchor = o->twist_anchor > 0 ? anchor : NULL,
							.reference = o->reference, .reference_refresh = o->reference_refresh,
							.reference_bank = (unsigned)o->reference_bank,
							.limb_search = o->limb_search,
							.lo = n_limited ? lo : NULL, .hi = n_limited ? hi : NULL };

			if (rc_cam && (f->width != rc_cam->width || f->height != rc_cam->height)) {
				fprintf(stderr, "mocap track: %s: frames are %ux%u, the camera of %s is %ux%u\n",
					o->video, f->width, f->height, o->truth ? o->truth : o->camera,
					rc_cam->width, rc_cam->height);
				cap_release(src, f);
				goto done;
			}
			if (o->have_box &&
			    init_box_camera("track", o->box, caps, n_caps, world, f->width, f->height, &cam)) {
				cap_release(src, f);
				goto done;
			}
			if (o->calibrate) {
				int nfg = trk_bg_foreground(bg, f, o->fg_threshold, fg);

				if (nfg < 0 || body_fit_camera(caps, n_caps, world, fg, f->width, f->height, &cam)) {
					fprintf(stderr, "mocap track: %s: frame %zu: no dancer to calibrate on "
						"(%d foreground pixels after %ld empty frames)\n", o->video, index,
						nfg, o->calibrate);
					cap_release(src, f);
					goto done;
				}
			}
			if (trk_track_create(&cfg, tb, caps, n_caps, &tt) || trk_track_set_background(tt, sil ? bg : NULL) ||
			    trk_track_start(tt, f, rv, &cam)) {
				cap_release(src, f);
				goto done;
			}
			labels = xcalloc((size_t)f->width * f->height, 1);
			depth = xcalloc((size_t)f->width * f->height, sizeof(float));
			ovimg = xcalloc((size_t)f->width * f->height, 1);
			if (ovf.fp) {
				unsigned num = 0, den = 0;

				cap_frame_rate(src, &num, &den);
				fprintf(ovf.fp, "YUV4MPEG2 W%u H%u F%u:%u Ip A1:1 Cmono\n", f->width, f->height,
					num ? num : 30, den ? den : 1);
			}
			if (logf.fp)
				log_frame(logf.fp, index, NULL, &cam, m, values, world, tt, sil, ba ? shift : NULL);
		} else if (trk_track_step(tt, f, rv, &cam, &res)) {
			fprintf(stderr, "mocap track: %s: frame %zu: tracking failed\n", o->video, index);
			cap_release(src, f);
			goto done;
		} else {
			for (int k = 0; k < n_free; k++)
				values[map[k]] = rv[k];
			mo_fk(m, values, world);
			unconverged += res.status == TRK_MAX_ITERATIONS;
			lost += res.status == TRK_DEGENERATE || res.status == TRK_OUT_OF_VIEW || res.lost;
			recovered += res.recovered;
			if (logf.fp)
				log_frame(logf.fp, index, &res, &cam, m, values, world, tt, sil, ba ? shift : NULL);
		}
		if (ovf.fp) {
			trk_support_render(caps, n_caps, world, &cam, f->width, f->height, labels, depth);
			/* The mask the step used is inside the tracker; the same test again here. */
			if (sil && trk_bg_foreground(bg, f, o->fg_threshold > 0 ? o->fg_threshold : 10, fg) < 0) {
				cap_release(src, f);
				goto done;
			}
			draw_overlay(ovimg, f, labels, sil ? fg : NULL, m, world, &cam);
			fprintf(ovf.fp, "FRAME\n");
			fwrite(ovimg, 1, (size_t)f->width * f->height, ovf.fp);
		}
		cap_release(src, f);
		mo_motion_set_frames(m, n + 1);
		memcpy(mo_frame(m, n), values, (size_t)m->n_channels * sizeof(double));
		n++;
		if (tty && n % 10 == 0)
			fprintf(stderr, "\rtrack: frame %zu", n);
	}
	clock_gettime(CLOCK_MONOTONIC, &t1);
	if (tty)
		fprintf(stderr, "\r");
	if (!n) {
		if (o->calibrate && index)
			fprintf(stderr, "mocap track: %s: only %zu frames, all of them calibration (--calibrate %ld)\n",
				o->video, index, o->calibrate);
		else
			fprintf(stderr, "mocap track: %s: no frames\n", o->video);
		goto done;
	}
	{
		unsigned num = 0, den = 0;

		cap_frame_rate(src, &num, &den);
		if (num && den)
			m->frame_time = (double)den / num;
		else if (bm.truth && bm.truth->frame_time > 0)
			m->frame_time = bm.truth->frame_time;
	}
	if (atomic_file_open(&out, o->out))
		goto done;
	if (mo_bvh_write_stream(m, out.fp) || atomic_file_commit(&out)) {
		fprintf(stderr, "mocap track: %s: cannot write the take\n", o->out);
		goto done;
	}
	if (logf.fp && atomic_file_commit(&logf))
		goto done;
	if (ovf.fp && atomic_file_commit(&ovf))
		goto done;
	if (!o->quiet) {
		double s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);

		fprintf(stderr, "track: %zu frames, %zu not converged, %zu lost, %zu recovered, %.1f ms/frame -> %s\n",
			n, unconverged, lost, recovered, 1e3 * s / (double)n, o->out);
		if (ba)
			fprintf(stderr, "track: background registered: shift x %.2f..%.2f, y %.2f..%.2f px, %zu fits "
				"failed (last shift kept), %.2f ms/frame\n", shift_lo[0], shift_hi[0], shift_lo[1],
				shift_hi[1], align_failed, align_ms / (double)n);
	}
	rc = 0;
done:
	atomic_file_abort(&out);
	atomic_file_abort(&logf);
	atomic_file_abort(&ovf);
	cap_close(src);
	trk_track_destroy(tt);
	trk_bg_destroy(bg);
	trk_bgalign_destroy(ba);
	body_model_destroy(&bm);
	mo_motion_destroy(m);
	free(values);
	free(rv);
	free(anchor);
	free(lo);
	free(hi);
	free(world);
	free(uri);
	free(fg);
	free(labels);
	free(depth);
	free(ovimg);
	return rc;
}

int cmd_track(int argc, char **argv)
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
