/* SPDX-License-Identifier: MIT */
/* mocap record: frames from a source to a Y4M file, with a progress line and a summary.
 *
 * A capture thread pulls frames from the source and pushes them into a cap_ring; the main
 * thread writes them. A slow disk therefore drops frames (counted) instead of stalling the
 * camera's buffer queue. The output appears under its name only when the recording ends
 * normally (including Ctrl-C); before that it is a temporary file beside it. */
#include "cli/cli.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "capture/capture.h"

static atomic_bool stop_requested;

static void on_signal(int sig)
{
	(void)sig;
	atomic_store(&stop_requested, true);
}

static void usage(FILE *out)
{
	fprintf(out,
		"usage: mocap record --source URI (--seconds S | --frames N) [options] -o F.y4m\n\n"
		"Records frames from a camera or a clip to a YUV4MPEG2 file (mono, or 4:2:0 with\n"
		"--color), with each frame's capture time as 'FRAME Xts=<ns>'.\n\n"
		"  --source URI        v4l2:/dev/video0?size=640x480&fps=30&format=mjpeg|yuyv|grey,\n"
		"                      file:take.y4m[?realtime=1&loop=1], libcamera:<id>\n"
		"  --seconds S         wall-clock duration (camera gaps included)\n"
		"  --frames N          stop after N good frames\n"
		"  --lock-exposure     lock auto exposure and white balance once they settle\n"
		"  --control NAME=V    set a camera control first (repeatable), e.g. power_line_frequency=1\n"
		"  --color             write 4:2:0 (chroma from the source, or neutral)\n"
		"  -o, --output F.y4m  the recording ('-' for stdout)\n\n"
		"The summary gives frames, dropped, skipped corrupt, error buffers, gaps and the\n"
		"frame rate measured from the timestamps. Losing the camera for a while is not an\n"
		"error: the recording goes on when it returns.\n");
}

struct capture_thread {
	struct cap_source *src;
	struct cap_ring *ring;
	bool live;
	atomic_bool done;       /* the thread ended (source ended or failed) */
	atomic_int error;       /* a negative errno if it failed */
	atomic_uint gaps;       /* times the camera went away */
};

static void *capture_main(void *arg)
{
	struct capture_thread *ct = arg;

	while (!atomic_load(&stop_requested)) {
		const struct frame *f;
		int err = cap_next(ct->src, 100, &f);

		if (err == 0) {
			/* A camera never waits for the writer; a clip read at full speed does. */
			if (ct->live)
				cap_ring_push(ct->ring, f);
			else
				while (cap_ring_push_wait(ct->ring, f, 100) == -EAGAIN &&
				       !atomic_load(&stop_requested))
					;
			cap_release(ct->src, f);
		} else if (err == -ENODEV) {
			atomic_fetch_add(&ct->gaps, 1);
		} else if (err == -ENODATA) {
			break;
		} else if (err != -EAGAIN) {
			atomic_store(&ct->error, err);
			break;
		}
	}
	atomic_store(&ct->done, true);
	cap_ring_close_producer(ct->ring);
	return NULL;
}

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

struct options {
	const char *source, *output;
	double seconds;
	long frames;
	bool lock, color;
	char controls[512];
};

static int parse_args(int argc, char **argv, struct options *o)
{
	for (int i = 1; i < argc; i++) {
		const char *a = argv[i];
		const char *v = i + 1 < argc ? argv[i + 1] : NULL;

		if (!strcmp(a, "--lock-exposure")) {
			o->lock = true;
			continue;
		}
		if (!strcmp(a, "--color")) {
			o->color = true;
			continue;
		}
		if (!v)
			return cli_usage_error("record", "unknown option or missing value: '%s' (mocap record --help)", a);
		if (!strcmp(a, "--source"))
			o->source = v;
		else if (!strcmp(a, "-o") || !strcmp(a, "--output"))
			o->output = v;
		else if (!strcmp(a, "--seconds")) {
			if (cli_parse_double(a, v, &o->seconds) < 0 || o->seconds <= 0)
				return cli_usage_error("record", "--seconds must be a positive number");
		} else if (!strcmp(a, "--frames")) {
			if (cli_parse_long(a, v, 1, 100000000, &o->frames) < 0)
				return 2;
		} else if (!strcmp(a, "--control")) {
			size_t n = strlen(o->controls);
			if (!strchr(v, '=') || n + strlen(v) + 2 > sizeof(o->controls))
				return cli_usage_error("record", "--control expects NAME=VALUE, got '%s'", v);
			snprintf(o->controls + n, sizeof(o->controls) - n, "%s%s", n ? "," : "", v);
		} else
			return cli_usage_error("record", "unknown option '%s' (mocap record --help)", a);
		i++;
	}
	if (!o->source)
		return cli_usage_error("record", "--source URI is required");
	if (!o->output)
		return cli_usage_error("record", "-o F.y4m is required");
	if ((o->seconds > 0) == (o->frames > 0))
		return cli_usage_error("record", "give exactly one of --seconds S or --frames N");
	return 0;
}

struct tally {
	uint64_t written, first_ts, last_ts;
	bool have_ts;
	uint64_t ring_dropped;
};

static void print_summary(const struct options *o, const struct cap_stats *st, const struct tally *t,
			  unsigned gaps, double elapsed)
{
	double span = t->written > 1 ? (double)(t->last_ts - t->first_ts) * 1e-9 : 0;

	fprintf(stderr,
		"recorded %" PRIu64 " frames to %s in %.1f s: dropped %" PRIu64 ", skipped corrupt %" PRIu64
		", error buffers %" PRIu64 ", gaps %u, fps measured %.2f\n",
		t->written, o->output, elapsed, st->dropped + t->ring_dropped, st->corrupt, st->error_buffers,
		gaps, span > 0 ? (double)(t->written - 1) / span : 0.0);
}

static int record(const struct options *o)
{
	struct cap_config cfg = { .uri = o->source, .lock_exposure = o->lock,
				  .controls = o->controls[0] ? o->controls : NULL };
	struct capture_thread ct = { 0 };
	struct cap_y4m_writer *w = NULL;
	struct cap_stats st;
	struct tally t = { 0 };
	const struct frame *f;
	pthread_t thread;
	double start = now_s(), last_progress = 0;
	bool tty = isatty(STDERR_FILENO);
	int err, status = 0;
	unsigned num, den, width, height;

	err = cap_open(&cfg, &ct.src);
	if (err < 0) {
		fprintf(stderr, "mocap record: cannot open %s: %s\n", o->source, strerror(-err));
		return 1;
	}
	/* The first frame fixes the recording's size and the ring's. */
	do
		err = cap_next(ct.src, 200, &f);
	while (err == -EAGAIN && !atomic_load(&stop_requested) &&
	       (o->seconds <= 0 || now_s() - start < o->seconds) && now_s() - start < 10);
	if (err < 0) {
		fprintf(stderr, "mocap record: %s: no frame: %s\n", o->source,
			err == -EAGAIN ? "timed out" : strerror(-err));
		cap_close(ct.src);
		return 1;
	}
	cap_frame_rate(ct.src, &num, &den);
	{
		struct cap_y4m_writer_config wc = { .width = f->width, .height = f->height, .fps_num = num,
						    .fps_den = den, .color = o->color, .timestamps = true };
		err = cap_y4m_writer_open(o->output, &wc, &w);
	}
	if (err < 0) {
		cap_release(ct.src, f);
		cap_close(ct.src);
		return 1;
	}
	width = f->width;
	height = f->height;
	ct.ring = cap_ring_create(8, f->width, f->height, o->color);
	ct.live = cap_is_live(ct.src);
	cap_ring_push(ct.ring, f);
	cap_release(ct.src, f);
	if (pthread_create(&thread, NULL, capture_main, &ct) != 0) {
		fprintf(stderr, "mocap record: cannot start the capture thread\n");
		cap_y4m_writer_abort(w);
		cap_ring_destroy(ct.ring);
		cap_close(ct.src);
		return 1;
	}
	for (;;) {
		double now = now_s();

		if (o->seconds > 0 && now - start >= o->seconds)
			break;
		if (o->frames > 0 && t.written >= (uint64_t)o->frames)
			break;
		if (atomic_load(&stop_requested))
			break;
		err = cap_ring_pop(ct.ring, 100, &f);
		if (err == -EPIPE)
			break;
		if (err == 0) {
			if (f->width != width || f->height != height) {
				/* A camera that came back in another mode: not this recording's size. */
				fprintf(stderr, "mocap record: skipping a %ux%u frame (recording is %ux%u)\n",
					f->width, f->height, width, height);
				cap_ring_release(ct.ring, f);
				continue;
			}
			if (cap_y4m_writer_write(w, f) < 0) {
				cap_ring_release(ct.ring, f);
				status = 1;
				break;
			}
			if (!t.have_ts)
				t.first_ts = (uint64_t)f->timestamp_ns;
			t.have_ts = true;
			t.last_ts = (uint64_t)f->timestamp_ns;
			t.written++;
			cap_ring_release(ct.ring, f);
		}
		if (tty && now - last_progress >= 0.5) {
			cap_get_stats(ct.src, &st);
			fprintf(stderr, "\r%8" PRIu64 " frames %6.1f s  dropped %" PRIu64 "  corrupt %" PRIu64
				"  gaps %u ", t.written, now - start, st.dropped + cap_ring_dropped(ct.ring),
				st.corrupt, atomic_load(&ct.gaps));
			last_progress = now;
		}
	}
	atomic_store(&stop_requested, true);
	pthread_join(thread, NULL);
	if (tty)
		fputc('\n', stderr);
	if (atomic_load(&ct.error) < 0 && status == 0) {
		fprintf(stderr, "mocap record: %s: %s\n", o->source, strerror(-atomic_load(&ct.error)));
		status = 1;
	}
	cap_get_stats(ct.src, &st);
	t.ring_dropped = cap_ring_dropped(ct.ring);
	if (status == 0 && cap_y4m_writer_close(w) < 0)
		status = 1;
	else if (status != 0)
		cap_y4m_writer_abort(w);
	if (status == 0)
		print_summary(o, &st, &t, atomic_load(&ct.gaps), now_s() - start);
	cap_ring_destroy(ct.ring);
	cap_close(ct.src);
	return status;
}

int cmd_record(int argc, char **argv)
{
	struct options o = { 0 };
	struct sigaction sa = { .sa_handler = on_signal };
	int err;

	if (cli_wants_help(argc, argv)) {
		usage(stdout);
		return 0;
	}
	err = parse_args(argc, argv, &o);
	if (err)
		return err;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	return record(&o);
}
