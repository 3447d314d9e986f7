/* SPDX-License-Identifier: MIT */
/* mocap render: synthetic video of a body driven by a BVH file, with ground truth. */
#define LOG_TAG "render"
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
#include "common/file.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "render/render.h"

static const char usage_text[] =
    "usage: mocap render MOTION.bvh -o F.y4m [--truth T.json] [options]\n"
    "\n"
    "Renders a body made of capsules along the bones of MOTION.bvh, moving as the file\n"
    "says, and writes the frames as YUV4MPEG2 with exact ground truth beside them.\n"
    "The same command always gives the same bytes.\n"
    "\n"
    "output:\n"
    "  -o, --output F.y4m        frames (mono unless --color)\n"
    "  -t, --truth T.json        camera, joints, per frame 2D/3D joints, visibility, channels\n"
    "      --labels L.y4m        per-pixel segment label video (0 = background, segment i+1)\n"
    "      --color               4:2:0 instead of mono (a mild tint per segment)\n"
    "      --size WxH            image size (default 640x480)\n"
    "      --frames A:B          frames A..B-1 of the (resampled) motion; either may be left out\n"
    "      --fps N               resample the motion to N frames/s (default: the BVH's rate)\n"
    "camera (default: orthographic, framed to the whole motion):\n"
    "      --camera ortho|persp  scaled orthographic (thesis eq 2.14) or perspective\n"
    "      --view AZ[,EL]        degrees; AZ 0 looks along -Z, EL up from the horizon (0,0)\n"
    "      --margin F            framing margin, fraction of each side (0.08)\n"
    "      --scale PX            orthographic pixels per BVH unit (default: framed)\n"
    "      --focal PX            perspective focal length in pixels (default 0.9 x width)\n"
    "      --eye X,Y,Z --look-at X,Y,Z   place the camera (orthographic also needs --scale)\n"
    "appearance:\n"
    "      --texture KIND[:C]    plain, noise, stripes, checks; contrast C in 0..1 (noise:0.5)\n"
    "      --texture-period P    base pattern period in BVH units (default: 4% of stature,\n"
    "                            at least 7 px at the body's scale so nothing aliases)\n"
    "      --background B        flat[:LEVEL], texture[:LEVEL[:CONTRAST]] or y4m:FILE (flat:90)\n"
    "      --shape FILE          radius overrides: lines 'GLOB RADIUS' (joint or joint/child)\n"
    "      --noise S             sensor noise, standard deviation in grey levels (0)\n"
    "      --exposure-drift A    slow gain wander of +-A (fraction, e.g. 0.05) (0)\n"
    "      --blur N              motion blur: N sub-frame samples over the shutter (1)\n"
    "      --shutter F           shutter open for F frame times when blurring (1)\n"
    "      --aa N                N x N sub-pixel samples per pixel (1)\n"
    "      --seed K              appearance and noise seed (1)\n"
    "  -q, --quiet               no progress line\n";

struct options {
	const char *bvh, *out, *truth, *labels, *shape, *background_path;
	unsigned width, height;
	bool color, quiet, have_eye, have_look, have_scale;
	long first, last; /* -1: not given */
	double fps;	  /* 0: the BVH's */
	enum rnd_projection proj;
	double az, el, margin, scale, focal, eye[3], look[3];
	struct rnd_look look_cfg;
	double noise, drift, shutter, texture_period;
	long blur, aa;
};

static int parse_vec(const char *s, double *v, int min_n, int max_n)
{
	int n = 0;
	char *end;

	while (n < max_n) {
		errno = 0;
		v[n] = strtod(s, &end);
		if (end == s || errno || !isfinite(v[n]))
			return -EINVAL;
		n++;
		if (*end == 0)
			break;
		if (*end != ',')
			return -EINVAL;
		s = end + 1;
	}
	return (n >= min_n && *end == 0) ? n : -EINVAL;
}

static int parse_range(const char *s, long *a, long *b)
{
	const char *colon = strchr(s, ':');
	char *end;

	if (!colon)
		return -EINVAL;
	*a = *b = -1;
	if (colon != s) {
		errno = 0;
		*a = strtol(s, &end, 10);
		if (end != colon || errno || *a < 0)
			return -EINVAL;
	}
	if (colon[1]) {
		errno = 0;
		*b = strtol(colon + 1, &end, 10);
		if (*end || errno || *b < 0)
			return -EINVAL;
	}
	return 0;
}

static int parse_texture(const char *s, struct rnd_look *lk)
{
	char kind[32];
	const char *colon = strchr(s, ':');
	size_t n = colon ? (size_t)(colon - s) : strlen(s);
	int t;

	if (n >= sizeof(kind))
		return -EINVAL;
	memcpy(kind, s, n);
	kind[n] = 0;
	t = rnd_texture_parse(kind);
	if (t < 0)
		return -EINVAL;
	lk->texture = (enum rnd_texture)t;
	if (colon) {
		char *end;

		lk->contrast = strtod(colon + 1, &end);
		if (end == colon + 1 || *end || !(lk->contrast >= 0 && lk->contrast <= 1))
			return -EINVAL;
	}
	return 0;
}

static int parse_background(const char *s, struct options *o)
{
	struct rnd_look *lk = &o->look_cfg;
	double v[2];
	int n = 0;

	if (!strncmp(s, "y4m:", 4) && s[4]) {
		lk->background = RND_BG_IMAGE;
		o->background_path = s + 4;
		return 0;
	}
	if (!strncmp(s, "flat", 4) && (s[4] == 0 || s[4] == ':')) {
		lk->background = RND_BG_FLAT;
		s += 4;
	} else if (!strncmp(s, "texture", 7) && (s[7] == 0 || s[7] == ':')) {
		lk->background = RND_BG_TEXTURE;
		s += 7;
	} else {
		return -EINVAL;
	}
	if (*s == ':') {
		char buf[64];

		/* LEVEL[:CONTRAST]: reuse the comma parser on a copy. */
		snprintf(buf, sizeof(buf), "%s", s + 1);
		for (char *p = buf; *p; p++)
			if (*p == ':')
				*p = ',';
		n = parse_vec(buf, v, 1, lk->background == RND_BG_TEXTURE ? 2 : 1);
		if (n < 0 || v[0] < 0 || v[0] > 255 || (n == 2 && (v[1] < 0 || v[1] > 1)))
			return -EINVAL;
		lk->bg_level = v[0];
		if (n == 2)
			lk->bg_contrast = v[1];
	}
	return 0;
}

enum {
	OPT_LABELS = 256,
	OPT_COLOR,
	OPT_SIZE,
	OPT_FRAMES,
	OPT_FPS,
	OPT_CAMERA,
	OPT_VIEW,
	OPT_MARGIN,
	OPT_SCALE,
	OPT_FOCAL,
	OPT_EYE,
	OPT_LOOK,
	OPT_TEXTURE,
	OPT_BACKGROUND,
	OPT_SHAPE,
	OPT_TEXTURE_PERIOD,
	OPT_NOISE,
	OPT_DRIFT,
	OPT_BLUR,
	OPT_SHUTTER,
	OPT_AA,
	OPT_SEED,
};

static const struct option long_opts[] = {
    {"output", required_argument, NULL, 'o'},
    {"truth", required_argument, NULL, 't'},
    {"labels", required_argument, NULL, OPT_LABELS},
    {"color", no_argument, NULL, OPT_COLOR},
    {"size", required_argument, NULL, OPT_SIZE},
    {"frames", required_argument, NULL, OPT_FRAMES},
    {"fps", required_argument, NULL, OPT_FPS},
    {"camera", required_argument, NULL, OPT_CAMERA},
    {"view", required_argument, NULL, OPT_VIEW},
    {"margin", required_argument, NULL, OPT_MARGIN},
    {"scale", required_argument, NULL, OPT_SCALE},
    {"focal", required_argument, NULL, OPT_FOCAL},
    {"eye", required_argument, NULL, OPT_EYE},
    {"look-at", required_argument, NULL, OPT_LOOK},
    {"texture", required_argument, NULL, OPT_TEXTURE},
    {"texture-period", required_argument, NULL, OPT_TEXTURE_PERIOD},
    {"background", required_argument, NULL, OPT_BACKGROUND},
    {"shape", required_argument, NULL, OPT_SHAPE},
    {"noise", required_argument, NULL, OPT_NOISE},
    {"exposure-drift", required_argument, NULL, OPT_DRIFT},
    {"blur", required_argument, NULL, OPT_BLUR},
    {"shutter", required_argument, NULL, OPT_SHUTTER},
    {"aa", required_argument, NULL, OPT_AA},
    {"seed", required_argument, NULL, OPT_SEED},
    {"quiet", no_argument, NULL, 'q'},
    {"help", no_argument, NULL, 'h'},
    {NULL, 0, NULL, 0},
};

/* Returns 0, or the exit status of a usage error (already reported). */
static int parse_args(int argc, char **argv, struct options *o)
{
	int c;
	long v;

	memset(o, 0, sizeof(*o));
	o->width = 640;
	o->height = 480;
	o->first = o->last = -1;
	o->proj = RND_ORTHO;
	o->margin = 0.08;
	o->blur = 1;
	o->aa = 1;
	o->shutter = 1.0;
	rnd_look_default(&o->look_cfg);
	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":o:t:qh", long_opts, NULL)) != -1) {
		const char *a = optarg;

		switch (c) {
		case 'o':
			o->out = a;
			break;
		case 't':
			o->truth = a;
			break;
		case 'q':
			o->quiet = true;
			break;
		case OPT_LABELS:
			o->labels = a;
			break;
		case OPT_COLOR:
			o->color = true;
			break;
		case OPT_SHAPE:
			o->shape = a;
			break;
		case OPT_SIZE:
			if (cli_parse_size(a, 2, 8192, &o->width, &o->height) < 0)
				return cli_usage_error(
				    "render", "--size: expected WxH (2..8192), got '%s'", a);
			break;
		case OPT_FRAMES:
			if (parse_range(a, &o->first, &o->last) < 0)
				return cli_usage_error(
				    "render", "--frames: expected A:B, A:, :B, got '%s'", a);
			break;
		case OPT_FPS:
			if (cli_parse_double("--fps", a, &o->fps) < 0 ||
			    !(o->fps > 0 && o->fps <= 1000))
				return cli_usage_error(
				    "render", "--fps: expected 0 < N <= 1000, got '%s'", a);
			break;
		case OPT_CAMERA:
			if (!strcmp(a, "ortho"))
				o->proj = RND_ORTHO;
			else if (!strcmp(a, "persp"))
				o->proj = RND_PERSP;
			else
				return cli_usage_error(
				    "render", "--camera: expected ortho or persp, got '%s'", a);
			break;
		case OPT_VIEW: {
			double ae[2] = {0, 0};
			int n = parse_vec(a, ae, 1, 2);

			if (n < 0 || fabs(ae[1]) > 90)
				return cli_usage_error(
				    "render",
				    "--view: expected AZ[,EL] in degrees, |EL| <= 90, got '%s'", a);
			o->az = ae[0];
			o->el = ae[1];
			break;
		}
		case OPT_MARGIN:
			if (cli_parse_double("--margin", a, &o->margin) < 0 ||
			    !(o->margin >= 0 && o->margin < 0.45))
				return cli_usage_error(
				    "render", "--margin: expected 0 <= F < 0.45, got '%s'", a);
			break;
		case OPT_SCALE:
			if (cli_parse_double("--scale", a, &o->scale) < 0 || !(o->scale > 0))
				return cli_usage_error(
				    "render", "--scale: expected a positive number, got '%s'", a);
			o->have_scale = true;
			break;
		case OPT_FOCAL:
			if (cli_parse_double("--focal", a, &o->focal) < 0 || !(o->focal > 0))
				return cli_usage_error(
				    "render", "--focal: expected a positive number, got '%s'", a);
			break;
		case OPT_EYE:
			if (parse_vec(a, o->eye, 3, 3) < 0)
				return cli_usage_error("render", "--eye: expected X,Y,Z, got '%s'",
						       a);
			o->have_eye = true;
			break;
		case OPT_LOOK:
			if (parse_vec(a, o->look, 3, 3) < 0)
				return cli_usage_error("render",
						       "--look-at: expected X,Y,Z, got '%s'", a);
			o->have_look = true;
			break;
		case OPT_TEXTURE:
			if (parse_texture(a, &o->look_cfg) < 0)
				return cli_usage_error(
				    "render",
				    "--texture: expected plain|noise|stripes|checks[:CONTRAST "
				    "0..1], got '%s'",
				    a);
			break;
		case OPT_BACKGROUND:
			if (parse_background(a, o) < 0)
				return cli_usage_error(
				    "render",
				    "--background: expected flat[:LEVEL], "
				    "texture[:LEVEL[:CONTRAST]] or y4m:FILE, got '%s'",
				    a);
			break;
		case OPT_TEXTURE_PERIOD:
			if (cli_parse_double("--texture-period", a, &o->texture_period) < 0 ||
			    !(o->texture_period > 0))
				return cli_usage_error(
				    "render",
				    "--texture-period: expected a positive length, got '%s'", a);
			break;
		case OPT_NOISE:
			if (cli_parse_double("--noise", a, &o->noise) < 0 ||
			    !(o->noise >= 0 && o->noise <= 100))
				return cli_usage_error(
				    "render", "--noise: expected 0..100 grey levels, got '%s'", a);
			break;
		case OPT_DRIFT:
			if (cli_parse_double("--exposure-drift", a, &o->drift) < 0 ||
			    !(o->drift >= 0 && o->drift < 1))
				return cli_usage_error(
				    "render", "--exposure-drift: expected 0 <= A < 1, got '%s'", a);
			break;
		case OPT_BLUR:
			if (cli_parse_long("--blur", a, 1, 64, &o->blur) < 0)
				return 2;
			break;
		case OPT_SHUTTER:
			if (cli_parse_double("--shutter", a, &o->shutter) < 0 ||
			    !(o->shutter >= 0 && o->shutter <= 1))
				return cli_usage_error(
				    "render", "--shutter: expected 0..1 frame times, got '%s'", a);
			break;
		case OPT_AA:
			if (cli_parse_long("--aa", a, 1, 8, &o->aa) < 0)
				return 2;
			break;
		case OPT_SEED:
			if (cli_parse_long("--seed", a, 0, 0x7fffffffL, &v) < 0)
				return 2;
			o->look_cfg.seed = (uint64_t)v;
			break;
		case ':':
			return cli_usage_error("render", "%s needs a value", argv[optind - 1]);
		default:
			return cli_usage_error("render",
					       "unknown option '%s' (mocap render --help)",
					       argv[optind - 1]);
		}
	}
	if (optind != argc - 1)
		return cli_usage_error("render",
				       optind >= argc ? "no MOTION.bvh given (mocap render --help)"
						      : "one MOTION.bvh expected, got '%s' too",
				       argv[argc - 1]);
	o->bvh = argv[optind];
	if (!o->out)
		return cli_usage_error("render", "no output given (-o F.y4m)");
	if (o->have_eye != o->have_look)
		return cli_usage_error("render", "--eye and --look-at go together");
	if (o->have_eye && o->proj == RND_ORTHO && !o->have_scale)
		return cli_usage_error("render",
				       "an orthographic camera placed with --eye needs --scale");
	if (o->first >= 0 && o->last >= 0 && o->last <= o->first)
		return cli_usage_error("render", "--frames %ld:%ld is empty", o->first, o->last);
	return 0;
}

/* The background clip: every frame's planes, looped if shorter than the render. */
struct background {
	uint8_t *data;
	const uint8_t **frames;
	long n;
	unsigned width, height;
	bool chroma420; /* planes hold 4:2:0 chroma after the luma */
};

static int collect_frame(void *ctx, const struct cap_y4m_header *hdr, const uint8_t *planes,
			 int64_t ts_ns, bool has_ts)
{
	struct background *bg = ctx;

	(void)ts_ns;
	(void)has_ts;
	bg->frames = xreallocarray(bg->frames, (size_t)bg->n + 1, sizeof(*bg->frames));
	bg->frames[bg->n++] = planes;
	bg->width = hdr->width;
	bg->height = hdr->height;
	bg->chroma420 = hdr->chroma == CAP_Y4M_420;
	return 0;
}

static int load_background(const char *path, unsigned w, unsigned h, struct background *bg)
{
	size_t len;
	char err[200] = "";
	long n;
	int rc = file_read_all(path, &bg->data, &len);

	if (rc < 0)
		return rc;
	n = cap_y4m_scan(bg->data, len, collect_frame, bg, err, sizeof(err));
	if (n < 0) {
		fprintf(stderr, "mocap render: %s: %s\n", path, err);
		return -EINVAL;
	}
	if (n == 0) {
		fprintf(stderr, "mocap render: %s: no complete frame%s%s\n", path,
			err[0] ? ": " : "", err);
		return -EINVAL;
	}
	if (bg->width != w || bg->height != h) {
		fprintf(stderr,
			"mocap render: %s: background is %ux%u, the render %ux%u (use --size)\n",
			path, bg->width, bg->height, w, h);
		return -EINVAL;
	}
	return 0;
}

/* Frame rate as a rational: whole when the frame time is one to 1e-3 relative
 * (BVH rounds 1/120 to .0083333), else in thousandths. */
static void fps_rational(double frame_time, unsigned *num, unsigned *den)
{
	double fps = 1.0 / frame_time, r = round(fps);

	if (r >= 1 && fabs(fps - r) < 1e-3 * fps) {
		*num = (unsigned)r;
		*den = 1;
	} else {
		*num = (unsigned)lrint(fps * 1000.0);
		*den = 1000;
	}
}

static const char *base_name(const char *path)
{
	const char *slash = strrchr(path, '/');

	return slash ? slash + 1 : path;
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static char *settings_json(const struct options *o, const struct rnd_look *lk, size_t first,
			   size_t last)
{
	char *s = xmalloc(1024);
	static const char *const bg_names[] = {"flat", "texture", "y4m"};

	snprintf(
	    s, 1024,
	    "{\"texture\":\"%s\",\"contrast\":%g,\"texture_period\":%.9g,\"background\":\"%s\","
	    "\"background_level\":%g,"
	    "\"background_contrast\":%g,\"background_file\":%s%s%s,\"noise\":%g,"
	    "\"exposure_drift\":%g,\"blur\":%ld,\"shutter\":%g,\"aa\":%ld,\"seed\":%llu,"
	    "\"frames\":[%zu,%zu],\"view\":[%g,%g],\"ambient\":%g,\"light_camera\":[%g,%g,%g]}",
	    rnd_texture_name(lk->texture), lk->contrast, lk->texture_period,
	    bg_names[lk->background], lk->bg_level, lk->bg_contrast, o->background_path ? "\"" : "",
	    o->background_path ? base_name(o->background_path) : "null",
	    o->background_path ? "\"" : "", o->noise, o->drift, o->blur, o->shutter, o->aa,
	    (unsigned long long)lk->seed, first, last, o->az, o->el, lk->ambient, lk->light[0],
	    lk->light[1], lk->light[2]);
	return s;
}

struct outputs {
	struct cap_y4m_writer *video, *labels;
	struct atomic_file truth;
	bool truth_open;
};

static void abort_outputs(struct outputs *out)
{
	cap_y4m_writer_abort(out->video);
	cap_y4m_writer_abort(out->labels);
	out->video = out->labels = NULL;
	if (out->truth_open)
		atomic_file_abort(&out->truth);
	out->truth_open = false;
}

/* The default texture period: 4% of stature, but at least 7 px where the body is
 * (orthographic: the scale; perspective: at the motion's centre), so the finer octave
 * (2.8 px at the shortest) stays above the pixel grid's 2 px limit. */
static double texture_period(const struct rnd_body *body, const struct rnd_camera *cam,
			     const double lo[3], const double hi[3])
{
	double px_per_unit = cam->scale_px;

	if (cam->proj == RND_PERSP) {
		double c[3], uv[2], depth;

		for (int i = 0; i < 3; i++)
			c[i] = 0.5 * (lo[i] + hi[i]);
		px_per_unit =
		    rnd_project(cam, c, uv, &depth) && depth > 0 ? cam->focal_px / depth : 0;
	}
	return px_per_unit > 0 ? fmax(0.04 * body->stature, 7.0 / px_per_unit)
			       : 0.04 * body->stature;
}

static int render(const struct options *o, const struct mo_motion *m, size_t first, size_t last)
{
	struct rnd_body *body = NULL;
	struct rnd_renderer *rr = NULL;
	struct rnd_camera cam = {.proj = o->proj, .width = o->width, .height = o->height};
	struct background bg = {0};
	struct outputs out = {0};
	size_t n_frames = last - first, np = (size_t)o->width * o->height;
	size_t cnp = (size_t)((o->width + 1) / 2) * ((o->height + 1) / 2);
	int n_samples = (int)(o->blur * o->aa * o->aa), rc = 1, err;
	struct mo_xform *worlds = NULL, *scratch = NULL, *centre = NULL;
	struct rnd_sample *samples = NULL;
	uint8_t *luma = NULL, *labels = NULL, *cb = NULL, *cr = NULL;
	char *settings = NULL;
	unsigned fps_num, fps_den;
	bool tty = !o->quiet && isatty(2);
	double t0 = now_s(), last_report = 0, lo[3], hi[3];
	struct rnd_look look;

	if (rnd_body_create(m, first, o->shape, &body) < 0)
		goto done;
	cam.focal_px = o->focal > 0 ? o->focal : 0.9 * o->width;
	cam.scale_px = o->scale;
	if (o->have_eye) {
		static const double up[3] = {0, 1, 0};

		if (rnd_camera_look_at(&cam, o->eye, o->look, up) < 0) {
			fprintf(stderr, "mocap render: --eye and --look-at must differ, and not "
					"look straight up or down\n");
			goto done;
		}
		cam.cx = 0.5 * (o->width - 1.0);
		cam.cy = 0.5 * (o->height - 1.0);
	}
	rnd_body_bounds(body, m, first, last, 1, lo, hi);
	if (!o->have_eye) {
		double keep_scale = cam.scale_px;

		rnd_camera_frame_box(&cam, o->az, o->el, lo, hi, o->margin);
		if (o->have_scale)
			cam.scale_px = keep_scale;
	}
	look = o->look_cfg;
	look.texture_period =
	    o->texture_period > 0 ? o->texture_period : texture_period(body, &cam, lo, hi);
	if (o->background_path && load_background(o->background_path, o->width, o->height, &bg) < 0)
		goto done;
	if (rnd_renderer_create(body, &look, o->width, o->height, &rr) < 0) {
		fprintf(stderr, "mocap render: cannot render at %ux%u\n", o->width, o->height);
		goto done;
	}
	worlds = xcalloc((size_t)n_samples * (size_t)m->n_joints, sizeof(*worlds));
	scratch = xcalloc((size_t)m->n_joints, sizeof(*scratch));
	centre = xcalloc((size_t)m->n_joints, sizeof(*centre));
	samples = xcalloc((size_t)n_samples, sizeof(*samples));
	luma = xmalloc(np);
	labels = xmalloc(np);
	cb = xmalloc(cnp);
	cr = xmalloc(cnp);
	fps_rational(m->frame_time, &fps_num, &fps_den);

	{
		struct cap_y4m_writer_config wc = {
		    .width = o->width,
		    .height = o->height,
		    .fps_num = fps_num,
		    .fps_den = fps_den,
		    .color = o->color,
		    .timestamps = true,
		};

		if (cap_y4m_writer_open(o->out, &wc, &out.video) < 0)
			goto done;
		if (o->labels) {
			wc.color = false;
			if (cap_y4m_writer_open(o->labels, &wc, &out.labels) < 0)
				goto done;
		}
	}
	if (o->truth) {
		/* Base names: the truth sits beside the video, and the same render made in
		 * another checkout gives the same bytes. */
		struct rnd_truth_info info = {
		    .source = base_name(o->bvh),
		    .video = base_name(o->out),
		    .labels = o->labels ? base_name(o->labels) : NULL,
		    .fps_num = fps_num,
		    .fps_den = fps_den,
		    .frame_time = m->frame_time,
		    .n_frames = n_frames,
		    .color = o->color,
		};

		if (atomic_file_open(&out.truth, o->truth) < 0)
			goto done;
		out.truth_open = true;
		settings = settings_json(o, &look, first, last);
		info.settings_json = settings;
		rnd_truth_begin(out.truth.fp, &info, m, body, &cam);
	}

	for (size_t i = 0; i < n_frames; i++) {
		size_t f = first + i;
		double t = (double)f * m->frame_time;
		struct rnd_exposure ex = {
		    .gain = rnd_exposure_gain(o->look_cfg.seed, o->drift, t),
		    .noise_sigma = o->noise,
		    .frame_key = f,
		    .background = bg.n ? bg.frames[i % (size_t)bg.n] : NULL,
		};
		struct frame fr = {
		    .luma = luma,
		    .width = o->width,
		    .height = o->height,
		    .stride = o->width,
		    .timestamp_ns = (int64_t)llround(t * 1e9),
		    .sequence = i,
		};

		/* Sample k: time stratum k / aa^2, sub-pixel cell k % aa^2, both centred on
		 * the frame so the truth (the frame's own pose) is the samples' mean. */
		for (int k = 0; k < n_samples; k++) {
			int tk = k / (int)(o->aa * o->aa), pk = k % (int)(o->aa * o->aa);
			double dt = o->blur > 1 ? ((tk + 0.5) / o->blur - 0.5) * o->shutter : 0;
			struct mo_xform *w = worlds + (size_t)k * (size_t)m->n_joints;

			rnd_pose_at(m, (double)f + dt, w, scratch);
			samples[k].world = w;
			samples[k].du = ((pk % o->aa) + 0.5) / o->aa - 0.5;
			samples[k].dv = ((pk / o->aa) + 0.5) / o->aa - 0.5;
		}
		rnd_render_image(rr, &cam, samples, n_samples, &ex, luma);
		mo_fk(m, mo_frame(m, f), centre);
		if (o->labels || o->color)
			rnd_render_labels(rr, &cam, centre, labels, NULL);
		if (o->color) {
			/* A 4:2:0 background keeps its colour where no segment is. */
			const uint8_t *bcb =
			    ex.background && bg.chroma420 ? ex.background + np : NULL;

			rnd_render_chroma(rr, labels, bcb, bcb ? bcb + cnp : NULL, cb, cr);
			fr.cb = cb;
			fr.cr = cr;
			fr.chroma_stride = (o->width + 1) / 2;
		}
		err = cap_y4m_writer_write(out.video, &fr);
		if (err >= 0 && out.labels) {
			struct frame lf = fr;

			lf.luma = labels;
			lf.cb = lf.cr = NULL;
			lf.chroma_stride = 0;
			err = cap_y4m_writer_write(out.labels, &lf);
		}
		if (err < 0)
			goto done;
		if (o->truth)
			rnd_truth_frame(out.truth.fp, m, body, &cam, centre, i, f, t, i == 0);
		if (tty && (now_s() - last_report > 0.25 || i + 1 == n_frames)) {
			last_report = now_s();
			fprintf(stderr, "\rmocap render: frame %zu/%zu (%.1f frames/s)", i + 1,
				n_frames, (i + 1) / fmax(1e-9, last_report - t0));
		}
	}
	if (tty)
		fputc('\n', stderr);
	if (o->truth) {
		rnd_truth_end(out.truth.fp);
		if (ferror(out.truth.fp)) {
			fprintf(stderr, "mocap render: %s: write error\n", o->truth);
			goto done;
		}
		out.truth_open = false;
		if (atomic_file_commit(&out.truth) < 0)
			goto done;
	}
	if (out.labels) {
		err = cap_y4m_writer_close(out.labels);
		out.labels = NULL;
		if (err < 0)
			goto done;
	}
	err = cap_y4m_writer_close(out.video);
	out.video = NULL;
	if (err < 0)
		goto done;
	rc = 0;
done:
	abort_outputs(&out);
	free(settings);
	free(luma);
	free(labels);
	free(cb);
	free(cr);
	free(samples);
	free(worlds);
	free(scratch);
	free(centre);
	free(bg.frames);
	free(bg.data);
	rnd_renderer_destroy(rr);
	rnd_body_destroy(body);
	return rc;
}

int cmd_render(int argc, char **argv)
{
	struct options o;
	struct mo_motion *m = NULL, *resampled = NULL;
	const struct mo_motion *use;
	size_t first, last;
	int rc;

	if (cli_wants_help(argc, argv)) {
		fputs(usage_text, stdout);
		return 0;
	}
	rc = parse_args(argc, argv, &o);
	if (rc)
		return rc;
	if (mo_bvh_read(o.bvh, NULL, &m) < 0)
		return 1;
	use = m;
	if (m->n_frames == 0 || !(m->frame_time > 0)) {
		fprintf(stderr, "mocap render: %s: no frames to render\n", o.bvh);
		mo_motion_destroy(m);
		return 1;
	}
	if (o.fps > 0) {
		resampled = mo_motion_resample(m, 1.0 / o.fps);
		use = resampled;
	}
	first = o.first >= 0 ? (size_t)o.first : 0;
	last = o.last >= 0 ? (size_t)o.last : use->n_frames;
	if (last > use->n_frames)
		last = use->n_frames;
	if (first >= last) {
		fprintf(stderr,
			"mocap render: %s: --frames selects nothing (the motion has %zu frames)\n",
			o.bvh, use->n_frames);
		rc = 1;
	} else {
		rc = render(&o, use, first, last);
	}
	mo_motion_destroy(resampled);
	mo_motion_destroy(m);
	return rc;
}
