/* SPDX-License-Identifier: MIT */
/* capture_bench: per-frame cost at 640x480 of YUYV, NV12 and MJPEG (full and 1/2 scale) to
 * luma, each beside its floor measured in the same run (a plain memcpy of the frame,
 * libjpeg-turbo's own decode call), and the latency from a buffer's timestamp to the consumer
 * through the emulated camera and the frame ring.
 *   build/bench/capture_bench [--frames N]   (MOCAP_DATA, BUILD as for the tests) */
#include "capture/capture.h"

#include <errno.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <turbojpeg.h>
#include <unistd.h>

#define W 640
#define H 480
#define N_SRC 8

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;
	return x < y ? -1 : x > y;
}

/* Times a and b alternately (the same load for both), medians in microseconds per frame. */
#define TIME_PAIR_US(reps, ta, tb, body_a, body_b)                                       \
	do {                                                                            \
		double a_[reps], b_[reps];                                              \
		for (int r_ = 0; r_ < (reps); r_++) {                                   \
			double s_ = now_s();                                            \
			for (int k = 0; k < N_SRC; k++) {                               \
				body_a;                                                 \
			}                                                               \
			a_[r_] = (now_s() - s_) * 1e6 / N_SRC;                          \
			s_ = now_s();                                                   \
			for (int k = 0; k < N_SRC; k++) {                               \
				body_b;                                                 \
			}                                                               \
			b_[r_] = (now_s() - s_) * 1e6 / N_SRC;                          \
		}                                                                       \
		qsort(a_, (reps), sizeof(double), cmp_double);                          \
		qsort(b_, (reps), sizeof(double), cmp_double);                          \
		ta = a_[(reps) / 2];                                                    \
		tb = b_[(reps) / 2];                                                    \
	} while (0)

static uint8_t y_pl[N_SRC][W * H], u_pl[N_SRC][W * H / 4], v_pl[N_SRC][W * H / 4];
static uint8_t yuyv[N_SRC][W * H * 2], nv12[N_SRC][W * H * 3 / 2];
static unsigned char *jpeg[N_SRC], *jpeg_nodht[N_SRC];
static unsigned long jpeg_len[N_SRC], jpeg_nodht_len[N_SRC];
static uint8_t out[W * H * 2];
static volatile unsigned sink;

static void load_frames(void)
{
	char uri[1024];
	const char *data = getenv("MOCAP_DATA");
	struct cap_source *src = NULL;
	const struct frame *f;

	snprintf(uri, sizeof(uri), "file:%s/video/taiji_640x480_420.y4m.xz", data ? data : "../shared/data");
	if (cap_open(&(struct cap_config){ .uri = uri }, &src) == 0) {
		for (int k = 0; k < N_SRC && cap_next(src, 0, &f) == 0; k++) {
			for (int skip = 0; skip < 10 && k; skip++) { /* spread over the clip */
				cap_release(src, f);
				if (cap_next(src, 0, &f) < 0)
					break;
			}
			memcpy(y_pl[k], f->luma, W * H);
			memcpy(u_pl[k], f->cb, W * H / 4);
			memcpy(v_pl[k], f->cr, W * H / 4);
			cap_release(src, f);
		}
		cap_close(src);
		printf("frames: 8 of taiji_640x480_420 (real video)\n");
	} else {
		for (int k = 0; k < N_SRC; k++)
			for (int i = 0; i < W * H; i++)
				y_pl[k][i] = (uint8_t)((i * 7 + k * 13) ^ (i >> 9));
		memset(u_pl, 128, sizeof(u_pl));
		memset(v_pl, 128, sizeof(v_pl));
		printf("frames: synthetic (the shared clip is not here)\n");
	}
}

static void make_formats(void)
{
	tjhandle tj = tjInitCompress();

	for (int k = 0; k < N_SRC; k++) {
		for (int y = 0; y < H; y++)
			for (int x = 0; x < W; x++) {
				uint8_t *p = &yuyv[k][(y * W + x) * 2];
				p[0] = y_pl[k][y * W + x];
				p[1] = (x & 1 ? v_pl : u_pl)[k][(y / 2) * (W / 2) + x / 2];
			}
		memcpy(nv12[k], y_pl[k], W * H);
		for (int i = 0; i < W * H / 4; i++) {
			nv12[k][W * H + 2 * i] = u_pl[k][i];
			nv12[k][W * H + 2 * i + 1] = v_pl[k][i];
		}
		/* A webcam's MJPEG: 4:2:2, standard tables, quality ~85. */
		const unsigned char *planes[3] = { y_pl[k], u_pl[k], v_pl[k] };
		unsigned char *tmp = NULL;
		unsigned long len = 0;
		uint8_t *uv422[2] = { malloc(W * H / 2), malloc(W * H / 2) };
		for (int y = 0; y < H; y++) {
			memcpy(uv422[0] + y * W / 2, u_pl[k] + (y / 2) * W / 2, W / 2);
			memcpy(uv422[1] + y * W / 2, v_pl[k] + (y / 2) * W / 2, W / 2);
		}
		planes[1] = uv422[0];
		planes[2] = uv422[1];
		tjCompressFromYUVPlanes(tj, planes, W, NULL, H, TJSAMP_422, &tmp, &len, 85, 0);
		jpeg[k] = tmp;
		jpeg_len[k] = len;
		free(uv422[0]);
		free(uv422[1]);
		/* The same frame without its DHT segment, as many UVC cameras send it. */
		jpeg_nodht[k] = malloc(len);
		size_t o = 2, n = 2;
		memcpy(jpeg_nodht[k], tmp, 2);
		while (o + 4 <= len && tmp[o] == 0xff && tmp[o + 1] != 0xda) {
			size_t seg = 2 + ((size_t)tmp[o + 2] << 8 | tmp[o + 3]);
			if (tmp[o + 1] != 0xc4) {
				memcpy(jpeg_nodht[k] + n, tmp + o, seg);
				n += seg;
			}
			o += seg;
		}
		memcpy(jpeg_nodht[k] + n, tmp + o, len - o);
		jpeg_nodht_len[k] = n + len - o;
	}
	tjDestroy(tj);
}

static void row(const char *what, double ours, const char *floor_what, double floor)
{
	printf("  %-28s %8.1f us/frame   %-30s %8.1f us   overhead %+6.1f %%\n", what, ours, floor_what,
	       floor, 100.0 * (ours - floor) / floor);
}

static void conversions(void)
{
	struct cap_mjpeg *dec = cap_mjpeg_create();
	tjhandle tj = tjInitDecompress();
	double memcpy_yuyv, memcpy_luma, t;


	printf("per-frame cost at %dx%d (median of 31 alternating runs over %d frames):\n", W, H, N_SRC);
	/* Warm-up: the first pass pays for page faults and cache misses for both. */
	TIME_PAIR_US(31, t, memcpy_yuyv, cap_luma_from_yuyv(yuyv[k], W * 2, W, H, out, W); sink += out[k],
		     memcpy(out, yuyv[k], W * H * 2); sink += out[k]);
	TIME_PAIR_US(31, t, memcpy_yuyv, cap_luma_from_yuyv(yuyv[k], W * 2, W, H, out, W); sink += out[k],
		     memcpy(out, yuyv[k], W * H * 2); sink += out[k]);
	row("YUYV -> gray", t, "memcpy of the YUYV frame", memcpy_yuyv);
	TIME_PAIR_US(31, t, memcpy_yuyv, cap_luma_from_uyvy(yuyv[k], W * 2, W, H, out, W); sink += out[k],
		     memcpy(out, yuyv[k], W * H * 2); sink += out[k]);
	row("UYVY -> gray", t, "memcpy of the UYVY frame", memcpy_yuyv);
	TIME_PAIR_US(31, t, memcpy_luma, cap_copy_plane(nv12[k], W, W, H, out, W); sink += out[k],
		     memcpy(out, nv12[k], W * H); sink += out[k]);
	row("NV12 -> gray (copy)", t, "memcpy of the Y plane", memcpy_luma);
	printf("  NV12/YU12/GREY from the V4L2 source are lent in place: no copy at all\n");
	for (unsigned scale = 1; scale <= 2; scale++) {
		unsigned w, h;
		char name[64], floor_name[64];
		double tj_t, ours;

		TIME_PAIR_US(15, ours, tj_t,
			     w = W; h = H;
			     cap_mjpeg_decode_gray(dec, jpeg[k], jpeg_len[k], scale, out, W / scale, &w, &h);
			     sink += out[k],
			     tjDecompress2(tj, jpeg[k], jpeg_len[k], out, W / (int)scale, W / (int)scale,
					   H / (int)scale, TJPF_GRAY, 0);
			     sink += out[k]);
		snprintf(name, sizeof(name), "MJPEG -> gray%s", scale == 2 ? " 1/2 scale" : "");
		snprintf(floor_name, sizeof(floor_name), "tjDecompress2(TJPF_GRAY)%s", scale == 2 ? " 1/2" : "");
		row(name, ours, floor_name, tj_t);
		TIME_PAIR_US(15, ours, tj_t,
			     w = W; h = H;
			     cap_mjpeg_decode_gray(dec, jpeg_nodht[k], jpeg_nodht_len[k], scale, out, W / scale,
						   &w, &h);
			     sink += out[k],
			     tjDecompress2(tj, jpeg_nodht[k], jpeg_nodht_len[k], out, W / (int)scale,
					   W / (int)scale, H / (int)scale, TJPF_GRAY, 0);
			     sink += out[k]);
		snprintf(name, sizeof(name), "  ... without DHT%s", scale == 2 ? " 1/2" : "");
		row(name, ours, "tjDecompress2 (its own tables)", tj_t);
	}
	{
		unsigned long total = 0;
		for (int k = 0; k < N_SRC; k++)
			total += jpeg_len[k];
		printf("  (MJPEG frames: 4:2:2 quality 85, %lu bytes on average)\n", total / N_SRC);
	}
	tjDestroy(tj);
	cap_mjpeg_destroy(dec);
}

/* ---- latency through the emulated camera and the ring ------------------------------------ */

struct lat_ctx {
	struct cap_source *src;
	struct cap_ring *ring;
	int frames;
};

static void *producer(void *arg)
{
	struct lat_ctx *c = arg;

	for (int n = 0; n < c->frames;) {
		const struct frame *f;
		int err = cap_next(c->src, 1000, &f);
		if (err == -EAGAIN)
			continue;
		if (err < 0)
			break;
		cap_ring_push(c->ring, f);
		cap_release(c->src, f);
		n++;
	}
	cap_ring_close_producer(c->ring);
	return NULL;
}

static int latency(const char *fmt, int frames)
{
	char uri[128];
	struct lat_ctx c = { .frames = frames };
	double lat[1000];
	int n = 0;
	pthread_t th;
	const struct frame *f;

	snprintf(uri, sizeof(uri), "v4l2:/dev/video0?format=%s&size=640x480&fps=30", fmt);
	if (cap_open(&(struct cap_config){ .uri = uri }, &c.src) < 0)
		return 1;
	c.ring = cap_ring_create(4, W, H, false);
	pthread_create(&th, NULL, producer, &c);
	while (n < frames && n < 1000 && cap_ring_pop(c.ring, 2000, &f) == 0) {
		struct timespec ts;
		clock_gettime(CLOCK_MONOTONIC, &ts);
		lat[n++] = ((double)ts.tv_sec * 1e9 + ts.tv_nsec - (double)f->timestamp_ns) / 1e6;
		cap_ring_release(c.ring, f);
	}
	pthread_join(th, NULL);
	qsort(lat, (size_t)n, sizeof(double), cmp_double);
	printf("  %-6s %d frames: median %.2f ms, p90 %.2f ms, max %.2f ms (ring dropped %llu)\n", fmt, n,
	       lat[n / 2], lat[n * 9 / 10], lat[n - 1], (unsigned long long)cap_ring_dropped(c.ring));
	cap_ring_destroy(c.ring);
	cap_close(c.src);
	return 0;
}

static void run_latency(const char *self)
{
	char emu[1024], clip[1024];
	const char *root = getenv("MOCAP_ROOT"), *build = getenv("BUILD"), *data = getenv("MOCAP_DATA");
	pid_t pid;

	snprintf(emu, sizeof(emu), "%s/%s/tests/emu/libv4l2emu.so", root ? root : ".", build ? build : "build");
	snprintf(clip, sizeof(clip), "%s/video/treadmill_teenage-hooligan_320x240_420_first12.y4m",
		 data ? data : "../shared/data");
	if (access(emu, R_OK) || access(clip, R_OK)) {
		printf("latency: skipped (needs %s and %s)\n", emu, clip);
		return;
	}
	printf("latency from the buffer's timestamp to the consumer, emulated camera at 640x480 30 fps\n"
	       "(includes the emulator rendering the frame: for MJPEG, its JPEG encode):\n");
	fflush(stdout);
	pid = fork();
	if (pid == 0) {
		setenv("LD_PRELOAD", emu, 1);
		setenv("V4L2EMU_FILE", clip, 1);
		setenv("V4L2EMU_MODES", "MJPG:640x480@30;YUYV:640x480@30;GREY:640x480@30", 1);
		setenv("MOCAP_LOG", "warn", 1);
		execl(self, self, "--latency-child", (char *)NULL);
		_exit(127);
	}
	waitpid(pid, NULL, 0);
}

int main(int argc, char **argv)
{
	if (argc > 1 && !strcmp(argv[1], "--latency-child")) {
		latency("grey", 90);
		latency("yuyv", 90);
		latency("mjpeg", 90);
		return 0;
	}
	load_frames();
	make_formats();
	conversions();
	run_latency(argv[0]);
	return 0;
}
