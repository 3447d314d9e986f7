/* SPDX-License-Identifier: MIT */
/* display: the live hand-over. A producer thread publishes frames and poses while the
 * view side reads them: frames arrive whole (never half of one and half of the next), in
 * order, the producer never waits for a reader that holds its frame, fps and dropped
 * counts come from the frames, key events queue in order. Then a live view is rendered
 * offscreen: the camera picture on the left, overlay in quality colours, pose in 3D. */
#include "display/display.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "tests/check.h"

#define FW 320
#define FH 240
#define N_FRAMES 400

struct producer {
	struct disp_live *live;
	const struct mo_motion *skeleton;
	atomic_int done;
};

static void fill(uint8_t *luma, uint64_t seq)
{
	/* Every byte carries the sequence number: a torn frame mixes two values. */
	memset(luma, (int)(seq & 0xff), FW * FH);
}

static void *produce(void *arg)
{
	struct producer *p = arg;
	uint8_t *luma = malloc(FW * FH);
	struct disp_overlay *ov = calloc(1, sizeof(*ov));

	for (uint64_t i = 1; i <= N_FRAMES; i++) {
		fill(luma, i);
		struct frame f = { .luma = luma, .width = FW, .height = FH, .stride = FW,
				   .timestamp_ns = (int64_t)(i * 1000000000ull / 30), .sequence = i,
				   .dropped = i % 50 == 0 ? 2 : 0 };
		CHECK(disp_live_put_frame(p->live, &f) == 0);
		ov->n_points = 1;
		ov->points[0].p[0] = (float)i;
		const double *values = mo_frame(p->skeleton, i % p->skeleton->n_frames);
		CHECK(disp_live_put_pose(p->live, p->skeleton, values, ov, f.timestamp_ns) == 0);
	}
	free(luma);
	free(ov);
	atomic_store(&p->done, 1);
	return NULL;
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static void check_handover(const struct mo_motion *walk)
{
	struct disp_live_config lc = { .max_width = 640, .max_height = 480 };
	struct disp_live *l = NULL;
	const struct disp_live_frame *lf;
	const struct disp_live_pose *lp;
	struct disp_status st;

	CHECK(disp_live_create(&lc, &l) == 0);
	disp_live_latest(l, &lf, &lp, &st);
	CHECK(lf == NULL && lp == NULL && st.state == DISP_IDLE);

	/* The reader takes one frame and then holds it: the producer must still finish. */
	struct producer p = { .live = l, .skeleton = walk };
	pthread_t th;
	CHECK(pthread_create(&th, NULL, produce, &p) == 0);
	double t0 = now_s();
	uint64_t last = 0, seen = 0;
	while (!atomic_load(&p.done) && now_s() - t0 < 20) {
		disp_live_latest(l, &lf, &lp, NULL);
		if (lf) {
			CHECK(lf->frame.width == FW && lf->frame.height == FH);
			CHECK(lf->serial >= last);
			/* Whole and self-consistent: every byte is the frame's own number. */
			uint8_t want = (uint8_t)(lf->frame.sequence & 0xff);
			for (size_t i = 0; i < FW * FH; i += 97)
				CHECK(lf->frame.luma[i] == want);
			CHECK(lf->frame.luma[FW * FH - 1] == want);
			if (lf->serial != last)
				seen++;
			last = lf->serial;
		}
		if (lp) {
			CHECK(lp->overlay.n_points == 1);
			CHECK(lp->skeleton->n_joints == walk->n_joints);
		}
		if (seen == 3) {
			/* Hold frame 3 (or so) for the rest of the run without looking again. */
			const struct disp_live_frame *held = lf;
			uint64_t hs = held->frame.sequence;
			while (!atomic_load(&p.done) && now_s() - t0 < 20)
				CHECK(held->frame.luma[FW * FH / 2] == (uint8_t)(hs & 0xff));
		}
	}
	CHECK(atomic_load(&p.done));   /* the producer did not wait for the reader */
	pthread_join(th, NULL);
	disp_live_latest(l, &lf, &lp, NULL);
	CHECK(lf && lf->frame.sequence == N_FRAMES);   /* the newest is what the view gets */
	CHECK(lp && lp->overlay.points[0].p[0] == (float)N_FRAMES);

	struct disp_live_stats s;
	disp_live_get_stats(l, &s);
	CHECK(s.frames_in == N_FRAMES && s.poses_in == N_FRAMES);
	CHECK(s.dropped == 2 * (N_FRAMES / 50));
	/* Timestamps exactly 1/30 s apart (integer ns): 30 fps to rounding. */
	CHECK_NEAR(s.fps, 30.0, 1e-6);

	/* Oversized frames are refused, not truncated. */
	uint8_t big[8];
	struct frame f = { .luma = big, .width = 641, .height = 10, .stride = 641 };
	CHECK(disp_live_put_frame(l, &f) == -EINVAL);

	/* Events: first in, first out; a full queue drops the oldest. */
	CHECK(disp_live_next_event(l) == DISP_EV_NONE);
	disp_live_push_event(l, DISP_EV_TAKE_TOGGLE);
	disp_live_push_event(l, DISP_EV_RESULT_NEXT);
	CHECK(disp_live_next_event(l) == DISP_EV_TAKE_TOGGLE);
	CHECK(disp_live_next_event(l) == DISP_EV_RESULT_NEXT);
	CHECK(disp_live_next_event(l) == DISP_EV_NONE);
	for (int i = 0; i < 20; i++)
		disp_live_push_event(l, i < 19 ? DISP_EV_RESULT_PREV : DISP_EV_QUIT);
	int n = 0;
	enum disp_event ev, lastev = DISP_EV_NONE;
	while ((ev = disp_live_next_event(l)) != DISP_EV_NONE)
		n++, lastev = ev;
	CHECK(n == 16 && lastev == DISP_EV_QUIT);
	disp_live_destroy(l);
}

static bool is_gray(const uint8_t *p, int v, int tol)
{
	return abs(p[0] - v) <= tol && abs(p[1] - v) <= tol && abs(p[2] - v) <= tol;
}

static void check_render(const struct mo_motion *walk)
{
	enum { W = 800, H = 450 };
	struct disp_live_config lc = { .max_width = FW, .max_height = FH };
	struct disp_live *l = NULL;
	struct disp_view *v = NULL;
	uint8_t *img = malloc(W * H * 3), *luma = malloc(FW * FH);

	CHECK(disp_live_create(&lc, &l) == 0);
	struct disp_config cfg = { .mode = DISP_OFFSCREEN, .width = W, .height = H, .live = l };
	if (disp_open(&cfg, &v) < 0)
		SKIP("no offscreen OpenGL 3.3 on this machine");
	/* Nothing published yet: renders anyway (waiting for camera). */
	CHECK(disp_render_rgb(v, img) == 0);

	memset(luma, 200, FW * FH);
	struct frame f = { .luma = luma, .width = FW, .height = FH, .stride = FW };
	CHECK(disp_live_put_frame(l, &f) == 0);
	struct disp_overlay *ov = calloc(1, sizeof(*ov));
	ov->n_segments = 1;
	ov->segments[0] = (struct disp_segment){ { 40, 200 }, { 280, 200 }, 8, 0.0f };
	ov->n_points = 1;
	ov->points[0] = (struct disp_point){ { 160, 60 }, 14, 1.0f };
	CHECK(disp_live_put_pose(l, walk, mo_frame(walk, 100), ov, 0) == 0);
	struct disp_status st = { .state = DISP_RECORDING, .take_s = 12.5, .quality = 0.8,
				  .n_results = 3, .result = 0 };
	snprintf(st.take, sizeof(st.take), "take-007");
	disp_live_set_status(l, &st);
	CHECK(disp_render_rgb(v, img) == 0);

	/* Left 60%: the camera's grey 200 fills much of it; a red segment (quality 0) and a
	 * green point (quality 1). Right 40%: the pose in the figure blue. */
	size_t cam = 0, red = 0, green = 0, blue_right = 0, blue_left = 0;
	for (int y = 0; y < H; y++)
		for (int x = 0; x < W; x++) {
			const uint8_t *p = img + 3 * ((size_t)y * W + x);
			bool left = x < W * 6 / 10;
			if (left && is_gray(p, 200, 2))
				cam++;
			if (left && p[0] > 200 && p[1] < 110 && p[2] < 110)
				red++;
			if (left && p[1] > 180 && p[0] < 130 && p[2] < 130)
				green++;
			if (p[2] > 150 && p[2] > p[0] + 60)
				{ if (left) blue_left++; else blue_right++; }
		}
	fprintf(stderr, "camera %zu red %zu green %zu blue right %zu left %zu\n", cam, red, green,
		blue_right, blue_left);
	CHECK(cam > (size_t)W * H / 5);
	CHECK(red > 200 && green > 200);
	CHECK(blue_right > 500);
	CHECK(blue_left < 50);   /* the 3D pose stays in its panel */

	char path[4096];
	snprintf(path, sizeof(path), "%s/live.png", test_tmpdir());
	CHECK(disp_write_png(path, img, W, H) == 0);
	disp_close(v);
	disp_live_destroy(l);
	free(ov);
	free(img);
	free(luma);
}

int main(void)
{
	struct mo_motion *walk = NULL;

	CHECK(mo_bvh_read(test_data_path("bvh/cmu_07_01_walk.bvh"), NULL, &walk) == 0);
	check_handover(walk);
	check_render(walk);
	mo_motion_destroy(walk);
	return 0;
}
