/* SPDX-License-Identifier: MIT */
/* Y4M parsing (every header variant, errors with offsets), the writer (round trip, crash
 * safety) and the replay source on real clips. */
#include "capture/capture.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <sys/wait.h>
#include <unistd.h>

#include "common/file.h"
#include "tests/check.h"

static int parse(const char *s, struct cap_y4m_header *h, char *err)
{
	return cap_y4m_parse_header((const uint8_t *)s, strlen(s), h, err, 200);
}

static void test_headers(void)
{
	struct cap_y4m_header h;
	char err[200];

	CHECK(parse("YUV4MPEG2 W320 H240 F24000:1001 Ip A1:1 Cmono XCOLORRANGE=FULL\n", &h, err) == 0);
	CHECK(h.width == 320 && h.height == 240 && h.fps_num == 24000 && h.fps_den == 1001);
	CHECK(h.chroma == CAP_Y4M_MONO && h.frame_bytes == 320 * 240 && h.interlace == 'p');
	CHECK(parse("YUV4MPEG2 W320 H240 F30000:1001 Ip A0:0 C420mpeg2 XYSCSS=420MPEG2\n", &h, err) == 0);
	CHECK(h.chroma == CAP_Y4M_420 && h.frame_bytes == 320 * 240 * 3 / 2);
	CHECK(parse("YUV4MPEG2 W5 H3 F5:1 C420jpeg\n", &h, err) == 0);
	CHECK(h.frame_bytes == 15 + 2 * 3 * 2); /* odd sizes round chroma up */
	CHECK(parse("YUV4MPEG2 W4 H2 C422\n", &h, err) == 0 && h.frame_bytes == 8 + 2 * 2 * 2);
	CHECK(h.fps_num == 25 && h.fps_den == 1); /* F absent: 25 fps, as ffmpeg assumes */
	CHECK(parse("YUV4MPEG2 W4 H2 C444\n", &h, err) == 0 && h.frame_bytes == 24);
	CHECK(parse("YUV4MPEG2 W4 H2 C444alpha\n", &h, err) == 0 && h.frame_bytes == 32);
	CHECK(parse("YUV4MPEG2 W4 H2\n", &h, err) == 0 && h.chroma == CAP_Y4M_420); /* default */
	CHECK(parse("YUV4MPEG2  W4  H2   Xfoo=bar  \n", &h, err) == 0);

	CHECK(parse("YUV4MPEG2 W320 H240", &h, err) == -EAGAIN); /* no newline yet */
	CHECK(parse("YUV4", &h, err) == -EAGAIN);
	CHECK(parse("RIFF....", &h, err) == -EINVAL && strstr(err, "byte 0"));
	CHECK(parse("YUV4MPEG2 W320 H0\n", &h, err) == -EINVAL && strstr(err, "byte 15"));
	CHECK(parse("YUV4MPEG2 W320 H240 F30:0\n", &h, err) == -EINVAL && strstr(err, "byte 20"));
	CHECK(parse("YUV4MPEG2 W320 H240 C420p10\n", &h, err) == -EINVAL && strstr(err, "colour"));
	CHECK(parse("YUV4MPEG2 H240\n", &h, err) == -EINVAL && strstr(err, "width"));
	CHECK(parse("YUV4MPEG2 W99999 H2\n", &h, err) == -EINVAL);
	CHECK(parse("YUV4MPEG2 W12345678901 H2\n", &h, err) == -EINVAL);
	CHECK(parse("YUV4MPEG2 W4 H2 Q1\n", &h, err) == -EINVAL && strstr(err, "byte 16"));
}

static void test_frame_lines(void)
{
	size_t n;
	int64_t ts;
	bool has;
	char err[200];
	const char *s;

	s = "FRAME\n";
	CHECK(cap_y4m_parse_frame_line((const uint8_t *)s, 6, &n, &ts, &has, err, 200) == 0 && n == 6 && !has);
	s = "FRAME Ixyz Xts=123456789012 XFOO=1\n";
	CHECK(cap_y4m_parse_frame_line((const uint8_t *)s, strlen(s), &n, &ts, &has, err, 200) == 0);
	CHECK(has && ts == 123456789012LL && n == strlen(s));
	s = "FRAME Xts=-5\n";
	CHECK(cap_y4m_parse_frame_line((const uint8_t *)s, strlen(s), &n, &ts, &has, err, 200) == 0 && ts == -5);
	s = "FRAME Xts=12a\n";
	CHECK(cap_y4m_parse_frame_line((const uint8_t *)s, strlen(s), &n, &ts, &has, err, 200) == -EINVAL);
	s = "FRAME Xts=99999999999999999999\n";
	CHECK(cap_y4m_parse_frame_line((const uint8_t *)s, strlen(s), &n, &ts, &has, err, 200) == -EINVAL);
	s = "FRAMEX\n";
	CHECK(cap_y4m_parse_frame_line((const uint8_t *)s, strlen(s), &n, &ts, &has, err, 200) == -EINVAL);
	s = "FRA";
	CHECK(cap_y4m_parse_frame_line((const uint8_t *)s, strlen(s), &n, &ts, &has, err, 200) == -EAGAIN);
}

struct count_ctx {
	long n;
	const uint8_t *first;
	int64_t ts[16];
	bool has_ts;
};

static int count_frame(void *ctx, const struct cap_y4m_header *h, const uint8_t *planes, int64_t ts,
		       bool has_ts)
{
	struct count_ctx *c = ctx;

	(void)h;
	if (c->n == 0)
		c->first = planes;
	if (c->n < 16)
		c->ts[c->n] = ts;
	c->has_ts = has_ts;
	c->n++;
	return 0;
}

static void test_real_clips(void)
{
	static const char *const clips[] = {
		"video/treadmill_teenage-hooligan_320x240_gray_first12.y4m",
		"video/treadmill_teenage-hooligan_320x240_420_first12.y4m",
	};
	for (size_t i = 0; i < 2; i++) {
		uint8_t *data;
		size_t len;
		char err[200] = "";
		struct count_ctx c = { 0 };

		CHECK(file_read_all(test_data_path(clips[i]), &data, &len) == 0);
		CHECK(cap_y4m_scan(data, len, count_frame, &c, err, sizeof(err)) == 12);
		CHECK(c.n == 12 && err[0] == '\0');
		/* Truncated last frame: reported and ignored. */
		CHECK(cap_y4m_scan(data, len - 100, count_frame, &c, err, sizeof(err)) == 11);
		CHECK(strstr(err, "frame 11") && strstr(err, "truncated"));
		/* A damaged FRAME marker: an error naming the frame and the byte. */
		{
			struct cap_y4m_header h;
			CHECK(cap_y4m_parse_header(data, len, &h, err, sizeof(err)) == 0);
			size_t off = h.header_bytes + 3 * (6 + h.frame_bytes);
			data[off] = 'X';
			CHECK(cap_y4m_scan(data, len, count_frame, &c, err, sizeof(err)) == -EINVAL);
			CHECK(strstr(err, "frame 3") && strstr(err, "byte"));
		}
		free(data);
	}
}

/* Writes frames, reads them back through the replay source, checks bytes and timestamps. */
static void test_roundtrip(bool color)
{
	char path[512];
	struct cap_y4m_writer_config wc = { .width = 7, .height = 5, .fps_num = 30000, .fps_den = 1001,
					    .color = color, .timestamps = true };
	struct cap_y4m_writer *w;
	uint8_t luma[3][7 * 5], cb[4 * 3], cr[4 * 3];
	struct cap_source *src;
	const struct frame *f;
	char uri[600];

	snprintf(path, sizeof(path), "%s/rt%d.y4m", test_tmpdir(), color);
	for (int i = 0; i < 4 * 3; i++) {
		cb[i] = (uint8_t)(i * 3);
		cr[i] = (uint8_t)(255 - i);
	}
	CHECK(cap_y4m_writer_open(path, &wc, &w) == 0);
	CHECK(access(path, F_OK) != 0); /* not under its name until closed */
	for (int k = 0; k < 3; k++) {
		struct frame fr = { .luma = luma[k], .width = 7, .height = 5, .stride = 7,
				    .timestamp_ns = 1000000000LL + k * 33366667LL,
				    .cb = cb, .cr = cr, .chroma_stride = 4 };
		for (int i = 0; i < 35; i++)
			luma[k][i] = (uint8_t)(i * 7 + k * 50);
		CHECK(cap_y4m_writer_write(w, &fr) == 0);
	}
	CHECK(cap_y4m_writer_frames(w) == 3);
	CHECK(cap_y4m_writer_close(w) == 0);

	snprintf(uri, sizeof(uri), "file:%s", path);
	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	{
		unsigned num, den;
		cap_frame_rate(src, &num, &den);
		CHECK(num == 30000 && den == 1001);
	}
	for (int k = 0; k < 3; k++) {
		CHECK(cap_next(src, 0, &f) == 0);
		CHECK(f->width == 7 && f->height == 5 && !memcmp(f->luma, luma[k], 35));
		CHECK(f->timestamp_ns == 1000000000LL + k * 33366667LL);
		if (color)
			CHECK(f->cb && !memcmp(f->cb, cb, 12) && !memcmp(f->cr, cr, 12));
		else
			CHECK(f->cb == NULL);
		cap_release(src, f);
	}
	CHECK(cap_next(src, 0, &f) == -ENODATA);
	cap_close(src);
}

/* A writer killed mid-recording leaves a temporary file readable up to its last frame. */
static void test_crash(void)
{
	char dir[512];
	pid_t pid;
	int status;

	snprintf(dir, sizeof(dir), "%s/crash", test_tmpdir());
	CHECK(mkdir(dir, 0777) == 0 || errno == EEXIST);
	pid = fork();
	CHECK(pid >= 0);
	if (pid == 0) {
		char path[600];
		struct cap_y4m_writer_config wc = { .width = 16, .height = 8, .timestamps = true };
		struct cap_y4m_writer *w;
		uint8_t luma[128] = { 0 };
		struct frame fr = { .luma = luma, .width = 16, .height = 8, .stride = 16 };

		snprintf(path, sizeof(path), "%s/take.y4m", dir);
		if (cap_y4m_writer_open(path, &wc, &w) < 0)
			_exit(3);
		for (int k = 0; k < 5; k++) {
			fr.timestamp_ns = k;
			cap_y4m_writer_write(w, &fr);
		}
		abort(); /* no close, no flush at exit */
	}
	CHECK(waitpid(pid, &status, 0) == pid && WIFSIGNALED(status));
	{
		char cmd[1400], tmp[600];
		FILE *p;
		uint8_t *data;
		size_t len;
		char err[200];

		snprintf(cmd, sizeof(cmd), "ls -a %s | grep '^\\.take\\.y4m\\.tmp\\.'", dir);
		p = popen(cmd, "r");
		CHECK(p && fgets(tmp, sizeof(tmp), p));
		pclose(p);
		tmp[strcspn(tmp, "\n")] = '\0';
		snprintf(cmd, sizeof(cmd), "%s/%s", dir, tmp);
		CHECK(file_read_all(cmd, &data, &len) == 0);
		CHECK(cap_y4m_scan(data, len, NULL, NULL, err, sizeof(err)) == 5);
		free(data);
	}
}

static void test_replay_variants(void)
{
	struct cap_source *src;
	const struct frame *f;
	char uri[700];
	const char *path = test_data_path("video/treadmill_teenage-hooligan_320x240_420_first12.y4m");
	int64_t t0;
	uint64_t n = 0;
	struct cap_stats st;

	/* loop=1: the 13th frame is the first again, marked as a gap, timestamps still rising. */
	snprintf(uri, sizeof(uri), "file:%s?loop=1", path);
	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	int64_t last = -1;
	for (int k = 0; k < 30; k++) {
		CHECK(cap_next(src, 0, &f) == 0);
		CHECK(f->timestamp_ns > last);
		last = f->timestamp_ns;
		CHECK(((f->flags & FRAME_GAP) != 0) == (k == 12 || k == 24));
		cap_release(src, f);
	}
	cap_close(src);

	/* realtime=1 paces at 24000/1001 fps: 6 frames take about 5 periods (208 ms). */
	snprintf(uri, sizeof(uri), "file:%s?realtime=1", path);
	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	CHECK(cap_is_live(src));
	t0 = 0;
	for (int k = 0; k < 6; k++) {
		struct timespec ts;
		CHECK(cap_next(src, 1000, &f) == 0);
		clock_gettime(CLOCK_MONOTONIC, &ts);
		if (k == 0)
			t0 = ts.tv_sec * 1000000000LL + ts.tv_nsec;
		else if (k == 5)
			CHECK_NEAR((ts.tv_sec * 1000000000LL + ts.tv_nsec - t0) / 1e6, 5 * 1001 / 24.0, 40); /* scheduler slack */
		cap_release(src, f);
		n++;
	}
	/* A short timeout before the next frame is due: -EAGAIN, and the frame still comes. */
	CHECK(cap_next(src, 1, &f) == -EAGAIN);
	CHECK(cap_next(src, 1000, &f) == 0);
	cap_release(src, f);
	cap_get_stats(src, &st);
	CHECK(st.frames == n + 1);
	cap_close(src);

	/* Errors name the file. */
	CHECK(cap_open(&(struct cap_config){ .uri = "file:/nonexistent.y4m" }, &src) == -ENOENT);
	CHECK(cap_open(&(struct cap_config){ .uri = "file:x.y4m?bogus=1" }, &src) == -EINVAL);
	CHECK(cap_open(&(struct cap_config){ .uri = "nothing" }, &src) == -EINVAL);
	CHECK(cap_open(&(struct cap_config){ .uri = "gopher:x" }, &src) == -EPROTONOSUPPORT);
}

static void test_xz_clip(void)
{
	struct cap_source *src;
	const struct frame *f;
	char uri[700];
	int n = 0, err;

	if (system("xz --version >/dev/null 2>&1") != 0)
		SKIP("xz is not installed");
	snprintf(uri, sizeof(uri), "file:%s", test_data_path("video/squats_5fps_320x240_gray.y4m.xz"));
	CHECK(cap_open(&(struct cap_config){ .uri = uri }, &src) == 0);
	while ((err = cap_next(src, 0, &f)) == 0) {
		CHECK(f->width == 320 && f->height == 240);
		cap_release(src, f);
		n++;
	}
	CHECK(err == -ENODATA && n == 50);
	cap_close(src);
}

int main(void)
{
	test_headers();
	test_frame_lines();
	test_real_clips();
	test_roundtrip(false);
	test_roundtrip(true);
	test_crash();
	test_replay_variants();
	test_xz_clip();
	return 0;
}
