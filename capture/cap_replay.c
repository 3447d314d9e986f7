/* SPDX-License-Identifier: MIT */
/* cap_replay: the "file:" source, a recorded YUV4MPEG2 clip streamed frame by frame
 * (".y4m.xz" through xz -dc), optionally paced at its frame rate and looped. */
#include "capture/capture.h"

#include <errno.h>
#include <inttypes.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#define LOG_TAG "capture"
#include "capture/cap_backend.h"
#include "common/log.h"
#include "common/xalloc.h"

struct replay_source {
	struct cap_source base;
	char *path;
	bool realtime, loop, compressed;
	FILE *fp;
	pid_t child;             /* xz -dc, for .xz clips */
	uint64_t offset;         /* bytes read so far, for error messages */
	struct cap_y4m_header hdr;
	uint8_t *buf;
	struct frame frame;
	bool pending;            /* buf holds a frame not yet handed out */
	bool out;                /* the frame is lent */
	bool gap;                /* the next frame follows a loop-around */
	uint64_t index;          /* frames read (all loops) */
	int64_t period_ns;
	int64_t loop_base_ns;    /* added to timestamps after each loop */
	int64_t last_ts;
	int64_t first_ts;
	int64_t start_ns;        /* monotonic time of the first frame, for realtime pacing */
	bool started;
};

static bool has_suffix(const char *s, const char *suffix)
{
	size_t n = strlen(s), m = strlen(suffix);

	return n >= m && !strcmp(s + n - m, suffix);
}

static void close_stream(struct replay_source *s)
{
	if (s->fp)
		fclose(s->fp);
	s->fp = NULL;
	if (s->child > 0) {
		kill(s->child, SIGTERM);
		waitpid(s->child, NULL, 0);
	}
	s->child = 0;
}

static int open_stream(struct replay_source *s)
{
	int pipefd[2];

	s->offset = 0;
	if (!s->compressed) {
		s->fp = fopen(s->path, "rb");
		if (!s->fp) {
			int err = -errno;
			log_error("%s: %s", s->path, strerror(-err));
			return err;
		}
		return 0;
	}
	if (access(s->path, R_OK) != 0) {
		int err = -errno;
		log_error("%s: %s", s->path, strerror(-err));
		return err;
	}
	if (pipe(pipefd) < 0)
		return -errno;
	s->child = fork();
	if (s->child < 0) {
		int err = -errno;
		close(pipefd[0]);
		close(pipefd[1]);
		return err;
	}
	if (s->child == 0) {
		dup2(pipefd[1], STDOUT_FILENO);
		close(pipefd[0]);
		close(pipefd[1]);
		execlp("xz", "xz", "-dc", "--", s->path, (char *)NULL);
		_exit(127);
	}
	close(pipefd[1]);
	s->fp = fdopen(pipefd[0], "rb");
	return s->fp ? 0 : -errno;
}

/* Reads one '\n'-terminated line (at most cap bytes) into line. Returns its length or 0 at EOF. */
static size_t read_line(struct replay_source *s, uint8_t *line, size_t cap)
{
	size_t n = 0;
	int c;

	while (n < cap && (c = getc(s->fp)) != EOF) {
		line[n++] = (uint8_t)c;
		if (c == '\n')
			break;
	}
	return n;
}

static int read_header(struct replay_source *s)
{
	uint8_t line[4096];
	char err[200];
	size_t n = read_line(s, line, sizeof(line));
	int rc = cap_y4m_parse_header(line, n, &s->hdr, err, sizeof(err));

	if (rc == -EAGAIN)
		rc = n == 0 ? (log_error("%s: empty file", s->path), -EINVAL)
			    : (log_error("%s: byte %zu: file ends inside the stream header", s->path, n), -EINVAL);
	else if (rc < 0)
		log_error("%s: %s", s->path, err);
	s->offset = n;
	return rc;
}

static int rewind_clip(struct replay_source *s)
{
	if (!s->compressed && fseek(s->fp, (long)s->hdr.header_bytes, SEEK_SET) == 0) {
		s->offset = s->hdr.header_bytes;
		return 0;
	}
	close_stream(s);
	int err = open_stream(s);
	if (err < 0)
		return err;
	return read_header(s);
}

/* Reads the next frame into buf. Returns 0, -ENODATA at the end, or -EINVAL (logged). */
static int read_frame(struct replay_source *s)
{
	uint8_t line[4096];
	char err[200];
	size_t n, line_bytes, got;
	int64_t ts = 0;
	bool has_ts;
	int rc;

	for (int attempt = 0; attempt < 2; attempt++) {
		n = read_line(s, line, sizeof(line));
		if (n > 0)
			break;
		if (!s->loop || s->index == 0)
			return -ENODATA;
		rc = rewind_clip(s);
		if (rc < 0)
			return rc;
		s->loop_base_ns = s->last_ts + s->period_ns - s->first_ts;
		s->gap = true;
	}
	if (n == 0)
		return -ENODATA;
	rc = cap_y4m_parse_frame_line(line, n, &line_bytes, &ts, &has_ts, err, sizeof(err));
	if (rc == -EAGAIN) {
		log_warn("%s: frame %" PRIu64 ": truncated FRAME line at byte %" PRIu64 ", ignored",
			 s->path, s->index, s->offset);
		return -ENODATA;
	}
	if (rc < 0) {
		log_error("%s: frame %" PRIu64 " (byte %" PRIu64 "): %s", s->path, s->index, s->offset, err);
		return rc;
	}
	s->offset += n;
	got = fread(s->buf, 1, s->hdr.frame_bytes, s->fp);
	if (got < s->hdr.frame_bytes) {
		log_warn("%s: frame %" PRIu64 ": truncated (%zu of %zu bytes), ignored", s->path,
			 s->index, got, s->hdr.frame_bytes);
		return -ENODATA;
	}
	s->offset += got;
	/* Timestamps: the file's own (shifted to continue after each loop), or the frame rate's. */
	if (has_ts)
		ts += s->loop_base_ns;
	else
		ts = (int64_t)s->index * s->period_ns;
	if (s->index == 0)
		s->first_ts = ts;
	s->frame.timestamp_ns = ts;
	s->frame.sequence = s->index;
	s->frame.flags = s->gap ? FRAME_GAP : 0;
	s->gap = false;
	s->last_ts = ts;
	s->index++;
	return 0;
}

static void replay_close(struct cap_source *base)
{
	struct replay_source *s = (struct replay_source *)base;

	if (s->out)
		log_warn("%s: closed with a frame still out", s->path);
	close_stream(s);
	free(s->buf);
	free(s->path);
	free(s);
}

static int replay_open(const struct cap_uri *uri, struct cap_source **out)
{
	struct replay_source *s = xcalloc(1, sizeof(*s));
	int err;

	s->base.ops = &cap_replay_ops;
	s->path = xstrdup(uri->path);
	s->realtime = uri->realtime;
	s->loop = uri->loop;
	s->compressed = has_suffix(s->path, ".xz");
	err = open_stream(s);
	if (err < 0)
		goto fail;
	err = read_header(s);
	if (err < 0)
		goto fail;
	s->buf = xmalloc(s->hdr.frame_bytes);
	s->period_ns = (int64_t)(1e9 * s->hdr.fps_den / s->hdr.fps_num);
	s->frame.luma = s->buf;
	s->frame.width = s->hdr.width;
	s->frame.height = s->hdr.height;
	s->frame.stride = s->hdr.width;
	if (s->hdr.chroma == CAP_Y4M_420) {
		size_t luma = (size_t)s->hdr.width * s->hdr.height;
		s->frame.cb = s->buf + luma;
		s->frame.cr = s->frame.cb + s->hdr.chroma_width * s->hdr.chroma_height;
		s->frame.chroma_stride = s->hdr.chroma_width;
	}
	s->base.live = s->realtime;
	s->base.fps_num = s->hdr.fps_num;
	s->base.fps_den = s->hdr.fps_den;
	snprintf(s->base.description, sizeof(s->base.description), "file %s %ux%u %u/%u fps%s%s",
		 s->path, s->hdr.width, s->hdr.height, s->hdr.fps_num, s->hdr.fps_den,
		 s->realtime ? " realtime" : "", s->loop ? " loop" : "");
	*out = &s->base;
	return 0;
fail:
	replay_close(&s->base);
	return err;
}

static void sleep_until(int64_t when_ns)
{
	struct timespec ts = { .tv_sec = when_ns / 1000000000, .tv_nsec = when_ns % 1000000000 };

	while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
		;
}

static int replay_next(struct cap_source *base, int timeout_ms, const struct frame **out)
{
	struct replay_source *s = (struct replay_source *)base;
	int err;

	if (s->out) {
		log_error("%s: cap_next with a frame still out", s->path);
		return -EBUSY;
	}
	if (!s->pending) {
		err = read_frame(s);
		if (err < 0)
			return err;
		s->pending = true;
	}
	if (s->realtime) {
		int64_t now = cap_now_ns();
		int64_t due;

		if (!s->started) {
			s->start_ns = now;
			s->started = true;
		}
		due = s->start_ns + (s->frame.timestamp_ns - s->first_ts);
		if (timeout_ms >= 0 && due > now + (int64_t)timeout_ms * 1000000) {
			sleep_until(now + (int64_t)timeout_ms * 1000000);
			return -EAGAIN;
		}
		sleep_until(due);
	}
	s->pending = false;
	s->out = true;
	*out = &s->frame;
	return 0;
}

static void replay_release(struct cap_source *base, const struct frame *frame)
{
	struct replay_source *s = (struct replay_source *)base;

	(void)frame;
	s->out = false;
}

const struct cap_backend_ops cap_replay_ops = {
	.scheme = "file",
	.open = replay_open,
	.next = replay_next,
	.release = replay_release,
	.close = replay_close,
};
