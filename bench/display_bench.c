/* SPDX-License-Identifier: MIT */
/* display_bench: offscreen frame time of the preview: two 31-joint CMU figures at
 * 1280x720 (with and without multisampling, with and without the read-back a snapshot
 * needs), and the live view with a 640x480 camera frame, pose and overlay. On a machine
 * without a GPU this measures Mesa's llvmpipe software renderer. */
#include "display/display.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>

static double clock_s(clockid_t id)
{
	struct timespec ts;

	clock_gettime(id, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Wall time, and CPU time of the whole process (llvmpipe's worker threads included):
 * the second does not grow when other jobs share the machine, the first does. */
static double now_s(void) { return clock_s(CLOCK_MONOTONIC); }
static double cpu_s(void) { return clock_s(CLOCK_PROCESS_CPUTIME_ID); }
static double g_cpu_ms;   /* CPU ms per frame of the last run() */

static struct mo_motion *load(const char *name)
{
	char path[4096];
	const char *root = getenv("MOCAP_DATA");
	struct mo_motion *m = NULL;

	snprintf(path, sizeof(path), "%s/bvh/%s", root ? root : "../shared/data", name);
	if (mo_bvh_read(path, NULL, &m) < 0)
		exit(1);
	return m;
}

/* Renders n frames stepping through the take; returns ms per frame. */
static double run(struct disp_view *v, const struct mo_motion *m, int n, uint8_t *rgb)
{
	double t0 = now_s(), c0 = cpu_s();

	for (int i = 0; i < n; i++) {
		disp_seek(v, (double)(i * 7 % (int)m->n_frames) * m->frame_time);
		if (disp_render_rgb(v, rgb) < 0)
			exit(1);
	}
	g_cpu_ms = (cpu_s() - c0) * 1e3 / n;
	return (now_s() - t0) * 1e3 / n;
}

static void bench_figures(const struct mo_motion *a, const struct mo_motion *b, int samples,
			  int n)
{
	struct disp_config cfg = { .mode = DISP_OFFSCREEN, .width = 1280, .height = 720,
				   .samples = samples };
	struct disp_view *v = NULL;
	uint8_t *rgb = malloc(1280 * 720 * 3);

	if (disp_open(&cfg, &v) < 0)
		exit(1);
	if (samples > 1)
		printf("GL: %s, %s\n", (const char *)glGetString(GL_RENDERER),
		       (const char *)glGetString(GL_VERSION));
	disp_add_figure(v, a, "sketch", NULL);
	disp_add_figure(v, b, "enhanced", NULL);
	run(v, a, 3, rgb);   /* warm-up: shader compilation, first atlases */
	int joints = 0;
	for (int j = 0; j < a->n_joints; j++)
		joints += !a->joints[j].end_site;
	for (int readback = 1; readback >= 0; readback--) {
		double ms = run(v, a, n, readback ? rgb : NULL);
		printf("two %d-joint figures 1280x720, %s, %s: %.1f ms/frame wall (%.1f fps), "
		       "%.1f ms CPU\n", joints, samples > 1 ? "4x MSAA" : "no MSAA",
		       readback ? "render + read-back" : "render only (window)", ms, 1e3 / ms,
		       g_cpu_ms);
	}
	disp_close(v);
	free(rgb);
}

static void bench_live(const struct mo_motion *m, int n, int samples)
{
	struct disp_live_config lc = { .max_width = 640, .max_height = 480 };
	struct disp_live *l = NULL;
	struct disp_view *v = NULL;
	uint8_t *rgb = malloc(1280 * 720 * 3), *luma = malloc(640 * 480), *cb = malloc(320 * 240),
		*cr = malloc(320 * 240);
	struct disp_overlay *ov = calloc(1, sizeof(*ov));

	disp_live_create(&lc, &l);
	struct disp_config cfg = { .mode = DISP_OFFSCREEN, .width = 1280, .height = 720, .live = l,
				   .samples = samples };
	if (disp_open(&cfg, &v) < 0)
		exit(1);
	for (int i = 0; i < 640 * 480; i++)
		luma[i] = (uint8_t)(i * 7);
	memset(cb, 100, 320 * 240);
	memset(cr, 150, 320 * 240);
	ov->n_segments = 15;
	ov->n_points = 16;
	for (int i = 0; i < 16; i++) {
		ov->points[i] = (struct disp_point){ { 40.0f * (float)i, 240 }, 5, (float)i / 15 };
		if (i < 15)
			ov->segments[i] = (struct disp_segment){ { 40.0f * (float)i, 240 },
								  { 40.0f * (float)i + 40, 250 }, 3, 0.5f };
	}
	struct disp_status st = { .state = DISP_RECORDING, .quality = 0.8 };
	disp_live_set_status(l, &st);
	double t0 = 0, c0 = 0;
	for (int i = -3; i < n; i++) {
		if (i == 0)
			t0 = now_s(), c0 = cpu_s();
		/* A new camera frame and pose every view frame: the upload is part of the cost. */
		struct frame f = { .luma = luma, .cb = cb, .cr = cr, .width = 640, .height = 480,
				   .stride = 640, .chroma_stride = 320,
				   .timestamp_ns = (int64_t)i * 33333333, .sequence = (uint64_t)(i + 3) };
		disp_live_put_frame(l, &f);
		disp_live_put_pose(l, m, mo_frame(m, (size_t)(i + 3) % m->n_frames), ov, f.timestamp_ns);
		if (disp_render_rgb(v, rgb) < 0)
			exit(1);
	}
	double ms = (now_s() - t0) * 1e3 / n, cms = (cpu_s() - c0) * 1e3 / n;
	printf("live view 1280x720 with a 640x480 4:2:0 frame, pose, 31 overlay shapes, %s: "
	       "%.1f ms/frame wall (%.1f fps), %.1f ms CPU\n", samples > 1 ? "4x MSAA" : "no MSAA",
	       ms, 1e3 / ms, cms);
	disp_close(v);
	disp_live_destroy(l);
	free(rgb), free(luma), free(cb), free(cr), free(ov);
}

int main(int argc, char **argv)
{
	int n = argc > 1 ? atoi(argv[1]) : 60;
	struct mo_motion *a = load("cmu_05_02_dance-expressive-arms-pirouette.bvh");
	struct mo_motion *b = load("cmu_07_01_walk.bvh");

	printf("display_bench: %d frames each\n", n);
	bench_figures(a, b, 4, n);
	bench_figures(a, b, 1, n);
	bench_live(b, n, 4);
	bench_live(b, n, 1);
	mo_motion_destroy(a);
	mo_motion_destroy(b);
	return 0;
}
