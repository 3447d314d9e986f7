/* SPDX-License-Identifier: MIT */
/* pipeline: the capture, tracking and take-writing threads of mocapd.
 *
 * capture --cap_ring_push--> track ring --> tracking thread (stage, track.jsonl)
 *         \-cap_ring_push--> write ring --> writing thread  (frames.y4m)
 * The capture thread never waits: each ring drops its oldest frame when full, and the
 * drop is counted in the next frame's `dropped`, which track.jsonl records. The two
 * consumers are independent, so a slow disk never stalls tracking and a slow stage never
 * loses recorded frames. Which take a frame belongs to is decided once, by the capture
 * thread, and rides with the frame as its tag (capture_tag): the consumers never decide it
 * from the time they happen to pop the frame, so both write the same frames of a take,
 * however `start` and `stop` fall between them. Each thread stamps a heartbeat the
 * watchdog checks. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <signal.h>
#include <stdint.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common/log.h"
#include "common/xalloc.h"
#include "display/display.h"

/* A track.jsonl line: the frame's numbers, the motion, and a pose of up to a few hundred
 * channels. Made once by the tracking thread, so a line costs no allocation. */
#define TRACK_LINE_BYTES 65536

static pthread_t capture_thread, track_thread, write_thread;

int64_t now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

void exe_dir(char *buf, size_t len)
{
	ssize_t n = readlink("/proc/self/exe", buf, len - 1);
	char *slash;

	if (n <= 0) {
		snprintf(buf, len, ".");
		return;
	}
	buf[n] = 0;
	slash = strrchr(buf, '/');
	if (slash)
		*slash = 0;
}

static bool readable(const char *path)
{
	return access(path, R_OK) == 0;
}

/* The render truth file beside a replay clip (X.y4m[.xz] -> X.truth.json), "" if none: the
 * bundled clip's known poses, which start the body tracker until it initializes itself. */
static void sibling_truth(const char *uri, char *out, size_t len)
{
	char path[1100];
	const char *p = strncmp(uri, "file:", 5) ? uri : uri + 5;
	char *q;

	out[0] = 0;
	snprintf(path, sizeof(path), "%s", p);
	if ((q = strchr(path, '?')))
		*q = 0;
	if ((q = strstr(path, ".y4m")) == NULL)
		return;
	snprintf(q, sizeof(path) - (size_t)(q - path), ".truth.json");
	if (readable(path))
		snprintf(out, len, "%s", path);
}

/* The shipped skeleton (CMU 07_01's hierarchy) beside the executable or installed. */
static void shipped_skeleton(char *buf, size_t len)
{
	char dir[900];

	exe_dir(dir, sizeof(dir));
	snprintf(buf, len, "%s/../data/cmu_skeleton.bvh", dir);
	if (!readable(buf))
		snprintf(buf, len, "%s/cmu_skeleton.bvh", MOCAPD_DATADIR);
}

/* Which tracking stage runs, and with which body: `tracking` says, `auto` takes the body
 * tracker when it can be started (a skeleton and a camera/truth are configured, or the
 * source is a replay clip with its truth file beside it), else the global motion. */
static void choose_stage(struct daemon *d)
{
	const struct mocapd_config *c = &d->cfg;
	char skel[1024], truth[1100], why[400];
	bool want_body = !strcmp(c->tracking, "kinematic-chain") || !strcmp(c->tracking, "auto");

	d->have_model = false;
	if (want_body) {
		snprintf(truth, sizeof(truth), "%s", c->body_truth);
		if (!*truth && !*c->body_camera)
			sibling_truth(d->source_uri, truth, sizeof(truth));
		snprintf(skel, sizeof(skel), "%s", c->body_init);
		if (!*skel && *truth)
			shipped_skeleton(skel, sizeof(skel));
		/* Without a truth or camera file the camera is fitted to the dancer standing in
		 * body_init's first pose at the start of each take (the calibration pose), which
		 * needs calibrate's background to see the dancer. */
		struct body_options bo = { .skeleton = skel, .truth = truth, .camera = c->body_camera,
					   .restarts = true, .camera_later = *skel && !*truth && !*c->body_camera };

		if (!*skel && !*truth && !*c->body_camera) {
			snprintf(d->body_note, sizeof(d->body_note), "kinematic-chain: not configured: no initial "
				 "pose (set body_init=SKEL.bvh, the calibration pose, and calibrate; or with it "
				 "body_truth=T.json or body_camera=C.json)");
		} else if (body_model_load(&bo, &d->model, why, sizeof(why))) {
			snprintf(d->body_note, sizeof(d->body_note), "kinematic-chain: not started: %s", why);
		} else {
			d->have_model = true;
			if (!d->model.camera)
				snprintf(d->body_note, sizeof(d->body_note), "kinematic-chain: skeleton %s, camera "
					 "fitted at each take's start to the dancer in its first pose (the calibration "
					 "pose), seen against calibrate's background", skel);
			else
				snprintf(d->body_note, sizeof(d->body_note), "kinematic-chain: skeleton %s, %s %s", skel,
					 *truth ? "start poses and camera from" : "camera from",
					 *truth ? truth : c->body_camera);
		}
	} else {
		snprintf(d->body_note, sizeof(d->body_note), "no body tracking (tracking=%s)", c->tracking);
	}
	if (d->have_model)
		d->stage = &stage_kinematic_chain;
	else if (!strcmp(c->tracking, "none") || (!c->global_motion && strcmp(c->tracking, "global-motion")))
		d->stage = &stage_none;
	else
		d->stage = &stage_global_motion;
	if (d->have_model)
		log_info("tracking: %s", d->body_note);
	else if (want_body)
		log_warn("tracking: %s; tracking stage %s instead", d->body_note, d->stage->name);
	else
		log_info("tracking: stage %s", d->stage->name);
}

void pipeline_choose_source(struct daemon *d)
{
	const char *s = d->cfg.source;
	char dir[900], clip[1000];

	if (*s && strcmp(s, "auto")) {
		snprintf(d->source_uri, sizeof(d->source_uri), "%s", s);
		snprintf(d->source_why, sizeof(d->source_why), "configured");
		return;
	}
	/* The first V4L2 node that opens as a capture device. */
	for (int i = 0; i < 64; i++) {
		char uri[64];
		struct cap_source *src = NULL;
		struct stat st;

		snprintf(uri, sizeof(uri), "/dev/video%d", i);
		if (stat(uri, &st) || !S_ISCHR(st.st_mode))
			continue;
		snprintf(uri, sizeof(uri), "v4l2:/dev/video%d", i);
		struct cap_config cc = { .uri = uri };
		if (cap_open(&cc, &src) == 0) {
			cap_close(src);
			snprintf(d->source_uri, sizeof(d->source_uri), "%s", uri);
			snprintf(d->source_why, sizeof(d->source_why), "the first camera found");
			return;
		}
	}
	/* No camera: the bundled replay clip, looped at its own frame rate, from the build
	 * tree or where `make install` put it. */
	exe_dir(dir, sizeof(dir));
	const char *candidates[] = { "%s/../tests/fixtures/walk_cmu07_320x240.y4m.xz",
				     "%s/../share/mocap/fixture.y4m.xz", MOCAPD_DATADIR "/fixture.y4m.xz" };
	for (size_t i = 0; i < sizeof(candidates) / sizeof(*candidates); i++) {
		snprintf(clip, sizeof(clip), candidates[i], dir);
		if (readable(clip)) {
			char *real = realpath(clip, NULL);

			snprintf(d->source_uri, sizeof(d->source_uri), "file:%s?realtime=1&loop=1",
				 real ? real : clip);
			free(real);
			snprintf(d->source_why, sizeof(d->source_why),
				 "no camera found (/dev/video* none opened), so the bundled replay clip");
			return;
		}
	}
	snprintf(d->source_uri, sizeof(d->source_uri), "none");
	snprintf(d->source_why, sizeof(d->source_why), "no camera found and no bundled clip installed");
}

static void block_signals(void)
{
	sigset_t all;

	sigfillset(&all);
	pthread_sigmask(SIG_BLOCK, &all, NULL);
}

static void update_fps(struct daemon *d, int64_t ts_ns, int64_t *last_ts, double *avg_dt)
{
	if (*last_ts && ts_ns > *last_ts) {
		double dt = (double)(ts_ns - *last_ts) * 1e-9;

		*avg_dt = *avg_dt > 0 ? 0.9 * *avg_dt + 0.1 * dt : dt;
		atomic_store(&d->fps_milli, (unsigned)(1000.0 / *avg_dt));
	}
	*last_ts = ts_ns;
}

/* The one decision of which take a frame belongs to, made as the capture thread hands the
 * frame on (and on every idle turn, so that a `stop` with no frames coming is seen): the
 * open take's tag until the thread first sees it stopping; from then on the tag after it
 * (*after), which no consumer takes for that take. frame: a frame is handed on (counted in
 * the take's frames_captured), else an idle turn. Under mu: the main thread frees a take
 * only after both consumers are done with it, and they are not before captured_all. */
static uint64_t capture_tag(struct daemon *d, uint64_t *after, bool frame)
{
	uint64_t tag = *after;

	pthread_mutex_lock(&d->mu);
	struct take *t = d->take;
	if (t && !atomic_load(&t->captured_all)) {
		if (atomic_load(&t->stopping)) {
			*after = tag = take_tag_in(t) + 1;
			atomic_store(&t->captured_all, true);
		} else {
			tag = take_tag_in(t);
			if (frame)
				atomic_fetch_add(&t->frames_captured, 1);
		}
	}
	pthread_mutex_unlock(&d->mu);
	return tag;
}

static void *capture_main(void *arg)
{
	struct daemon *d = arg;
	struct cap_source *src = NULL;
	int last_err = 0, opened_once = 0;
	int64_t last_ts = 0, next_try = 0;
	double avg_dt = 0;
	bool gap = false;
	uint64_t after = 0;   /* the tag of frames after the last take */

	pthread_setname_np(pthread_self(), "mocap-capture");
	block_signals();
	while (!atomic_load(&d->quit)) {
		const struct frame *f;
		int err;

		atomic_store(&d->capture_beat_ns, now_ns());
		/* A `stop` seen even while no frame comes (camera lost, no source). */
		capture_tag(d, &after, false);
		if (!src) {
			if (!strcmp(d->source_uri, "none") || now_ns() < next_try) {
				usleep(50 * 1000);
				continue;
			}
			struct cap_config cc = { .uri = d->source_uri };
			err = cap_open(&cc, &src);
			if (err) {
				log_on_change(&last_err, err, "source %s: %s (retrying every second)",
					      d->source_uri, strerror(-err));
				next_try = now_ns() + 1000000000;
				continue;
			}
			last_err = 0;
			snprintf(d->source_desc, sizeof(d->source_desc), "%s", cap_describe(src));
			if (!opened_once++)
				log_info("capturing from %s", d->source_desc);
			atomic_store(&d->source_ok, true);
		}
		err = cap_next(src, 100, &f);
		if (err == -EAGAIN)
			continue;
		if (err == -ENODEV) {
			/* The camera vanished: capture keeps looking for it and the next frame
			 * carries FRAME_GAP; a take in progress records the gap and goes on. */
			log_warn("camera lost; waiting for it to come back");
			atomic_store(&d->camera_lost, true);
			atomic_fetch_add(&d->disconnects, 1);
			continue;
		}
		if (err == -ENODATA) {
			/* A clip without loop ended: start it again, as a gap. */
			cap_close(src);
			src = NULL;
			gap = true;
			continue;
		}
		if (err) {
			log_on_change(&last_err, err, "capture: %s", strerror(-err));
			cap_close(src);
			src = NULL;
			atomic_store(&d->source_ok, false);
			gap = true;
			next_try = now_ns() + 1000000000;
			continue;
		}
		if (atomic_exchange(&d->camera_lost, false))
			log_info("camera back");
		struct frame copy = *f;
		copy.tag = capture_tag(d, &after, true);
		if (gap)
			copy.flags |= FRAME_GAP;
		gap = false;
		if (copy.flags & FRAME_GAP) {
			atomic_fetch_add(&d->gaps, 1);
			atomic_store(&d->last_gap_ts, copy.timestamp_ns);
		}
		atomic_fetch_add(&d->frames, 1);
		atomic_fetch_add(&d->dropped, copy.dropped);
		update_fps(d, copy.timestamp_ns, &last_ts, &avg_dt);
		/* When the frame left capture: the tracking thread's latency is measured from here
		 * (a replay clip's timestamps are its own timeline, not the clock). */
		atomic_store(&d->arrival_ns[copy.sequence & 255], now_ns());
		/* The window's copy: a pointer swap, never a wait for the view. */
		if (d->live)
			disp_live_put_frame(d->live, &copy);
		if (cap_ring_push(d->track_ring, &copy) || cap_ring_push(d->write_ring, &copy))
			log_on_change(&last_err, -EOVERFLOW, "frame %ux%u is larger than max_size %ux%u",
				      copy.width, copy.height, d->cfg.max_width, d->cfg.max_height);
		cap_release(src, f);
	}
	cap_close(src);
	cap_ring_close_producer(d->track_ring);
	cap_ring_close_producer(d->write_ring);
	return NULL;
}

/* The take a consumer (track or write thread) follows: the current one, unless this
 * thread is already done with it (done_off: its *_done flag). A take seen here is alive:
 * the main thread frees it only after both threads are done. */
static struct take *current_take(struct daemon *d, size_t done_off)
{
	pthread_mutex_lock(&d->mu);
	struct take *t = d->take;
	if (t && atomic_load((atomic_bool *)((char *)t + done_off)))
		t = NULL;
	pthread_mutex_unlock(&d->mu);
	return t;
}

/* Pops the next frame for a consumer following *take (NULL: none yet) and says where that
 * frame stands: returns 0 with *f set, or -EAGAIN / -EPIPE as cap_ring_pop. *close_take is
 * set when the consumer must close *take before anything else: no frame of it can still
 * come, because a frame tagged after it was popped, or the ring was empty although the
 * capture thread had already tagged the take's last frame (read before the pop, so every
 * tagged frame was queued before the ring was looked at). *in_take says the popped frame is
 * the take's (after *take is picked up, if it started while the thread waited). */
static int pop_for_take(struct daemon *d, struct cap_ring *ring, size_t done_off, struct take **take,
			const struct frame **f, bool *close_take, bool *in_take)
{
	if (!*take)
		*take = current_take(d, done_off);
	bool all = *take && atomic_load(&(*take)->captured_all);
	int err = cap_ring_pop(ring, 20, f);

	*close_take = *in_take = false;
	if (err) {
		*close_take = *take && all && err == -EAGAIN;
		return err;
	}
	if (!*take)
		*take = current_take(d, done_off);
	if (*take) {
		*close_take = (*f)->tag > take_tag_in(*take);
		*in_take = (*f)->tag == take_tag_in(*take);
	}
	return 0;
}

static void ack(struct daemon *d, atomic_bool *flag)
{
	pthread_mutex_lock(&d->mu);
	atomic_store(flag, true);
	pthread_cond_broadcast(&d->cond);
	pthread_mutex_unlock(&d->mu);
}

static void take_fail(struct take *t, int err, const char *what)
{
	int zero = 0;

	atomic_store(what[0] == 't' ? &t->track_failed : &t->frames_failed, true);
	if (atomic_compare_exchange_strong(&t->error, &zero, err)) {
		snprintf(t->error_what, sizeof(t->error_what), "%s", what);
		log_error("take %s: writing %s: %s; recording stopped, what was written is kept",
			  t->name, what, strerror(-err));
	}
}

struct track_file {
	struct take *take;        /* the take the file belongs to */
	FILE *fp;
	int64_t first_ts;
};

static void track_close(struct daemon *d, struct track_file *tf)
{
	if (tf->fp) {
		if (fflush(tf->fp) || fsync(fileno(tf->fp)))
			take_fail(tf->take, -errno, "track.jsonl");
		fclose(tf->fp);
		tf->fp = NULL;
	}
	ack(d, &tf->take->track_done);
	tf->take = NULL;
}

/* Appends "%.6g" values to line at n (bounded); returns the new length. */
static int put_values(char *line, int n, size_t size, const double *v, int count)
{
	for (int k = 0; k < count && (size_t)n + 32 < size; k++)
		n += snprintf(line + n, size - (size_t)n, "%s%.6g", k ? "," : "", v[k]);
	return n;
}

/* src without the characters a JSON string cannot hold as they are. */
static void json_chars(const char *src, char *out, size_t len)
{
	size_t o = 0;

	for (; *src && o + 1 < len; src++)
		if (*src != '"' && *src != '\\' && (unsigned char)*src >= 0x20)
			out[o++] = *src;
	out[o] = 0;
}

/* The body stage's background for a take (body_background): calibrate's model when asked
 * for, or under auto when one is stored; a flat level when given, or under auto for the
 * bundled clip (rendered on a flat 90); else none. note says which, for the log. */
static void stage_background(struct daemon *d, struct stage_config *sc, char *dir, size_t dir_len,
			     char *note, size_t note_len)
{
	const char *v = d->cfg.body_background;
	double level = -1;
	char pgm[1200];

	sc->bg_dir = NULL;
	sc->bg_flat = -1;
	sc->note = note, sc->note_len = note_len;
	snprintf(note, note_len, "none");
	snprintf(dir, dir_len, "%s/.calibration", d->cfg.takes);
	snprintf(pgm, sizeof(pgm), "%s/background.pgm", dir);
	body_background_parse(v, &level);
	if (!strcmp(v, "calibration") || (!strcmp(v, "auto") && readable(pgm))) {
		if (readable(pgm))
			sc->bg_dir = dir;
		else
			snprintf(note, note_len, "none: body_background=calibration, but no calibration is stored "
				 "(%s)", pgm);
	} else if (level >= 0) {
		sc->bg_flat = level;
	} else if (!strcmp(v, "auto") && strstr(d->source_why, "bundled replay clip")) {
		sc->bg_flat = 90;
	}
}

static void track_line(struct daemon *d, struct track_file *tf, const struct frame *f,
		       const struct stage_result *r, bool stage_ok, bool gap, char *line, int64_t lat_us,
		       int n_channels)
{
	struct take *t = tf->take;
	const size_t size = TRACK_LINE_BYTES;
	int n;

	if (!tf->fp) {
		char path[2100];

		snprintf(path, sizeof(path), "%s/track.jsonl", t->dir);
		tf->fp = fopen(path, "ae");
		if (!tf->fp) {
			take_fail(t, -errno, "track.jsonl");
			return;
		}
		tf->first_ts = f->timestamp_ns;
		char bg[420];

		pthread_mutex_lock(&d->mu);
		json_chars(d->bg_note, bg, sizeof(bg));
		pthread_mutex_unlock(&d->mu);
		/* The header line says what the lines mean, so recovery needs nothing else. */
		fprintf(tf->fp, "{\"header\":{\"version\":1,\"take\":\"%s\",\"source\":\"%s\","
			"\"width\":%u,\"height\":%u,\"fps\":%.3f,\"stage\":\"%s\",\"body\":%s,"
			"\"start_wall\":%" PRId64 ",\"background\":\"%s\"}}\n", t->name, d->source_uri, f->width,
			f->height, atomic_load(&d->fps_milli) / 1000.0, d->stage->name,
			d->stage->body ? "true" : "false", t->start_wall_s, bg);
	}
	n = snprintf(line, size, "{\"t\":%.6f,\"ts_ns\":%" PRId64 ",\"seq\":%" PRIu64
		     ",\"dropped\":%" PRIu32 "%s", (double)(f->timestamp_ns - tf->first_ts) * 1e-9,
		     f->timestamp_ns, f->sequence, f->dropped, gap ? ",\"gap\":true" : "");
	if (stage_ok && r->have_motion)
		n += snprintf(line + n, size - (size_t)n,
			      ",\"motion\":{\"phi\":[%.6g,%.6g,%.6g,%.6g,%.4f,%.4f],\"status\":\"%s\","
			      "\"rms\":%.3f}", r->phi[0], r->phi[1], r->phi[2], r->phi[3], r->phi[4],
			      r->phi[5], r->motion_status, r->rms_residual);
	if (stage_ok && r->have_pose && n_channels > 0) {
		n += snprintf(line + n, size - (size_t)n, ",\"pose\":{\"status\":\"%s\",\"q\":%.3f,"
			      "\"iter\":%u,\"rms\":%.3f,\"lat_us\":%" PRId64 ",\"ch\":[", r->pose_status,
			      r->quality, r->iterations, r->pose_rms, lat_us);
		n = put_values(line, n, size, r->pose, n_channels);
		n += snprintf(line + n, size - (size_t)n, "]");
		if (r->have_iou)
			n += snprintf(line + n, size - (size_t)n, ",\"iou\":%.3f,\"lost\":%s,\"recovered\":%s",
				      r->iou, r->lost ? "true" : "false", r->recovered ? "true" : "false");
		n += snprintf(line + n, size - (size_t)n, "}");
	}
	n += snprintf(line + n, size - (size_t)n, "}\n");
	/* One write per line and a flush, so a crash loses at most the line being written. */
	if (fputs(line, tf->fp) < 0 || fflush(tf->fp)) {
		take_fail(t, -errno, "track.jsonl");
		fclose(tf->fp);
		tf->fp = NULL;
		return;
	}
	atomic_fetch_add(&t->frames_tracked, 1);
	atomic_fetch_add(&t->dropped, f->dropped);
	if (gap)
		atomic_fetch_add(&t->gaps, 1);
}

/* The model drawn over the camera frame: a segment from every joint to its parent, and
 * the joints, coloured by the fit's quality. */
static void make_overlay(const struct mo_motion *sk, const struct stage_result *r, struct disp_overlay *o)
{
	float q = r->quality >= 0 ? (float)r->quality : 0.5f;

	o->n_segments = o->n_points = 0;
	if (!r->joints_2d)
		return;
	for (int j = 0; j < sk->n_joints; j++) {
		int p = sk->joints[j].parent;

		if (p >= 0 && o->n_segments < DISP_MAX_OVERLAY)
			o->segments[o->n_segments++] = (struct disp_segment){
				{ r->joints_2d[p][0], r->joints_2d[p][1] },
				{ r->joints_2d[j][0], r->joints_2d[j][1] }, 0, q };
		if (o->n_points < DISP_MAX_OVERLAY)
			o->points[o->n_points++] = (struct disp_point){
				{ r->joints_2d[j][0], r->joints_2d[j][1] }, 0, q };
	}
}

static void *track_main(void *arg)
{
	struct daemon *d = arg;
	struct track_file tf = { 0 };
	void *state = NULL;
	unsigned sw = 0, sh = 0;
	int64_t prev_ts = INT64_MIN;
	char *line = xmalloc(TRACK_LINE_BYTES);
	struct disp_overlay *overlay = xcalloc(1, sizeof(*overlay));  /* the window's, made once */
	int create_err = 0;

	pthread_setname_np(pthread_self(), "mocap-track");
	block_signals();
	for (;;) {
		const struct frame *f = NULL;
		struct take *was = tf.take;
		bool close_take, in_take;
		int err;

		atomic_store(&d->track_beat_ns, now_ns());
		err = pop_for_take(d, d->track_ring, offsetof(struct take, track_done), &tf.take, &f,
				   &close_take, &in_take);
		/* The frame that closed a take is never the next one's: that one starts only
		 * after this thread acknowledged this one. */
		if (close_take)
			track_close(d, &tf);
		if (tf.take && tf.take != was) {
			/* A new take gets a new stage: the background may have changed (a
			 * calibration since the last take). Made on its first frame. */
			d->stage->destroy(state);
			state = NULL;
		}
		if (err == -EPIPE)
			break;
		if (err)
			continue;
		calib_frame(d, f);
		struct stage_result r = { .quality = -1 };
		bool ok = false;
		/* The frame that carried FRAME_GAP may have been dropped from the ring: the
		 * capture thread's note of the last gap says whether one came since prev_ts. */
		int64_t g = atomic_load(&d->last_gap_ts);
		bool gap = (f->flags & FRAME_GAP) || (g > prev_ts && g <= f->timestamp_ns);
		prev_ts = f->timestamp_ns;
		/* Tracking runs on the take's frames (the stage is per take, and idle costs nothing). */
		if (in_take) {
			if (!state || f->width != sw || f->height != sh) {
				struct stage_config sc = { .width = f->width, .height = f->height,
							   .model = d->have_model ? &d->model : NULL };
				char bg_dir[1100], note[400];

				stage_background(d, &sc, bg_dir, sizeof(bg_dir), note, sizeof(note));

				d->stage->destroy(state);
				state = NULL;
				sw = f->width, sh = f->height;
				err = d->stage->create(&sc, &state);
				if (err) {
					state = NULL;
					log_on_change(&create_err, err, "tracking stage %s on %ux%u frames: %s%s%s",
						      d->stage->name, sw, sh, strerror(-err),
						      d->stage->body ? "; body tracking background: " : "",
						      d->stage->body ? note : "");
				} else if (d->stage->body) {
					log_info("take %s: body tracking background: %s", tf.take->name, note);
				}
				pthread_mutex_lock(&d->mu);
				snprintf(d->bg_note, sizeof(d->bg_note), "%s", d->stage->body ? note : "");
				pthread_mutex_unlock(&d->mu);
				/* For meta.json and the process step's re-track (read after track_done). */
				tf.take->bg_known = d->stage->body;
				snprintf(tf.take->bg_dir, sizeof(tf.take->bg_dir), "%s", sc.bg_dir ? sc.bg_dir : "");
				tf.take->bg_flat = sc.bg_flat;
				snprintf(tf.take->bg_note, sizeof(tf.take->bg_note), "%s", note);
			}
			ok = state && d->stage->frame(state, f, &r) == 0;
			/* The first pose's camera, for the process step's solve when the camera was
			 * fitted (the worker reads it after track_done). */
			if (ok && r.have_pose && r.camera && !tf.take->have_cam0) {
				tf.take->cam0 = *r.camera;
				tf.take->have_cam0 = true;
			}
			int64_t lat_us = (now_ns() - atomic_load(&d->arrival_ns[f->sequence & 255])) / 1000;
			if (ok && r.have_pose) {
				atomic_store(&d->latency_us, lat_us);
				if (d->live) {
					const struct mo_motion *sk = d->stage->skeleton(state);

					make_overlay(sk, &r, overlay);
					disp_live_put_pose(d->live, sk, r.pose, r.joints_2d ? overlay : NULL,
							   f->timestamp_ns);
				}
			}
			if (!atomic_load(&tf.take->track_failed))
				track_line(d, &tf, f, &r, ok, gap, line, lat_us,
					   ok && r.have_pose ? d->stage->skeleton(state)->n_channels : 0);
			/* With a background the overlap with the silhouette says more about the
			 * fit than the share of well-matched pixels does. */
			double q = ok && r.have_iou ? r.iou : r.quality;
			atomic_store(&d->quality_milli, ok && q >= 0 ? (int)(q * 1000) : -1);
			if (ok && r.lost)
				atomic_fetch_add(&tf.take->lost, 1);
			if (ok && r.recovered)
				atomic_fetch_add(&tf.take->recovered, 1);
		}
		cap_ring_release(d->track_ring, f);
	}
	if (tf.take)
		track_close(d, &tf);
	if (state)
		d->stage->destroy(state);
	free(line);
	free(overlay);
	return NULL;
}

struct write_file {
	struct take *take;
	struct cap_y4m_writer *w;
};

/* After a write error the writer's close would drop its temporary file; keep it under a
 * second name (a hard link needs no space), and the process step cuts it after its last
 * whole frame, exactly as after a crash. */
static void keep_partial_frames(const char *dir)
{
	DIR *dh = opendir(dir);
	struct dirent *e;

	if (!dh)
		return;
	while ((e = readdir(dh)))
		if (!strncmp(e->d_name, ".frames.y4m.tmp.", 16) && strcmp(e->d_name, ".frames.y4m.tmp.kept")) {
			char from[2400], to[2400];

			snprintf(from, sizeof(from), "%s/%s", dir, e->d_name);
			snprintf(to, sizeof(to), "%s/.frames.y4m.tmp.kept", dir);
			if (link(from, to))
				log_warn("%s: cannot keep the frames written: %s", from, strerror(errno));
			break;
		}
	closedir(dh);
}

static void write_close(struct daemon *d, struct write_file *wf)
{
	if (wf->w) {
		if (atomic_load(&wf->take->frames_failed)) {
			keep_partial_frames(wf->take->dir);
			cap_y4m_writer_abort(wf->w);
		} else {
			int err = cap_y4m_writer_close(wf->w);

			if (err)
				take_fail(wf->take, err, "frames.y4m");
		}
		wf->w = NULL;
	}
	ack(d, &wf->take->write_done);
	wf->take = NULL;
}

static void *write_main(void *arg)
{
	struct daemon *d = arg;
	struct write_file wf = { 0 };

	pthread_setname_np(pthread_self(), "mocap-write");
	block_signals();
	for (;;) {
		const struct frame *f = NULL;
		bool close_take, in_take;
		int err;

		atomic_store(&d->write_beat_ns, now_ns());
		err = pop_for_take(d, d->write_ring, offsetof(struct take, write_done), &wf.take, &f,
				   &close_take, &in_take);
		if (close_take)   /* as in track_main: the frame is not the next take's */
			write_close(d, &wf);
		if (err == -EPIPE)
			break;
		if (err)
			continue;
		if (in_take && d->cfg.record_frames && !atomic_load(&wf.take->frames_failed)) {
			if (!wf.w) {
				char path[2100];
				unsigned fps = atomic_load(&d->fps_milli);
				struct cap_y4m_writer_config wc = {
					.width = f->width, .height = f->height,
					.fps_num = fps ? fps : 30000, .fps_den = 1000, .timestamps = true,
				};

				snprintf(path, sizeof(path), "%s/frames.y4m", wf.take->dir);
				err = cap_y4m_writer_open(path, &wc, &wf.w);
				if (err)
					take_fail(wf.take, err, "frames.y4m");
				wf.take->width = f->width, wf.take->height = f->height;
			}
			if (wf.w && !atomic_load(&wf.take->frames_failed)) {
				err = cap_y4m_writer_write(wf.w, f);
				if (err)
					take_fail(wf.take, err, "frames.y4m");
				else
					atomic_fetch_add(&wf.take->frames_written, 1);
			}
		}
		cap_ring_release(d->write_ring, f);
	}
	if (wf.take)
		write_close(d, &wf);
	return NULL;
}

int pipeline_start(struct daemon *d)
{
	d->track_ring = cap_ring_create(d->cfg.ring_frames, d->cfg.max_width, d->cfg.max_height, false);
	/* The writer gets more slack: a disk hiccup should cost no recorded frame. */
	d->write_ring = cap_ring_create(d->cfg.ring_frames * 4, d->cfg.max_width, d->cfg.max_height, false);
	choose_stage(d);
	atomic_store(&d->capture_beat_ns, now_ns());
	atomic_store(&d->track_beat_ns, now_ns());
	atomic_store(&d->write_beat_ns, now_ns());
	if (pthread_create(&capture_thread, NULL, capture_main, d) ||
	    pthread_create(&track_thread, NULL, track_main, d) ||
	    pthread_create(&write_thread, NULL, write_main, d)) {
		log_error("cannot start the pipeline threads");
		return -EAGAIN;
	}
	return 0;
}

void pipeline_stop(struct daemon *d)
{
	atomic_store(&d->quit, true);
	pthread_join(capture_thread, NULL);
	pthread_join(track_thread, NULL);
	pthread_join(write_thread, NULL);
	cap_ring_destroy(d->track_ring);
	cap_ring_destroy(d->write_ring);
	/* The model stays: the texture worker's process step uses it until jobs_stop. */
}

void pipeline_release_model(struct daemon *d)
{
	if (d->have_model)
		body_model_destroy(&d->model);
	d->have_model = false;
}
