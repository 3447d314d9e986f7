/* SPDX-License-Identifier: MIT */
/* mocapd: the appliance. Design:
 *  - main thread: configuration, signals (signalfd: SIGTERM/SIGINT stop, SIGHUP reloads),
 *    the control socket (a poll loop over the listener and up to MAX_CLIENTS clients),
 *    take start/stop, and systemd notification (READY, STATUS, WATCHDOG);
 *  - capture, track and write threads (pipeline.c), the texture worker (jobs.c).
 * Every thread but main blocks all signals. A take in progress at SIGTERM is stopped and
 * processed like any other before the daemon exits. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <grp.h>
#include <inttypes.h>
#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/un.h>
#include <systemd/sd-daemon.h>
#include <time.h>
#include <unistd.h>

#include "common/log.h"
#include "common/xalloc.h"
#include "display/display.h"

#define MAX_CLIENTS 32
#define MAX_LINE 256          /* a command longer than this is refused */

struct client {
	int fd;
	char buf[MAX_LINE + 2];
	size_t len;
	bool overflow;            /* discarding the rest of an oversized line */
};

static const char usage_text[] =
	"usage: mocapd [--config FILE] [--source URI] [--takes DIR] [--control PATH] [--headless]\n"
	"              [--KEY=VALUE ...]\n"
	"The motion-capture appliance: captures, records takes, tracks, textures. Driven over\n"
	"the control socket by mocapctl. Every key of the configuration file (default\n"
	"/etc/mocapd.conf, INI, keys at the top or under [mocapd]) is also a flag:\n"
	"  source=auto|URI       auto: the first camera, else the bundled replay clip\n"
	"  takes=DIR             where take directories go (/var/lib/mocapd/takes)\n"
	"  control=PATH          control socket (/run/mocapd/control), mode 0660\n"
	"  control_group=NAME    group of the control socket\n"
	"  headless=yes|no       no preview window\n"
	"  record_frames=yes|no  frames.y4m in each take (yes)\n"
	"  global_motion=yes|no  per-frame global image motion when no body is tracked (yes)\n"
	"  tracking=auto|kinematic-chain|global-motion|none   the tracking stage (auto: the\n"
	"                        body tracker when it can start, else the global motion)\n"
	"  body_init=SKEL.bvh    skeleton of the body to track (default with a truth: the shipped one)\n"
	"  body_truth=T.json     render truth: camera, and the start pose of every clip frame\n"
	"                        (a replay clip's X.truth.json beside it is used by itself)\n"
	"  body_camera=C.json    camera only; the start pose is frame 0 of body_init\n"
	"  body_background=auto|calibration|flat:LEVEL|none   the empty scene the body tracker\n"
	"                        holds the model's outline to (drift control, lost frames);\n"
	"                        auto: calibrate's model if stored, else flat:90 for the\n"
	"                        bundled clip (its render's background), else none\n"
	"  calibrate_frames=N    empty-scene frames in calibrate's background model (30)\n"
	"  solve_frames=N        after a take: the skeleton solved on its first N frames (from\n"
	"                        frames.y4m), the take re-tracked with it into take.bvh (30;\n"
	"                        0: take.bvh is the live track)\n"
	"  retrack_always=yes|no the re-track replaces the live take.bvh even when it fits the\n"
	"                        silhouette worse (mean IoU) than the live track did (no)\n"
	"  retrack_threads=N     the re-track as up to N segments at once, split where the\n"
	"                        take has a gap (it restarts there anyway; 2; 1-8)\n"
	"  solve_method=planar|chain  the skeleton solve: the planar factorization (planar,\n"
	"                        the default: 30 frames in tens of ms) or through the tracker's\n"
	"                        chain, a bone-length search on the silhouette fit (chain: 3D,\n"
	"                        but each step tracks the frames again: seconds per take)\n"
	"  preview_images=yes|no preview-1..3.png in each textured take (yes)\n"
	"  sketch=FILE.bvh       sketch to texture takes with (the shipped default sketch)\n"
	"  match=, texture=, synthesize=   channel selections for texturing (see mocap texture)\n"
	"  paths=P               textured results per take (3)\n"
	"  max_size=WxH          largest frame (1280x720); ring_frames=N (8)\n"
	"  watchdog_stale_s=S    a pipeline thread silent this long stops WATCHDOG=1 (5)\n"
	"SIGHUP reloads the file (sketch and texturing keys apply at once, the rest at restart).\n";

void default_sketch_path(char *buf, size_t len)
{
	char dir[1024];

	exe_dir(dir, sizeof(dir));
	snprintf(buf, len, "%s/default_sketch.bvh", dir);
	if (access(buf, R_OK))
		snprintf(buf, len, "%s/default_sketch.bvh", MOCAPD_DATADIR);
}

static int apply_args(struct mocapd_config *cfg, int argc, char **argv, bool quiet)
{
	for (int i = 1; i < argc; i++) {
		char key[64], err[200];
		const char *a = argv[i], *val, *eq;

		if (strncmp(a, "--", 2)) {
			if (!quiet)
				fprintf(stderr, "mocapd: unexpected argument '%s' (see --help)\n", a);
			return -EINVAL;
		}
		a += 2;
		eq = strchr(a, '=');
		snprintf(key, sizeof(key), "%.*s", eq ? (int)(eq - a) : (int)strlen(a), a);
		if (!strcmp(key, "headless") && !eq) {
			val = "yes";
		} else if (!strcmp(key, "config")) {
			i += !eq;
			continue;
		} else if (eq) {
			val = eq + 1;
		} else if (i + 1 < argc) {
			val = argv[++i];
		} else {
			fprintf(stderr, "mocapd: --%s needs a value\n", key);
			return -EINVAL;
		}
		if (config_set(cfg, key, val, err, sizeof(err))) {
			if (!quiet)
				fprintf(stderr, "mocapd: --%s\n", err);
			return -EINVAL;
		}
	}
	return 0;
}

static const char *find_config(int argc, char **argv)
{
	for (int i = 1; i < argc; i++) {
		if (!strncmp(argv[i], "--config=", 9))
			return argv[i] + 9;
		if (!strcmp(argv[i], "--config") && i + 1 < argc)
			return argv[i + 1];
	}
	return NULL;
}

/* File then flags, so a flag wins. A missing default file is fine; a named one is not. */
static int load_config(struct daemon *d, struct mocapd_config *out)
{
	const char *path = d->config_path ? d->config_path : "/etc/mocapd.conf";
	int err;

	config_defaults(out);
	err = config_load(out, path);
	if (err == -ENOENT && !d->config_path)
		err = 0;
	else if (err == -ENOENT)
		log_error("%s: no such file", path);
	if (!err)
		err = apply_args(out, d->argc, d->argv, false);
	return err;
}

/* ---- systemd ----------------------------------------------------------------------- */

static const char *state_name(struct daemon *d)
{
	return d->take ? "record" : atomic_load(&d->jobs_pending) ? "process" : "idle";
}

static void notify_status(struct daemon *d)
{
	char msg[300];

	pthread_mutex_lock(&d->mu);
	snprintf(msg, sizeof(msg), "STATUS=%s%s%s; %s; %.1f fps", state_name(d), d->take ? " " : "",
		 d->take ? d->take->name : "", atomic_load(&d->camera_lost) ? "camera lost"
		 : atomic_load(&d->source_ok) ? "source ok" : "no source",
		 atomic_load(&d->fps_milli) / 1000.0);
	pthread_mutex_unlock(&d->mu);
	sd_notify(0, msg);
}

/* WATCHDOG=1 only while every pipeline thread is alive and looping: a stuck thread lets
 * systemd restart us. A lost camera is not a stuck thread. */
static void notify_watchdog(struct daemon *d)
{
	int64_t now = now_ns(), stale = (int64_t)(d->cfg.watchdog_stale_s * 1e9);

	if (now - atomic_load(&d->capture_beat_ns) < stale && now - atomic_load(&d->track_beat_ns) < stale &&
	    now - atomic_load(&d->write_beat_ns) < stale)
		sd_notify(0, "WATCHDOG=1");
}

/* ---- control ----------------------------------------------------------------------- */

static void reply(struct client *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void reply(struct client *c, const char *fmt, ...)
{
	char buf[4096];
	va_list ap;
	int n;

	va_start(ap, fmt);
	n = vsnprintf(buf, sizeof(buf) - 1, fmt, ap);
	va_end(ap);
	if (n < 0)
		return;
	if ((size_t)n > sizeof(buf) - 2)
		n = (int)sizeof(buf) - 2;
	buf[n++] = '\n';
	if (c->fd < 0) {   /* a key in the window: the answer goes to the log */
		log_info("window: %.*s", n - 1, buf);
		return;
	}
	/* A client that does not read its answers loses them, never the daemon its time. */
	if (send(c->fd, buf, (size_t)n, MSG_NOSIGNAL | MSG_DONTWAIT) < 0 && errno != EAGAIN)
		log_debug("control: send: %s", strerror(errno));
}

static void cmd_start(struct daemon *d, struct client *c, const char *arg)
{
	char name[MOCAPD_NAME_MAX + 1], why[300];
	struct take *t;

	if (d->take) {
		reply(c, "error busy: take %s is recording", d->take->name);
		return;
	}
	if (*arg) {
		if (!take_name_ok(arg)) {
			reply(c, "error bad take name (1-%d of A-Z a-z 0-9 . _ -, not starting with '.')",
			      MOCAPD_NAME_MAX);
			return;
		}
		snprintf(name, sizeof(name), "%s", arg);
	} else {
		time_t now = time(NULL);
		struct tm tm;

		gmtime_r(&now, &tm);
		strftime(name, sizeof(name), "take-%Y%m%d-%H%M%S", &tm);
		snprintf(name + strlen(name), sizeof(name) - strlen(name), "-%u", ++d->take_counter);
	}
	t = xcalloc(1, sizeof(*t));
	snprintf(t->name, sizeof(t->name), "%s", name);
	if (take_begin(d, t, why, sizeof(why))) {
		free(t);
		reply(c, "error %s", why);
		return;
	}
	t->id = ++d->take_ids;
	pthread_mutex_lock(&d->mu);
	d->take = t;
	pthread_mutex_unlock(&d->mu);
	screen_live(d);   /* a playback in the window gives way to the live view */
	log_info("take %s: recording", t->name);
	reply(c, "ok started %s", t->name);
	notify_status(d);
}

/* Stops the take: the capture thread tags no more frames as its, both threads write the
 * take's frames still in their rings and close their files (waited for: about a frame, plus
 * the tracking ring's backlog), then the process step runs on the worker. Returns the take's
 * name in name. */
static int stop_take(struct daemon *d, char *name, size_t len)
{
	struct take *t = d->take;
	struct timespec until;

	if (!t)
		return -ENOENT;
	t->stop_ns = now_ns();
	atomic_store(&t->stopping, true);
	clock_gettime(CLOCK_REALTIME, &until);
	until.tv_sec += 5;
	pthread_mutex_lock(&d->mu);
	/* No giving up: the threads may still use t. A thread stuck here also stops the
	 * watchdog pings, and systemd restarts us; the take is then recovered. */
	while (!(atomic_load(&t->track_done) && atomic_load(&t->write_done)))
		if (pthread_cond_timedwait(&d->cond, &d->mu, &until) == ETIMEDOUT) {
			log_error("take %s: a pipeline thread has not closed its file for 5 s", t->name);
			until.tv_sec += 5;
		}
	d->take = NULL;
	snprintf(d->last_take, sizeof(d->last_take), "%s", t->name);
	if (atomic_load(&t->error))
		snprintf(d->state_note, sizeof(d->state_note), "take %s: writing %s failed: %s", t->name,
			 t->error_what, strerror(-atomic_load(&t->error)));
	else
		d->state_note[0] = 0;
	pthread_mutex_unlock(&d->mu);
	snprintf(name, len, "%s", t->name);
	uint64_t frames = atomic_load(&t->frames_tracked);
	jobs_push_finish(d, t);  /* the worker owns t now */
	return (int)(frames > INT32_MAX ? INT32_MAX : frames);
}

/* Text for a JSON string: quotes and backslashes dropped, control characters too. */
static void json_text(const char *s, char *out, size_t len)
{
	size_t o = 0;

	for (; *s && o + 1 < len; s++)
		if (*s != '"' && *s != '\\' && (unsigned char)*s >= 0x20)
			out[o++] = *s;
	out[o] = 0;
}

static void status_json(struct daemon *d, char *buf, size_t len)
{
	char src[1200] = "", note[600] = "", job[600] = "";
	int q = atomic_load(&d->quality_milli);
	struct take *t;

	pthread_mutex_lock(&d->mu);
	t = d->take;
	for (size_t i = 0, o = 0; d->source_uri[i] && o + 1 < sizeof(src); i++)
		if (d->source_uri[i] != '"' && d->source_uri[i] != '\\')
			src[o++] = d->source_uri[i];
	snprintf(note, sizeof(note), "%s", d->state_note);
	snprintf(job, sizeof(job), "%s", d->job_note);
	int n = snprintf(buf, len, "{\"state\":\"%s\",\"source\":\"%s\",\"source_ok\":%s,\"camera_lost\":%s,"
			 "\"fps\":%.2f,\"frames\":%" PRIu64 ",\"dropped\":%" PRIu64 ",\"gaps\":%" PRIu64
			 ",\"quality\":", state_name(d), src, atomic_load(&d->source_ok) ? "true" : "false",
			 atomic_load(&d->camera_lost) ? "true" : "false", atomic_load(&d->fps_milli) / 1000.0,
			 (uint64_t)atomic_load(&d->frames),
			 (uint64_t)(atomic_load(&d->dropped) + cap_ring_dropped(d->track_ring)),
			 (uint64_t)atomic_load(&d->gaps));
	if (q >= 0)
		n += snprintf(buf + n, len - (size_t)n, "%.3f", q / 1000.0);
	else
		n += snprintf(buf + n, len - (size_t)n, "null");
	if (t)
		n += snprintf(buf + n, len - (size_t)n, ",\"take\":\"%s\",\"take_frames\":%" PRIu64
			      ",\"take_recorded\":%" PRIu64 ",\"take_captured\":%" PRIu64 ",\"take_lost\":%" PRIu64
			      ",\"take_recovered\":%" PRIu64 ",\"take_error\":%s%s%s", t->name,
			      (uint64_t)atomic_load(&t->frames_tracked), (uint64_t)atomic_load(&t->frames_written),
			      (uint64_t)atomic_load(&t->frames_captured),
			      (uint64_t)atomic_load(&t->lost), (uint64_t)atomic_load(&t->recovered),
			      atomic_load(&t->error) ? "\"" : "", atomic_load(&t->error)
			      ? strerror(-atomic_load(&t->error)) : "null", atomic_load(&t->error) ? "\"" : "");
	else
		n += snprintf(buf + n, len - (size_t)n, ",\"take\":null");
	char body[700];
	int64_t lat = atomic_load(&d->latency_us);

	char bgn[420];

	json_text(d->body_note, body, sizeof(body));
	json_text(d->bg_note, bgn, sizeof(bgn));
	n += snprintf(buf + n, len - (size_t)n, ",\"body_background\":\"%s\"", bgn);
	n += snprintf(buf + n, len - (size_t)n, ",\"last_take\":\"%s\",\"jobs\":%d,\"note\":\"%s\","
		      "\"job\":\"%s\",\"body_tracker\":%s,\"tracking_stage\":\"%s\",\"body_note\":\"%s\","
		      "\"latency_ms\":", d->last_take, atomic_load(&d->jobs_pending), note, job,
		      d->stage->body ? "true" : "false", d->stage->name, body);
	if (lat > 0)
		n += snprintf(buf + n, len - (size_t)n, "%.2f", lat / 1000.0);
	else
		n += snprintf(buf + n, len - (size_t)n, "null");
	char cal[120];

	calib_status(d, cal, sizeof(cal));
	n += snprintf(buf + n, len - (size_t)n, ",\"calibration\":%s", cal);
	if (d->live) {
		struct disp_live_stats ls;

		disp_live_get_stats(d->live, &ls);
		snprintf(buf + n, len - (size_t)n, ",\"screen\":{\"mode\":\"%s\",\"frames_in\":%" PRIu64
			 ",\"frames_shown\":%" PRIu64 ",\"poses_in\":%" PRIu64 ",\"playbacks\":%u}}",
			 !d->view ? "closed" : d->playback ? "playback" : "live", ls.frames_in, ls.frames_shown,
			 ls.poses_in, atomic_load(&d->playbacks));
	} else {
		snprintf(buf + n, len - (size_t)n, ",\"screen\":null}");
	}
	pthread_mutex_unlock(&d->mu);
}

static void cmd_texture(struct daemon *d, struct client *c, char *arg)
{
	char *sketch = strchr(arg, ' '), dir[2100], path[2200], sk[1024];

	if (sketch)
		*sketch++ = 0;
	if (!*arg || !take_name_ok(arg)) {
		reply(c, "error usage: texture TAKE [SKETCH.bvh]");
		return;
	}
	snprintf(dir, sizeof(dir), "%s/%s", d->cfg.takes, arg);
	snprintf(path, sizeof(path), "%s/take.bvh", dir);
	if (access(dir, F_OK)) {
		reply(c, "error no take %s", arg);
		return;
	}
	if (access(path, R_OK)) {
		reply(c, "error take %s has no take.bvh (no body tracker made one: see its meta.json)", arg);
		return;
	}
	if (sketch && *sketch)
		snprintf(sk, sizeof(sk), "%s", sketch);
	else if (*d->cfg.sketch)
		snprintf(sk, sizeof(sk), "%s", d->cfg.sketch);
	else
		default_sketch_path(sk, sizeof(sk));
	if (access(sk, R_OK)) {
		reply(c, "error cannot read sketch %s", sk);
		return;
	}
	jobs_push_texture(d, dir, sk);
	reply(c, "ok texturing %s with %s", arg, sk);
}

static void handle_line(struct daemon *d, struct client *c, char *line)
{
	char *arg = strchr(line, ' ');
	char buf[4096];

	if (arg)
		*arg++ = 0;
	else
		arg = line + strlen(line);
	if (!strcmp(line, "start")) {
		cmd_start(d, c, arg);
	} else if (!strcmp(line, "stop")) {
		char name[MOCAPD_NAME_MAX + 1];
		int frames = stop_take(d, name, sizeof(name));

		if (frames < 0)
			reply(c, "error not recording");
		else
			reply(c, "ok stopped %s frames %d", name, frames);
		notify_status(d);
	} else if (!strcmp(line, "calibrate")) {
		char why[300];

		if (calib_begin(d, why, sizeof(why)))
			reply(c, "error %s", why);
		else if (d->have_model && !d->model.camera)
			reply(c, "ok calibrating: background model from %u empty-scene frames (status "
			      "\"calibration\" says when it is stored); calibration pose: at the start of each "
			      "take, the dancer standing in body_init's first pose (the camera is fitted to it)",
			      d->cfg.calibrate_frames);
		else
			reply(c, "ok calibrating: background model from %u empty-scene frames (status "
			      "\"calibration\" says when it is stored); calibration pose not taken: the "
			      "tracker starts from the configured pose (%s)", d->cfg.calibrate_frames,
			      d->have_model ? "body_init/body_truth" : "none configured");
	} else if (!strcmp(line, "status")) {
		status_json(d, buf, sizeof(buf));
		reply(c, "ok %s", buf);
	} else if (!strcmp(line, "list")) {
		take_list(d, buf, sizeof(buf));
		reply(c, "ok %s", buf);
	} else if (!strcmp(line, "texture")) {
		cmd_texture(d, c, arg);
	} else if (!*line) {
		reply(c, "error empty command");
	} else {
		reply(c, "error unknown command (start [NAME], stop, calibrate, status, list, texture TAKE [SKETCH])");
	}
}

/* Reads what a client sent; returns false when the client is gone. */
static bool client_read(struct daemon *d, struct client *c)
{
	char tmp[512];
	ssize_t n = recv(c->fd, tmp, sizeof(tmp), MSG_DONTWAIT);

	if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR))
		return false;
	for (ssize_t i = 0; i < n; i++) {
		char ch = tmp[i];

		if (ch == '\n') {
			if (c->overflow)
				reply(c, "error line too long (at most %d bytes)", MAX_LINE);
			else {
				c->buf[c->len] = 0;
				if (c->len && c->buf[c->len - 1] == '\r')
					c->buf[c->len - 1] = 0;
				bool printable = true;
				for (size_t k = 0; c->buf[k]; k++)
					if ((unsigned char)c->buf[k] < 0x20 || (unsigned char)c->buf[k] >= 0x7f)
						printable = false;
				if (printable)
					handle_line(d, c, c->buf);
				else
					reply(c, "error not a command (control characters or non-ASCII)");
			}
			c->len = 0;
			c->overflow = false;
		} else if (c->len >= MAX_LINE) {
			c->overflow = true;
		} else if (!c->overflow) {
			c->buf[c->len++] = ch;
		}
	}
	return true;
}

static int listen_control(struct daemon *d)
{
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	int fd;

	if (sd_listen_fds(1) == 1 && sd_is_socket_unix(SD_LISTEN_FDS_START, SOCK_STREAM, 1, NULL, 0) > 0) {
		log_info("control: socket from systemd");
		fd = SD_LISTEN_FDS_START;
		fcntl(fd, F_SETFD, FD_CLOEXEC);
		return fd;
	}
	if (strlen(d->cfg.control) >= sizeof(sa.sun_path)) {
		log_error("control socket path too long: %s", d->cfg.control);
		return -ENAMETOOLONG;
	}
	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", d->cfg.control);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (fd < 0)
		return -errno;
	/* A socket file left by a killed daemon: remove it only if nobody answers on it. */
	if (connect(fd, (struct sockaddr *)&sa, sizeof(sa)) == 0) {
		log_error("control: another mocapd is listening on %s", d->cfg.control);
		close(fd);
		return -EADDRINUSE;
	}
	unlink(d->cfg.control);
	if (bind(fd, (struct sockaddr *)&sa, sizeof(sa)) || listen(fd, 16)) {
		int err = -errno;

		log_error("control: %s: %s", d->cfg.control, strerror(-err));
		close(fd);
		return err;
	}
	chmod(d->cfg.control, 0660);
	if (*d->cfg.control_group) {
		struct group *g = getgrnam(d->cfg.control_group);

		if (!g || chown(d->cfg.control, (uid_t)-1, g->gr_gid))
			log_warn("control: cannot give %s to group %s", d->cfg.control, d->cfg.control_group);
	}
	log_info("control: listening on %s", d->cfg.control);
	return fd;
}

static void reload(struct daemon *d)
{
	struct mocapd_config c;

	if (load_config(d, &c)) {
		log_warn("SIGHUP: configuration not reloaded (errors above); keeping the old one");
		return;
	}
	/* What the worker reads per job may change now; paths and sizes need a restart. */
	pthread_mutex_lock(&d->job_mu);
	memcpy(d->cfg.sketch, c.sketch, sizeof(c.sketch));
	memcpy(d->cfg.match, c.match, sizeof(c.match));
	memcpy(d->cfg.texture, c.texture, sizeof(c.texture));
	memcpy(d->cfg.synthesize, c.synthesize, sizeof(c.synthesize));
	d->cfg.paths = c.paths;
	d->cfg.record_frames = c.record_frames;
	pthread_mutex_unlock(&d->job_mu);
	log_info("SIGHUP: configuration reloaded (sketch=%s, paths=%d, record_frames=%s)",
		 *c.sketch ? c.sketch : "default", c.paths, c.record_frames ? "yes" : "no");
}

/* Keys pressed in the window: Enter starts or stops a take, as the socket would. */
static void screen_events(struct daemon *d)
{
	struct client none = { .fd = -1 };
	enum disp_event ev;

	if (!d->live)
		return;
	while ((ev = disp_live_next_event(d->live)) != DISP_EV_NONE) {
		char line[8];

		if (ev != DISP_EV_TAKE_TOGGLE)
			continue;
		snprintf(line, sizeof(line), "%s", d->take ? "stop" : "start");
		handle_line(d, &none, line);
	}
}

static int serve(struct daemon *d, int lfd, int sfd)
{
	struct client clients[MAX_CLIENTS];
	int n_clients = 0;
	uint64_t wd_usec = 0;
	int64_t next_wd = 0, next_status = 0;
	bool wd = sd_watchdog_enabled(0, &wd_usec) > 0;

	for (;;) {
		struct pollfd p[MAX_CLIENTS + 2] = { { .fd = lfd, .events = POLLIN }, { .fd = sfd, .events = POLLIN } };

		for (int i = 0; i < n_clients; i++)
			p[i + 2] = (struct pollfd){ .fd = clients[i].fd, .events = POLLIN };
		/* With a window the loop also draws it, at up to about 60 frames a second. */
		int rc = poll(p, (nfds_t)n_clients + 2, d->view ? 16 : 200);
		int64_t now = now_ns();

		if (d->view) {
			if (screen_step(d) == 1) {
				log_info("preview window closed: stopping");
				break;
			}
			screen_events(d);
		}

		if (wd && now >= next_wd) {
			notify_watchdog(d);
			next_wd = now + (int64_t)wd_usec * 1000 / 3;
		}
		calib_poll(d);
		if (now >= next_status) {
			notify_status(d);
			next_status = now + 2000000000;
		}
		if (rc <= 0)
			continue;
		if (p[1].revents & POLLIN) {
			struct signalfd_siginfo si;

			if (read(sfd, &si, sizeof(si)) == sizeof(si)) {
				if (si.ssi_signo == SIGHUP) {
					sd_notify(0, "RELOADING=1");
					reload(d);
					sd_notify(0, "READY=1");
				} else {
					log_info("signal %d: stopping", (int)si.ssi_signo);
					break;
				}
			}
		}
		for (int i = n_clients - 1; i >= 0; i--)
			if (p[i + 2].revents && !client_read(d, &clients[i])) {
				close(clients[i].fd);
				clients[i] = clients[--n_clients];
			}
		if (p[0].revents & POLLIN) {
			int cfd = accept4(lfd, NULL, NULL, SOCK_CLOEXEC | SOCK_NONBLOCK);

			if (cfd >= 0 && n_clients == MAX_CLIENTS) {
				send(cfd, "error too many clients\n", 23, MSG_NOSIGNAL | MSG_DONTWAIT);
				close(cfd);
			} else if (cfd >= 0) {
				clients[n_clients++] = (struct client){ .fd = cfd };
			}
		}
	}
	for (int i = 0; i < n_clients; i++)
		close(clients[i].fd);
	return 0;
}

static pid_t main_tid;

/* A library may start a thread that does not block our signals (OpenBLAS's pool, started
 * when the V4L2 path loads OpenCV): a SIGTERM picked by that thread would kill us by its
 * default action. Caught there, it is sent on to the main thread, where it is blocked and
 * read from the signalfd like any other. tgkill is async-signal-safe. */
static void forward_signal(int sig)
{
	int saved = errno;

	syscall(SYS_tgkill, getpid(), main_tid, sig);
	errno = saved;
}

int main(int argc, char **argv)
{
	static struct daemon dd;
	struct daemon *d = &dd;
	sigset_t sigs;
	int lfd, sfd, rc = 1;

	if (argc > 1 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
		fputs(usage_text, stdout);
		return 0;
	}
	d->argc = argc, d->argv = argv;
	d->config_path = find_config(argc, argv);
	if (load_config(d, &d->cfg))
		return 2;
	pthread_mutex_init(&d->mu, NULL);
	pthread_cond_init(&d->cond, NULL);
	pthread_mutex_init(&d->job_mu, NULL);
	pthread_cond_init(&d->job_cond, NULL);
	atomic_store(&d->quality_milli, -1);

	/* Every thread started from here on inherits the blocked set; main reads them. */
	sigemptyset(&sigs);
	sigaddset(&sigs, SIGTERM);
	sigaddset(&sigs, SIGINT);
	sigaddset(&sigs, SIGHUP);
	sigaddset(&sigs, SIGPIPE);
	pthread_sigmask(SIG_BLOCK, &sigs, NULL);
	sfd = signalfd(-1, &sigs, SFD_CLOEXEC);
	main_tid = (pid_t)syscall(SYS_gettid);
	struct sigaction sa = { .sa_handler = forward_signal };
	sigemptyset(&sa.sa_mask);
	sa.sa_flags = SA_RESTART;
	sigaction(SIGTERM, &sa, NULL);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGHUP, &sa, NULL);

	if (mkdir(d->cfg.takes, 0750) && errno != EEXIST) {
		log_error("takes directory %s: %s", d->cfg.takes, strerror(errno));
		return 1;
	}
	take_recover_all(d);
	pipeline_choose_source(d);
	log_info("source: %s (%s)", d->source_uri, d->source_why);
	if (!d->cfg.headless && !getenv("DISPLAY") && !getenv("WAYLAND_DISPLAY"))
		log_info("no screen (neither DISPLAY nor WAYLAND_DISPLAY): headless");
	else if (!d->cfg.headless && screen_open(d))
		log_warn("preview window: cannot open one (see above): headless");
	lfd = listen_control(d);
	if (lfd < 0 || pipeline_start(d) || jobs_start(d))
		return 1;
	sd_notifyf(0, "READY=1\nSTATUS=idle; source %s (%s)\nMAINPID=%lu", d->source_uri, d->source_why,
		   (unsigned long)getpid());
	serve(d, lfd, sfd);

	sd_notify(0, "STOPPING=1\nSTATUS=stopping: saving the take in progress");
	if (d->take) {
		char name[MOCAPD_NAME_MAX + 1];

		stop_take(d, name, sizeof(name));
		log_info("take %s stopped at shutdown; processing it before exit", name);
	}
	pipeline_stop(d);
	jobs_stop(d);
	pipeline_release_model(d);
	if (d->live)
		screen_close(d);
	if (lfd != SD_LISTEN_FDS_START)
		unlink(d->cfg.control);
	close(lfd);
	close(sfd);
	rc = 0;
	return rc;
}
