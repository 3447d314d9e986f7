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
#include "common/atomic_file.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "render/render.h"
#include "tracker/tracker.h"

static const char usage_text[] =
    "usage: mocap track F.y4m --init SKEL.bvh (--truth T.json | --camera C.json) -o TAKE.bvh [options]\n"
    "\n"
    "Tracks a body through the frames of F.y4m, frame to frame, with the gradient\n"
    "kinematic-chain tracker (thesis 2.2.4), from a known pose of the first frame, and\n"
    "writes the channel values of every frame as BVH on the skeleton of SKEL.bvh.\n"
    "Frame-to-frame tracking drifts; there is no drift control or loss recovery yet.\n"
    "\n"
    "  -o, --output TAKE.bvh     the take (written atomically)\n"
    "      --init SKEL.bvh       skeleton and body shapes (capsules as mocap render makes them)\n"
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
    "      --log L.jsonl         per frame: status, iterations, residual, quality, 2D joints, channels\n"
    "  -q, --quiet               no progress line\n";

struct options {
	const char *video, *out, *init, *truth, *camera, *shape, *log;
	long init_frame, iterations;
	double radius_scale, robust, prior;
	int predict, quiet, free_scale;
};

/* The tracker's camera from a render camera. A perspective camera becomes the scaled
 * orthographic one that matches it at the depth of point x (the body). */
static void to_trk_camera(const struct rnd_camera *rc, const double x[3], struct trk_camera *tc)
{
	memcpy(tc->r, rc->r, sizeof(tc->r));
	mo_mat_vec(rc->r, rc->pos, tc->t);
	for (int i = 0; i < 3; i++)
		tc->t[i] = -tc->t[i];
	tc->cx = rc->cx;
	tc->cy = rc->cy;
	if (rc->proj == RND_ORTHO) {
		tc->scale = rc->scale_px;
	} else {
		double q[3];

		mo_mat_vec(rc->r, x, q);
		double z = q[2] + tc->t[2];

		tc->scale = rc->focal_px / (z > 1e-9 ? z : 1e-9);
	}
}

static int parse(int argc, char **argv, struct options *o)
{
	enum { O_INIT = 256, O_INIT_FRAME, O_TRUTH, O_CAMERA, O_SHAPE, O_RSCALE, O_ITER, O_ROBUST, O_PREDICT, O_LOG, O_PRIOR, O_FREE };
	static const struct option opts[] = {
		{ "output", required_argument, NULL, 'o' },     { "init", required_argument, NULL, O_INIT },
		{ "init-frame", required_argument, NULL, O_INIT_FRAME },
		{ "truth", required_argument, NULL, O_TRUTH },  { "camera", required_argument, NULL, O_CAMERA },
		{ "shape", required_argument, NULL, O_SHAPE },  { "radius-scale", required_argument, NULL, O_RSCALE },
		{ "iterations", required_argument, NULL, O_ITER },
		{ "robust", required_argument, NULL, O_ROBUST }, { "predict", no_argument, NULL, O_PREDICT },
		{ "prior", required_argument, NULL, O_PRIOR }, { "free-scale", no_argument, NULL, O_FREE },
		{ "log", required_argument, NULL, O_LOG },      { "quiet", no_argument, NULL, 'q' },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	memset(o, 0, sizeof(*o));
	o->radius_scale = 1;
	o->iterations = 8;
	o->prior = 1e-3;
	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, "o:q", opts, NULL)) != -1) {
		switch (c) {
		case 'o': o->out = optarg; break;
		case 'q': o->quiet = 1; break;
		case O_INIT: o->init = optarg; break;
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
		case O_PRIOR:
			if (cli_parse_double("--prior", optarg, &o->prior))
				return 2;
			if (o->prior < 0)
				return cli_usage_error("track", "--prior %s: expected W >= 0", optarg);
			break;
		case O_LOG: o->log = optarg; break;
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
	if (!o->truth && !o->camera)
		return cli_usage_error("track", "no camera: give --truth T.json or --camera C.json");
	return 0;
}

static void log_frame(FILE *fp, size_t index, const struct trk_track_result *res, const struct trk_camera *cam,
		      const struct mo_motion *m, const double *values, const struct mo_xform *world)
{
	fprintf(fp, "{\"frame\":%zu,\"status\":\"%s\",\"iterations\":%u,\"rms\":%.4g,\"quality\":%.4g,"
		"\"pixels\":%zu,\"scale\":%.9g,\"uv\":[", index, res ? trk_status_name(res->status) : "start",
		res ? res->iterations : 0, res ? res->rms_residual : 0, res ? res->quality : 1,
		res ? res->pixels : 0, cam->scale);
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

static int run(const struct options *o)
{
	struct mo_motion *m = NULL;
	struct rnd_truth *truth = NULL, *camfile = NULL;
	struct rnd_body *rb = NULL;
	struct trk_capsule *caps = NULL;
	struct trk_body *tb = NULL;
	struct trk_track *tt = NULL;
	struct cap_source *src = NULL;
	struct atomic_file out = { 0 }, logf = { 0 };
	struct mo_xform *world = NULL;
	struct trk_camera cam;
	double *values = NULL;
	char *uri = NULL;
	size_t n = 0, unconverged = 0, lost = 0;
	int rc = 1, n_caps = 0;
	const struct frame *f;
	bool tty = !o->quiet && isatty(2);
	struct timespec t0, t1;

	if (mo_bvh_read(o->init, NULL, &m))
		goto done;
	if (!truth && o->truth && rnd_truth_read(o->truth, &truth))
		goto done;
	if (o->camera && rnd_truth_read(o->camera, &camfile))
		goto done;
	if (truth && truth->n_channels != m->n_channels) {
		fprintf(stderr, "mocap track: %s: %d channels per frame, but %s has %d\n", o->truth,
			truth->n_channels, o->init, m->n_channels);
		goto done;
	}
	if (truth && (size_t)o->init_frame >= truth->n_frames) {
		fprintf(stderr, "mocap track: %s: no frame %ld to start from (%zu frames)\n", o->truth,
			o->init_frame, truth->n_frames);
		goto done;
	}
	if (!truth && (size_t)o->init_frame >= m->n_frames) {
		fprintf(stderr, "mocap track: %s: --init-frame %ld, but the file has %zu frames\n", o->init,
			o->init_frame, m->n_frames);
		goto done;
	}
	values = xcalloc((size_t)m->n_channels + 1, sizeof(double));
	/* With --truth, --init-frame counts the truth's frames: a take recorded from a
	 * looping replay starts wherever the clip was. */
	memcpy(values, truth ? truth->channels + (size_t)o->init_frame * (size_t)truth->n_channels
			     : mo_frame(m, (size_t)o->init_frame),
	       (size_t)m->n_channels * sizeof(double));
	world = xcalloc((size_t)m->n_joints, sizeof(*world));
	mo_fk(m, values, world);
	const struct rnd_camera *rc_cam = camfile ? &camfile->camera : &truth->camera;

	to_trk_camera(rc_cam, world[0].t, &cam);
	if (rnd_body_create(m, truth ? 0 : (size_t)o->init_frame, o->shape, &rb))
		goto done;
	caps = xcalloc((size_t)rb->n_segments, sizeof(*caps));
	for (int i = 0; i < rb->n_segments && n_caps < 254; i++, n_caps++) {
		caps[n_caps].joint = rb->seg[i].joint;
		memcpy(caps[n_caps].a, rb->seg[i].a, sizeof(caps->a));
		memcpy(caps[n_caps].b, rb->seg[i].b, sizeof(caps->b));
		caps[n_caps].radius = rb->seg[i].radius * o->radius_scale;
	}
	if (trk_body_create(m, &tb))
		goto done;

	size_t ulen = strlen(o->video) + 8;

	uri = xmalloc(ulen);
	snprintf(uri, ulen, "file:%s", o->video);
	if (cap_open(&(struct cap_config){ .uri = uri }, &src))
		goto done;
	if (o->log && atomic_file_open(&logf, o->log))
		goto done;
	clock_gettime(CLOCK_MONOTONIC, &t0);
	for (;;) {
		int r = cap_next(src, -1, &f);
		struct trk_track_result res;

		if (r == -ENODATA)
			break;
		if (r) {
			fprintf(stderr, "mocap track: %s: cannot read frame %zu\n", o->video, n);
			goto done;
		}
		if (!tt) {
			struct trk_track_config cfg = { .width = f->width, .height = f->height,
							.iterations = (unsigned)o->iterations,
							.robust_k = o->robust, .predict = o->predict,
							.prior = o->prior,
							.scale_prior = o->free_scale ? 0 : 1e6 };

			if (f->width != rc_cam->width || f->height != rc_cam->height) {
				fprintf(stderr, "mocap track: %s: frames are %ux%u, the camera of %s is %ux%u\n",
					o->video, f->width, f->height, o->truth ? o->truth : o->camera,
					rc_cam->width, rc_cam->height);
				cap_release(src, f);
				goto done;
			}
			if (trk_track_create(&cfg, tb, caps, n_caps, &tt) || trk_track_start(tt, f, values, &cam)) {
				cap_release(src, f);
				goto done;
			}
			if (logf.fp)
				log_frame(logf.fp, 0, NULL, &cam, m, values, world);
		} else if (trk_track_step(tt, f, values, &cam, &res)) {
			fprintf(stderr, "mocap track: %s: frame %zu: tracking failed\n", o->video, n);
			cap_release(src, f);
			goto done;
		} else {
			unconverged += res.status == TRK_MAX_ITERATIONS;
			lost += res.status == TRK_DEGENERATE || res.status == TRK_OUT_OF_VIEW;
			if (logf.fp) {
				mo_fk(m, values, world);
				log_frame(logf.fp, n, &res, &cam, m, values, world);
			}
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
		fprintf(stderr, "mocap track: %s: no frames\n", o->video);
		goto done;
	}
	{
		unsigned num = 0, den = 0;

		cap_frame_rate(src, &num, &den);
		if (num && den)
			m->frame_time = (double)den / num;
		else if (truth && truth->frame_time > 0)
			m->frame_time = truth->frame_time;
	}
	if (atomic_file_open(&out, o->out))
		goto done;
	if (mo_bvh_write_stream(m, out.fp) || atomic_file_commit(&out)) {
		fprintf(stderr, "mocap track: %s: cannot write the take\n", o->out);
		goto done;
	}
	if (logf.fp && atomic_file_commit(&logf))
		goto done;
	if (!o->quiet) {
		double s = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);

		fprintf(stderr, "track: %zu frames, %zu not converged, %zu lost, %.1f ms/frame -> %s\n", n,
			unconverged, lost, 1e3 * s / (double)n, o->out);
	}
	rc = 0;
done:
	atomic_file_abort(&out);
	atomic_file_abort(&logf);
	cap_close(src);
	trk_track_destroy(tt);
	trk_body_destroy(tb);
	rnd_body_destroy(rb);
	rnd_truth_destroy(truth);
	rnd_truth_destroy(camfile);
	mo_motion_destroy(m);
	free(caps);
	free(values);
	free(world);
	free(uri);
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
