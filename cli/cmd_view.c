/* SPDX-License-Identifier: MIT */
/* mocap view: BVH takes as lit 3D figures in a window, or rendered without one into a PNG
 * snapshot or a Y4M movie (the same pixels the window shows at that size). */
#include "cli/cli.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"
#include "common/frame.h"
#include "common/xalloc.h"
#include "display/display.h"
#include "motion/motion.h"

#define MAX_FIGURES 8

static const char usage_text[] =
	"usage: mocap view F.bvh [G.bvh ...] [options]\n"
	"\n"
	"Shows each take as a lit figure on a floor, side by side in distinct colours (the\n"
	"first blue like a sketch, the second purple like its enhanced take), with playback\n"
	"and an orbiting camera. With --snapshot or --movie no window opens (headless\n"
	"kiosks, tests): EGL surfaceless rendering, or a hidden window when only X works.\n"
	"\n"
	"  --snapshot OUT.png  render one frame (--frame N of the first take, default 0)\n"
	"  --movie OUT.y4m     render the whole take (the longest file) as 4:2:0 video\n"
	"  --fps N             movie frame rate (default: the first take's, at most 30);\n"
	"                      in the window, play the first take at N frames per second\n"
	"  --size WxH          window or image size (default 1280x720)\n"
	"  --overlay           figures on top of each other instead of side by side\n"
	"  --names A,B,...     figure names (default: the file names)\n"
	"  --fullscreen        open the window full screen\n"
	"  --samples N         multisampling, 1 off (default 4; off for a window on a\n"
	"                      software renderer, where it costs ~3x the frame time)\n"
	"\n"
	"Window keys: Space play/pause, Left/Right step (Shift: 10), Up/Down speed, L loop,\n"
	"O overlay, R reset camera, F full screen, H help, Q quit; drag to orbit, scroll to\n"
	"zoom, click the timeline to seek.\n"
	"Outputs are written to a temporary file and renamed: a failure never leaves a\n"
	"half-written or truncated OUT.\n";

struct view_args {
	const char *files[MAX_FIGURES];
	int n_files;
	const char *snapshot, *movie, *names;
	long frame;
	bool have_frame, overlay, fullscreen;
	long samples;
	double fps;
	unsigned width, height;
};

static int parse_args(int argc, char **argv, struct view_args *a)
{
	enum { OPT_SNAP = 256, OPT_FRAME, OPT_MOVIE, OPT_FPS, OPT_SIZE, OPT_OVERLAY, OPT_NAMES,
	       OPT_FULL, OPT_SAMPLES };
	static const struct option opts[] = {
		{ "snapshot", required_argument, NULL, OPT_SNAP },
		{ "frame", required_argument, NULL, OPT_FRAME },
		{ "movie", required_argument, NULL, OPT_MOVIE },
		{ "fps", required_argument, NULL, OPT_FPS },
		{ "size", required_argument, NULL, OPT_SIZE },
		{ "overlay", no_argument, NULL, OPT_OVERLAY },
		{ "names", required_argument, NULL, OPT_NAMES },
		{ "fullscreen", no_argument, NULL, OPT_FULL },
		{ "samples", required_argument, NULL, OPT_SAMPLES },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	a->width = 1280, a->height = 720;
	opterr = 0;
	optind = 1;
	while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		switch (c) {
		case OPT_SNAP: a->snapshot = optarg; break;
		case OPT_MOVIE: a->movie = optarg; break;
		case OPT_NAMES: a->names = optarg; break;
		case OPT_OVERLAY: a->overlay = true; break;
		case OPT_FULL: a->fullscreen = true; break;
		case OPT_SAMPLES:
			if (cli_parse_long("--samples", optarg, 1, 16, &a->samples) < 0)
				return 2;
			break;
		case OPT_FRAME:
			if (cli_parse_long("--frame", optarg, 0, 100000000, &a->frame) < 0)
				return 2;
			a->have_frame = true;
			break;
		case OPT_FPS:
			if (cli_parse_double("--fps", optarg, &a->fps) < 0)
				return 2;
			if (a->fps <= 0 || a->fps > 1000)
				return cli_usage_error("view", "--fps: expected 0 < N <= 1000, got '%s'",
						       optarg);
			break;
		case OPT_SIZE:
			if (cli_parse_size(optarg, 16, 8192, &a->width, &a->height) < 0)
				return cli_usage_error("view", "--size: expected WxH (16..8192), got '%s'",
						       optarg);
			break;
		case 'h':
			fputs(usage_text, stdout);
			return -1;
		default:
			return cli_usage_error("view", "unknown or incomplete option '%s' (mocap view --help)",
					       argv[optind - 1]);
		}
	}
	for (; optind < argc; optind++) {
		if (a->n_files == MAX_FIGURES)
			return cli_usage_error("view", "at most %d files", MAX_FIGURES);
		a->files[a->n_files++] = argv[optind];
	}
	if (!a->n_files)
		return cli_usage_error("view", "no BVH file given (mocap view --help)");
	if (a->have_frame && !a->snapshot)
		return cli_usage_error("view", "--frame needs --snapshot");
	return 0;
}

/* Name of figure i: from --names, else the file name without directory and ".bvh". */
static void figure_name(const struct view_args *a, int i, char *out, size_t n)
{
	if (a->names) {
		const char *p = a->names;
		for (int k = 0; k < i && p; k++) {
			p = strchr(p, ',');
			p = p ? p + 1 : NULL;
		}
		if (p && *p && *p != ',') {
			size_t len = strcspn(p, ",");
			snprintf(out, n, "%.*s", (int)len, p);
			return;
		}
	}
	const char *base = strrchr(a->files[i], '/');
	base = base ? base + 1 : a->files[i];
	size_t len = strlen(base);
	if (len > 4 && !strcasecmp(base + len - 4, ".bvh"))
		len -= 4;
	snprintf(out, n, "%.*s", (int)len, base);
}

/* Limited-range BT.601, what Y4M players assume for C420 without a colour range tag. */
static void rgb_to_yuv420(const uint8_t *rgb, unsigned w, unsigned h, uint8_t *y, uint8_t *cb,
			  uint8_t *cr)
{
	for (unsigned i = 0; i < w * h; i++) {
		const uint8_t *p = rgb + 3 * (size_t)i;
		y[i] = (uint8_t)lround(16 + (65.481 * p[0] + 128.553 * p[1] + 24.966 * p[2]) / 255);
	}
	unsigned cw = (w + 1) / 2, ch = (h + 1) / 2;
	for (unsigned j = 0; j < ch; j++)
		for (unsigned i = 0; i < cw; i++) {
			double r = 0, g = 0, b = 0;
			int n = 0;
			for (unsigned dy = 0; dy < 2; dy++)
				for (unsigned dx = 0; dx < 2; dx++) {
					unsigned x = 2 * i + dx, yy = 2 * j + dy;
					if (x >= w || yy >= h)
						continue;
					const uint8_t *p = rgb + 3 * ((size_t)yy * w + x);
					r += p[0], g += p[1], b += p[2], n++;
				}
			r /= n, g /= n, b /= n;
			cb[j * cw + i] = (uint8_t)lround(128 + (-37.797 * r - 74.203 * g + 112.0 * b) / 255);
			cr[j * cw + i] = (uint8_t)lround(128 + (112.0 * r - 93.786 * g - 18.214 * b) / 255);
		}
}

static int write_movie(struct disp_view *v, const char *path, double fps, unsigned w, unsigned h)
{
	struct cap_y4m_writer_config wc = { .width = w, .height = h, .color = true };
	struct cap_y4m_writer *wr = NULL;
	/* Rounded, so that a take whose frame time is 1/120 written as .0083333 keeps its end. */
	size_t n = (size_t)floor(disp_duration(v) * fps + 0.5) + 1;
	size_t cw = (w + 1) / 2, ch = (h + 1) / 2;
	uint8_t *rgb = xmalloc((size_t)w * h * 3);
	uint8_t *y = xmalloc((size_t)w * h), *cb = xmalloc(cw * ch), *cr = xmalloc(cw * ch);
	int err;

	/* The frame rate as a rational the players read exactly: N/1 or N*1000/1000. */
	if (fabs(fps - round(fps)) < 1e-9)
		wc.fps_num = (unsigned)lround(fps), wc.fps_den = 1;
	else
		wc.fps_num = (unsigned)lround(fps * 1000), wc.fps_den = 1000;
	err = cap_y4m_writer_open(path, &wc, &wr);
	for (size_t k = 0; err == 0 && k < n; k++) {
		disp_seek(v, (double)k / fps);
		err = disp_render_rgb(v, rgb);
		if (err < 0)
			break;
		rgb_to_yuv420(rgb, w, h, y, cb, cr);
		struct frame f = { .luma = y, .cb = cb, .cr = cr, .width = w, .height = h,
				   .stride = w, .chroma_stride = cw,
				   .timestamp_ns = (int64_t)llround((double)k / fps * 1e9),
				   .sequence = k };
		err = cap_y4m_writer_write(wr, &f);
	}
	if (err == 0) {
		err = cap_y4m_writer_close(wr);
		if (err == 0)
			fprintf(stderr, "mocap view: wrote %s: %zu frames %ux%u at %g fps\n", path, n, w,
				h, fps);
	} else {
		cap_y4m_writer_abort(wr);
	}
	free(rgb);
	free(y);
	free(cb);
	free(cr);
	return err;
}

static int render_offscreen(struct disp_view *v, const struct view_args *a,
			    struct mo_motion *const *m)
{
	int err = 0;

	if (a->snapshot) {
		long n = (long)m[0]->n_frames;
		if (a->frame >= n) {
			fprintf(stderr, "mocap view: %s: --frame %ld out of range (%ld frames)\n",
				a->files[0], a->frame, n);
			return -ERANGE;
		}
		uint8_t *rgb = xmalloc((size_t)a->width * a->height * 3);
		disp_seek(v, (double)a->frame * m[0]->frame_time);
		err = disp_render_rgb(v, rgb);
		if (err == 0)
			err = disp_write_png(a->snapshot, rgb, a->width, a->height);
		free(rgb);
		if (err < 0)
			return err;
	}
	if (a->movie) {
		double fps = a->fps;
		if (fps <= 0) {
			fps = m[0]->frame_time > 0 ? round(1.0 / m[0]->frame_time) : 30;
			if (fps > 30)
				fps = 30;
		}
		err = write_movie(v, a->movie, fps, a->width, a->height);
	}
	return err;
}

int cmd_view(int argc, char **argv)
{
	struct view_args a = { 0 };
	struct mo_motion *m[MAX_FIGURES] = { 0 };
	struct disp_view *v = NULL;
	int rc = parse_args(argc, argv, &a), err = 0;

	if (rc)
		return rc < 0 ? 0 : rc;
	/* Every file parses before any window opens: a bad one is reported and nothing shown. */
	for (int i = 0; i < a.n_files; i++)
		if (mo_bvh_read(a.files[i], NULL, &m[i]) < 0) {
			rc = 1;
			goto out;
		}
	bool offscreen = a.snapshot || a.movie;
	struct disp_config cfg = { .mode = offscreen ? DISP_OFFSCREEN : DISP_WINDOW,
				   .width = a.width, .height = a.height, .fullscreen = a.fullscreen,
				   .title = "mocap view", .samples = (int)a.samples };
	err = disp_open(&cfg, &v);
	if (err < 0) {   /* disp_open said why in one line */
		rc = 1;
		goto out;
	}
	for (int i = 0; i < a.n_files; i++) {
		char name[128];
		figure_name(&a, i, name, sizeof(name));
		disp_add_figure(v, m[i], name, NULL);
	}
	disp_set_layout(v, a.overlay ? DISP_OVERLAID : DISP_SIDE_BY_SIDE);
	if (!offscreen && a.fps > 0)
		disp_set_speed(v, a.fps * m[0]->frame_time);
	if (offscreen)
		err = render_offscreen(v, &a, m);
	else
		err = disp_run(v);
	rc = err < 0 ? 1 : 0;
out:
	disp_close(v);
	for (int i = 0; i < a.n_files; i++)
		mo_motion_destroy(m[i]);
	return rc;
}
