/* SPDX-License-Identifier: MIT */
/* The V4L2 source against the emulated camera (tests/emu): frames equal the clip in every
 * pixel format, format negotiation, faults (sequence gaps, error buffers, corrupt and
 * truncated JPEG, slow frames, S_PARM refused), unplug/replug, controls and the exposure lock.
 * Each scenario runs in a child process with the emulator preloaded and its own faults. */
#include "capture/capture.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "common/file.h"
#include "tests/check.h"

#define CLIP "video/treadmill_teenage-hooligan_320x240_420_first12.y4m"
#define N_CLIP 12

static uint8_t clip_luma[N_CLIP][320 * 240];

static void load_clip(void)
{
	uint8_t *data;
	size_t len, off;

	CHECK(file_read_all(getenv("V4L2EMU_FILE"), &data, &len) == 0);
	off = (size_t)(strchr((char *)data, '\n') - (char *)data) + 1;
	for (int k = 0; k < N_CLIP; k++) {
		off += 6; /* "FRAME\n" */
		memcpy(clip_luma[k], data + off, sizeof(clip_luma[k]));
		off += 320 * 240 * 3 / 2;
	}
	free(data);
}

static int64_t now_ms(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return ts.tv_sec * 1000LL + ts.tv_nsec / 1000000;
}

static double mean_abs_diff(const struct frame *f, const uint8_t *ref, unsigned scale)
{
	double sum = 0;

	for (unsigned y = 0; y < f->height; y++) {
		for (unsigned x = 0; x < f->width; x++) {
			int r = 0;
			for (unsigned dy = 0; dy < scale; dy++)
				for (unsigned dx = 0; dx < scale; dx++)
					r += ref[(y * scale + dy) * 320 + x * scale + dx];
			sum += fabs(f->luma[y * f->stride + x] - (double)r / (scale * scale));
		}
	}
	return sum / (f->width * f->height);
}

static struct cap_source *open_uri(const char *uri)
{
	struct cap_source *src = NULL;

	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	return src;
}

static const struct frame *next_frame(struct cap_source *src)
{
	const struct frame *f;
	int err;

	do
		err = cap_next(src, 2000, &f);
	while (err == -EAGAIN);
	CHECK(err == 0);
	return f;
}

/* ---- scenarios (run in the child) ------------------------------------------------------ */

static void formats(void)
{
	static const char *const exact[] = { "grey", "yuyv", "uyvy", "nv12", "yu12" };
	char uri[128];

	load_clip();
	for (size_t i = 0; i < sizeof(exact) / sizeof(exact[0]); i++) {
		struct cap_source *src;

		snprintf(uri, sizeof(uri), "v4l2:/dev/video0?format=%s&size=320x240", exact[i]);
		src = open_uri(uri);
		CHECK(strstr(cap_describe(src), exact[i]));
		for (int k = 0; k < 5; k++) {
			const struct frame *f = next_frame(src);
			CHECK(f->width == 320 && f->height == 240);
			for (unsigned y = 0; y < 240; y++)
				CHECK(!memcmp(f->luma + y * f->stride, clip_luma[f->sequence % N_CLIP] + y * 320, 320));
			cap_release(src, f);
		}
		cap_close(src);
	}
	/* MJPEG (quality 90): close to the clip, at full and half scale. */
	for (int half = 0; half < 2; half++) {
		struct cap_source *src;

		snprintf(uri, sizeof(uri), "v4l2:/dev/video0?format=mjpeg&half=%d", half);
		src = open_uri(uri);
		for (int k = 0; k < 5; k++) {
			const struct frame *f = next_frame(src);
			CHECK(f->width == (half ? 160u : 320u) && f->height == (half ? 120u : 240u));
			/* JPEG at quality 90 differs by ~1 grey level on average; the 1/2-scale
			 * IDCT is compared with 2x2 means. */
			double d = mean_abs_diff(f, clip_luma[f->sequence % N_CLIP], half ? 2 : 1);
			if (d >= 2.5)
				fprintf(stderr, "mjpeg half=%d: mean |diff| %.2f\n", half, d);
			CHECK(d < 2.5);
			cap_release(src, f);
		}
		cap_close(src);
	}
}

static void mjpeg_no_dht(void)
{
	struct cap_source *src;
	struct cap_stats st;

	load_clip();
	src = open_uri("v4l2:/dev/video0?format=mjpeg");
	for (int k = 0; k < 5; k++) {
		const struct frame *f = next_frame(src);
		CHECK(mean_abs_diff(f, clip_luma[f->sequence % N_CLIP], 1) < 2.5);
		cap_release(src, f);
	}
	cap_get_stats(src, &st);
	CHECK(st.corrupt == 0);
	cap_close(src);
}

static void expect_mode(const char *uri, const char *want)
{
	struct cap_source *src = open_uri(uri);

	if (!strstr(cap_describe(src), want)) {
		fprintf(stderr, "%s: got '%s', want '%s'\n", uri, cap_describe(src), want);
		exit(1);
	}
	cap_close(src);
}

static void negotiate(void)
{
	struct cap_source *src;

	/* MODES: MJPG 640x480@30/15, 320x240@30; YUYV 640x480@10, 320x240@30/15; GREY 160x120@30 */
	expect_mode("v4l2:/dev/video0?size=640x480&fps=30", "mjpeg 640x480 30/1");
	expect_mode("v4l2:/dev/video0?size=320x240&fps=30", "yuyv 320x240 30/1");
	expect_mode("v4l2:/dev/video0?size=640x480&fps=10", "yuyv 640x480 10/1");
	expect_mode("v4l2:/dev/video0?size=320x240&fps=15", "yuyv 320x240 15/1");
	expect_mode("v4l2:/dev/video0?size=160x120", "grey 160x120 30/1");
	expect_mode("v4l2:/dev/video0?format=grey&size=640x480", "grey 160x120");
	expect_mode("v4l2:/dev/video0?format=mjpeg&size=300x200&fps=25", "mjpeg 320x240 30/1");
	expect_mode("v4l2:/dev/video0", "mjpeg 640x480 30/1"); /* default: 640x480 at 30 */
	CHECK(cap_open(&(struct cap_config){ .uri = "v4l2:/dev/video0?format=nv12" }, &src) == -EINVAL);
	CHECK(cap_open(&(struct cap_config){ .uri = "v4l2:/dev/video5" }, &src) == -ENOENT);
	CHECK(cap_open(&(struct cap_config){ .uri = "v4l2:/dev/null" }, &src) == -ENOTTY);
	/* A second user while the first streams: the driver says EBUSY. */
	src = open_uri("v4l2:/dev/video0");
	{
		struct cap_source *other;
		CHECK(cap_open(&(struct cap_config){ .uri = "v4l2:/dev/video0" }, &other) == -EBUSY);
	}
	cap_close(src);
}

static void no_sparm(void)
{
	expect_mode("v4l2:/dev/video0?format=yuyv&fps=15", "yuyv 320x240 30/1");
}

static void faults(void)
{
	/* DROP=3,4 ERROR=6 CORRUPT=8 TRUNCATE=10 */
	static const uint64_t want[] = { 0, 1, 2, 5, 7, 9, 11, 12, 13 };
	/* 15 fps and 8 buffers: half a second of slack, so that a loaded machine (ASan, CI)
	 * does not add driver drops of its own to the injected ones. */
	struct cap_source *src = open_uri("v4l2:/dev/video0?format=mjpeg&fps=15&buffers=8");
	struct cap_stats st;
	uint32_t dropped_total = 0;

	load_clip();
	for (size_t i = 0; i < sizeof(want) / sizeof(want[0]); i++) {
		const struct frame *f = next_frame(src);
		if (f->sequence != want[i]) {
			fprintf(stderr, "frame %zu: sequence %llu, want %llu\n", i,
				(unsigned long long)f->sequence, (unsigned long long)want[i]);
			exit(1);
		}
		CHECK(mean_abs_diff(f, clip_luma[f->sequence % N_CLIP], 1) < 2.5);
		dropped_total += f->dropped;
		cap_release(src, f);
	}
	cap_get_stats(src, &st);
	CHECK(st.dropped == 2 && st.error_buffers == 1 && st.corrupt == 2 && st.frames == 9);
	CHECK(dropped_total == 5); /* each frame says how many were lost just before it */
	cap_close(src);
}

static void slow(void)
{
	/* SLOW=5:400: frame 5 comes 400 ms late. */
	struct cap_source *src = open_uri("v4l2:/dev/video0?format=grey");
	const struct frame *f;
	int64_t prev = 0;
	int timeouts = 0;

	for (int k = 0; k < 8; k++) {
		int err;
		while ((err = cap_next(src, 100, &f)) == -EAGAIN)
			timeouts++;
		CHECK(err == 0 && f->sequence == (uint64_t)k);
		if (k == 5)
			CHECK_NEAR((f->timestamp_ns - prev) / 1e6, 433, 5); /* 33 ms period + 400 */
		prev = f->timestamp_ns;
		cap_release(src, f);
	}
	CHECK(timeouts >= 3);
	cap_close(src);
}

/* UNPLUG_AT=10, REPLUG_MS=500 (+ REPLUG_PATH, UNPLUG_EIO in variants). */
static void unplug(const char *new_path)
{
	struct cap_source *src = open_uri("v4l2:/dev/video0?format=yuyv&buffers=8");
	const struct frame *f;
	struct cap_stats st;
	int lost = 0, after = 0, before = 0;
	int64_t t_lost = 0, t_back = 0, deadline = now_ms() + 5000;
	uint64_t last_seq = 0;

	while (after < 10 && now_ms() < deadline) {
		int err = cap_next(src, 100, &f);
		if (err == -EAGAIN)
			continue;
		if (err == -ENODEV) {
			lost++;
			t_lost = now_ms();
			continue;
		}
		CHECK(err == 0);
		if (lost) {
			if (after == 0) {
				t_back = now_ms();
				CHECK(f->flags & FRAME_GAP);
				CHECK(f->sequence > last_seq); /* never goes back */
			} else {
				CHECK(!(f->flags & FRAME_GAP));
			}
			after++;
		} else {
			CHECK(!(f->flags & FRAME_GAP));
			before++;
		}
		last_seq = f->sequence;
		cap_release(src, f);
	}
	/* Ticks 0..9 come before the unplug: a frame done but not yet taken is lost with it, and
	 * on a loaded machine the "driver" may have had no buffer for some. Never more. */
	CHECK(before >= 1 && before <= 10 && lost == 1 && after == 10);
	/* Back within 2 s of its return (500 ms after the unplug); we poll every 200 ms. */
	CHECK(t_back - t_lost < 500 + 2000);
	cap_get_stats(src, &st);
	CHECK(st.disconnects == 1 && st.reconnects == 1);
	if (new_path)
		CHECK(strstr(cap_describe(src), new_path));
	cap_close(src);
}

static void unplug_forever(void)
{
	struct cap_source *src = open_uri("v4l2:/dev/video0?format=grey");
	const struct frame *f;
	int lost = 0, frames = 0;
	int64_t end = now_ms() + 1200;

	while (now_ms() < end) {
		int err = cap_next(src, 100, &f);
		if (err == 0) {
			frames++;
			cap_release(src, f);
		} else if (err == -ENODEV) {
			lost++;
		} else {
			CHECK(err == -EAGAIN);
		}
	}
	CHECK(frames == 5 && lost == 1); /* reported once, then quiet */
	cap_close(src);
}

static void controls(void)
{
	struct cap_source *src;
	const struct frame *f;
	long v, exposure;

	src = open_uri("v4l2:/dev/video0?format=grey&controls=power_line_frequency=2,brightness=-3");
	CHECK(cap_get_control(src, "power_line_frequency", &v) == 0 && v == 2);
	CHECK(cap_get_control(src, "brightness", &v) == 0 && v == -3);
	CHECK(cap_set_control(src, "no_such_control", 1) == -ENOENT);
	CHECK(cap_set_control(src, "brightness", 1000) == -ERANGE);
	CHECK(cap_set_control(src, "auto_exposure", 1) == 0); /* the newer kernel name works too */
	CHECK(cap_get_control(src, "exposure_auto", &v) == 0 && v == 1);
	cap_close(src);
	CHECK(cap_open(&(struct cap_config){ .uri = "v4l2:/dev/video0?controls=bogus=1" }, &src) == -ENOENT);

	/* The lock: auto exposure runs (the value drifts) until it settles, then stays put. */
	/* Controls keep their values while the camera is powered: start from auto. */
	src = open_uri("v4l2:/dev/video0?format=grey&lock=1&settle_ms=300&controls=exposure_auto=3");
	CHECK(cap_get_control(src, "exposure_auto", &v) == 0 && v == 3);
	for (int k = 0; k < 15; k++) {
		f = next_frame(src);
		cap_release(src, f);
	}
	CHECK(cap_get_control(src, "exposure_auto", &v) == 0 && v == 1);
	CHECK(cap_get_control(src, "white_balance_temperature_auto", &v) == 0 && v == 0);
	CHECK(cap_get_control(src, "exposure_absolute", &exposure) == 0);
	for (int k = 0; k < 10; k++) {
		f = next_frame(src);
		cap_release(src, f);
		CHECK(cap_get_control(src, "exposure_absolute", &v) == 0 && v == exposure);
	}
	cap_close(src);
}

static void listing(void)
{
	char buf[8192] = { 0 };
	FILE *fp = fmemopen(buf, sizeof(buf) - 1, "w");

	CHECK(cap_list_devices(fp, &(struct cap_listing_options){ .controls = true }) == 1);
	fclose(fp);
	CHECK(strstr(buf, "v4l2:/dev/video0") && strstr(buf, "Emulated UVC Camera"));
	CHECK(strstr(buf, "usb-0000:00:14.0-1") && strstr(buf, "MJPG") && strstr(buf, "320x240 fps: 30 15"));
	CHECK(strstr(buf, "exposure_auto") && strstr(buf, "power_line_frequency") && strstr(buf, "50 Hz"));
}

/* ---- the parent: one child per scenario --------------------------------------------- */

struct scenario {
	const char *name;
	void (*run)(void);
	const char *env; /* "K=V K=V" for the emulator */
};

static void unplug_same(void) { unplug(NULL); }
static void unplug_moved(void) { unplug("/dev/video3"); }

static const struct scenario scenarios[] = {
	{ "formats", formats, "" },
	{ "mjpeg_no_dht", mjpeg_no_dht, "V4L2EMU_NO_DHT=1" },
	{ "negotiate", negotiate,
	  "V4L2EMU_MODES=MJPG:640x480@30/15,320x240@30;YUYV:640x480@10,320x240@30/15;GREY:160x120@30" },
	{ "no_sparm", no_sparm, "V4L2EMU_NO_SPARM=1" },
	{ "faults", faults, "V4L2EMU_DROP=3,4 V4L2EMU_ERROR=6 V4L2EMU_CORRUPT=8 V4L2EMU_TRUNCATE=10" },
	{ "slow", slow, "V4L2EMU_SLOW=5:400" },
	{ "unplug", unplug_same, "V4L2EMU_UNPLUG_AT=10 V4L2EMU_REPLUG_MS=500" },
	{ "unplug_moved_eio", unplug_moved,
	  "V4L2EMU_UNPLUG_AT=10 V4L2EMU_REPLUG_MS=500 V4L2EMU_REPLUG_PATH=/dev/video3 V4L2EMU_UNPLUG_EIO=1" },
	{ "unplug_forever", unplug_forever, "V4L2EMU_UNPLUG_AT=5" },
	{ "controls", controls, "" },
	{ "listing", listing, "" },
};

static int run_child(const struct scenario *sc, const char *self, const char *emu, const char *clip)
{
	pid_t pid = fork();
	int status;

	CHECK(pid >= 0);
	if (pid == 0) {
		char env[512], asan[512];
		const char *old = getenv("ASAN_OPTIONS");
		char *save = NULL;

		snprintf(env, sizeof(env), "%s", sc->env);
		for (char *kv = strtok_r(env, " ", &save); kv; kv = strtok_r(NULL, " ", &save))
			putenv(kv);
		setenv("V4L2EMU_FILE", clip, 1);
		setenv("LD_PRELOAD", emu, 1);
		/* The emulator is not sanitized and comes before the ASan runtime. */
		snprintf(asan, sizeof(asan), "%s%sverify_asan_link_order=0", old ? old : "", old ? ":" : "");
		setenv("ASAN_OPTIONS", asan, 1);
		execl(self, self, sc->name, (char *)NULL);
		_exit(127);
	}
	CHECK(waitpid(pid, &status, 0) == pid);
	return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int main(int argc, char **argv)
{
	char emu[1024], self[1024];
	const char *root = getenv("MOCAP_ROOT"), *build = getenv("BUILD");
	const char *clip;
	int failed = 0;
	ssize_t n;

	if (argc == 2) {
		for (size_t i = 0; i < sizeof(scenarios) / sizeof(scenarios[0]); i++)
			if (!strcmp(argv[1], scenarios[i].name)) {
				scenarios[i].run();
				return 0;
			}
		return 2;
	}
	clip = test_data_path(CLIP);
	snprintf(emu, sizeof(emu), "%s/%s/tests/emu/libv4l2emu.so", root ? root : ".", build ? build : "build");
	if (access(emu, R_OK) != 0)
		SKIP("the emulated camera %s is not built (make test builds it)", emu);
	n = readlink("/proc/self/exe", self, sizeof(self) - 1);
	CHECK(n > 0);
	self[n] = '\0';
	for (size_t i = 0; i < sizeof(scenarios) / sizeof(scenarios[0]); i++) {
		int64_t t0 = now_ms();
		int rc = run_child(&scenarios[i], self, emu, clip);
		fprintf(stderr, "%s %s (%.1f s, exit %d)\n", rc ? "FAIL" : "ok  ", scenarios[i].name, (now_ms() - t0) / 1e3, rc);
		failed += rc != 0;
	}
	return failed ? 1 : 0;
}
