/* SPDX-License-Identifier: MIT */
/* take: a take's directory from start to finish: created as "<takes>/.<name>.partial",
 * filled by the track and write threads, then processed (meta.json with each step's time)
 * and renamed to "<takes>/<name>" in one step, so a complete-looking take is complete.
 * A partial directory left by a crash is recovered on the next start from what it holds:
 * track.jsonl up to its last whole line, frames.y4m up to its last whole frame. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "common/atomic_file.h"
#include "common/file.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "texture/texture.h"

int take_name_ok(const char *name)
{
	size_t n = strlen(name);

	if (!n || n > MOCAPD_NAME_MAX || name[0] == '.')
		return 0;
	for (size_t i = 0; i < n; i++) {
		char c = name[i];

		if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
		      c == '-' || c == '_' || c == '.'))
			return 0;
	}
	return 1;
}

static int fsync_dir(const char *dir)
{
	int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC), err = 0;

	if (fd < 0)
		return -errno;
	if (fsync(fd))
		err = -errno;
	close(fd);
	return err;
}

static void iso_time(int64_t wall_s, char *buf, size_t len)
{
	time_t t = (time_t)wall_s;
	struct tm tm;

	gmtime_r(&t, &tm);
	strftime(buf, len, "%Y-%m-%dT%H:%M:%SZ", &tm);
}

/* JSON string body: the names and URIs here are plain, but a path may hold anything. */
static void json_escape(const char *s, char *out, size_t len)
{
	size_t o = 0;

	for (; *s && o + 7 < len; s++) {
		unsigned char c = (unsigned char)*s;

		if (c == '"' || c == '\\') {
			out[o++] = '\\';
			out[o++] = (char)c;
		} else if (c < 0x20) {
			o += (size_t)snprintf(out + o, len - o, "\\u%04x", c);
		} else {
			out[o++] = (char)c;
		}
	}
	out[o] = 0;
}

struct meta {
	const char *name, *status, *source, *stage, *error, *process, *note;
	const char *calibrate_json, *preview_json;  /* the steps' records, NULL: skipped */
	const char *solve_json, *retrack_json;      /* the process step's two halves, NULL: skipped */
	const char *process_from;                   /* the file take.bvh came from */
	const char *background_json, *live_json;    /* NULL: not known (a recovered take) */
	int64_t start_wall_s;
	unsigned width, height;
	double fps, duration_s, record_ms, process_ms;
	uint64_t frames_tracked, frames_written, dropped, gaps;
	uint64_t frames_captured;   /* tagged as the take's by the capture thread */
	bool have_captured;         /* false: not known (a recovered take) */
	bool body, take_bvh;
};

/* meta.json, one top-level key per line and "texture" last, so the texture step can
 * replace that line without a JSON parser. */
static int write_meta(const char *dir, const struct meta *m)
{
	struct atomic_file af;
	char path[2100], when[32], src[2200], err_text[300], captured[24];
	int err;

	snprintf(path, sizeof(path), "%s/meta.json", dir);
	if ((err = atomic_file_open(&af, path)))
		return err;
	if (m->have_captured)
		snprintf(captured, sizeof(captured), "%" PRIu64, m->frames_captured);
	else
		snprintf(captured, sizeof(captured), "null");
	iso_time(m->start_wall_s, when, sizeof(when));
	json_escape(m->source ? m->source : "", src, sizeof(src));
	json_escape(m->error ? m->error : "", err_text, sizeof(err_text));
	fprintf(af.fp, "{\n  \"name\": \"%s\",\n  \"status\": \"%s\",\n  \"source\": \"%s\",\n"
		"  \"started\": \"%s\",\n  \"width\": %u,\n  \"height\": %u,\n  \"fps\": %.3f,\n"
		"  \"duration_s\": %.3f,\n  \"frames\": %" PRIu64 ",\n  \"frames_recorded\": %" PRIu64 ",\n"
		"  \"frames_captured\": %s,\n"
		"  \"dropped\": %" PRIu64 ",\n  \"gaps\": %" PRIu64 ",\n  \"error\": %s%s%s,\n"
		"  \"tracking_stage\": \"%s\",\n  \"body_tracker\": %s,\n  \"take_bvh\": %s,\n"
		"  \"note\": \"%s\",\n  \"background\": %s,\n  \"live_track\": %s,\n"
		"  \"steps\": {\"calibrate\": %s, "
		"\"record\": {\"ms\": %.1f}, \"process\": {\"ms\": %.1f, \"result\": \"%s\", \"from\": %s%s%s, "
		"\"solve\": %s, \"retrack\": %s}, \"preview\": %s},\n"
		"  \"texture\": null\n}\n",
		m->name, m->status, src, when, m->width, m->height, m->fps, m->duration_s,
		m->frames_tracked, m->frames_written, captured, m->dropped, m->gaps, m->error ? "\"" : "",
		m->error ? err_text : "null", m->error ? "\"" : "", m->stage ? m->stage : "none",
		m->body ? "true" : "false", m->take_bvh ? "true" : "false", m->note ? m->note : "",
		m->background_json ? m->background_json : "null", m->live_json ? m->live_json : "null",
		m->calibrate_json ? m->calibrate_json : "{\"skipped\": \"no calibrate before this take\"}",
		m->record_ms, m->process_ms, m->process ? m->process : "", m->process_from ? "\"" : "",
		m->process_from ? m->process_from : "null", m->process_from ? "\"" : "",
		m->solve_json ? m->solve_json : "null", m->retrack_json ? m->retrack_json : "null",
		m->preview_json ? m->preview_json : "{\"skipped\": \"headless, or no screen\"}");
	return atomic_file_commit(&af);
}

/* Space held for the process step: a take that fills the disk must still get its take.bvh
 * and meta.json written and be published, so every take directory starts with this much
 * allocated in a hidden file, given back (unlinked) when the take is finished or recovered. */
#define RESERVE_BYTES (512 * 1024)

static void reserve_space(const char *dir)
{
	char path[2200];
	int fd, err;

	snprintf(path, sizeof(path), "%s/.reserve", dir);
	fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
	if (fd < 0) {
		log_warn("%s: %s; a full disk may leave this take unpublished", path, strerror(errno));
		return;
	}
	err = posix_fallocate(fd, 0, RESERVE_BYTES);
	if (err)
		log_warn("%s: reserving %d KiB: %s; a full disk may leave this take unpublished", path,
			 RESERVE_BYTES / 1024, strerror(err));
	close(fd);
}

static void release_space(const char *dir)
{
	char path[2200];

	snprintf(path, sizeof(path), "%s/.reserve", dir);
	if (unlink(path) && errno != ENOENT)
		log_warn("%s: %s", path, strerror(errno));
}

int take_begin(struct daemon *d, struct take *t, char *why, size_t why_len)
{
	struct stat st;
	struct timespec wall;

	snprintf(t->dir, sizeof(t->dir), "%s/.%s.partial", d->cfg.takes, t->name);
	snprintf(t->final_dir, sizeof(t->final_dir), "%s/%s", d->cfg.takes, t->name);
	if (stat(t->final_dir, &st) == 0 || stat(t->dir, &st) == 0) {
		snprintf(why, why_len, "take %s exists", t->name);
		return -EEXIST;
	}
	if (mkdir(t->dir, 0750)) {
		int err = -errno;

		snprintf(why, why_len, "mkdir %s: %s", t->dir, strerror(-err));
		return err;
	}
	fsync_dir(d->cfg.takes);
	reserve_space(t->dir);
	clock_gettime(CLOCK_REALTIME, &wall);
	t->start_wall_s = wall.tv_sec;
	t->start_ns = now_ns();
	t->fps = atomic_load(&d->fps_milli) / 1000.0;
	struct meta m = { .name = t->name, .status = "recording", .source = d->source_uri,
			  .start_wall_s = t->start_wall_s, .fps = t->fps, .stage = d->stage->name };
	pthread_mutex_lock(&d->mu);
	snprintf(t->calib_json, sizeof(t->calib_json), "%s", d->calib_json);
	pthread_mutex_unlock(&d->mu);
	m.calibrate_json = *t->calib_json ? t->calib_json : NULL;
	int err = write_meta(t->dir, &m);

	if (!err && *t->calib_json)
		calib_link_into(d, t->dir);

	/* The hierarchy the poses in track.jsonl are on, so the process step and recovery
	 * need nothing but the take directory. */
	if (!err && d->have_model) {
		double *pose = xcalloc((size_t)d->model.skel->n_channels + 1, sizeof(double));

		body_model_start_pose(&d->model, 0, pose);
		err = take_write_skeleton(t->dir, "skeleton.bvh", d->model.skel, pose);
		free(pose);
	}
	if (err) {
		char path[2200];

		snprintf(why, why_len, "meta.json/skeleton.bvh: %s", strerror(-err));
		snprintf(path, sizeof(path), "%s/meta.json", t->dir);
		unlink(path);
		rmdir(t->dir);
		return err;
	}
	return 0;
}

static bool exists(const char *dir, const char *file)
{
	char path[2200];

	snprintf(path, sizeof(path), "%s/%s", dir, file);
	return access(path, F_OK) == 0;
}

/* The process step's BVH from the live track: what it did, for meta.json. */
static void process_bvh(const char *dir, double fps, char *result, size_t len)
{
	struct take_bvh_info bi;
	char why[400];
	int err = take_bvh_from_track(dir, fps, &bi, why, sizeof(why));

	if (err == -ENOENT)
		snprintf(result, len, "no body tracker ran (see status body_note): no take.bvh");
	else if (err)
		snprintf(result, len, "no take.bvh: %s", why);
	else
		snprintf(result, len, "take.bvh: %zu frames at %.3f fps from %zu tracked poses (%zu frames "
			 "between them interpolated or held) of the live track on the configured skeleton",
			 bi.frames, bi.fps, bi.poses, bi.filled);
}

/* Why the process step's second half does not run for this take, or NULL if it does. */
static const char *solve_skip(const struct daemon *d, const struct take *t, bool incomplete)
{
	if (!d->have_model || !d->stage->body)
		return "no body tracker ran";
	if (!d->cfg.solve_frames)
		return "solve_frames=0";
	if (incomplete)
		return "the take is incomplete (a write failed): the live track is kept";
	if (!exists(t->dir, "take.bvh"))
		return "the live track made no take.bvh";
	return NULL;
}

/* The process step's second half (take_solve.c), on the published take dir: the skeleton
 * solved on the first frames, the take re-tracked with it, and take.bvh replaced by one
 * made from that re-track (the live one kept as take-live.bvh, a hard link made first, so
 * a take.bvh exists at every moment). Anything that fails leaves the live take.bvh, and
 * the records say why. Returns whether take.bvh is the re-track's. */
static bool process_solve(struct daemon *d, struct take *t, const char *dir, char *result, size_t result_len,
			  char *solve_json, size_t solve_len, char *retrack_json, size_t retrack_len)
{
	struct take_solve_info si;
	struct take_bvh_info bi;
	char why[400], from[2200], to[2200], esc[900];
	int err;

	err = take_solve_retrack(&d->model, dir, d->cfg.solve_frames, t->bg_dir, t->bg_flat, t->fps,
				 t->have_cam0 ? &t->cam0 : NULL, d->cfg.retrack_threads, d->cfg.solve_chain, &si);
	json_escape(si.why, esc, sizeof(esc));
	if (si.solve_ran)
		snprintf(solve_json, solve_len, "{\"ms\": %.1f, \"method\": \"%s\", \"frames\": %u, "
			 "\"first_seq\": %" PRIu64 ", \"joints_solved\": %d, \"joints\": %d, \"solved\": \"%s\"%s%s%s}",
			 si.solve_ms, si.solve_method, si.solve_frames, si.first_seq, si.joints_solved, si.joints,
			 si.solved_names,
			 si.solve_err ? ", \"error\": \"" : "", si.solve_err ? esc : "", si.solve_err ? "\"" : "");
	else
		snprintf(solve_json, solve_len, "{\"frames\": %u, \"error\": \"%s\"}", si.solve_frames, esc);
	if (si.retrack_frames) {
		char iou[32] = "null", live_iou[32] = "null";

		if (si.iou_n)
			snprintf(iou, sizeof(iou), "%.4f", si.mean_iou);
		if (si.live_iou_n)
			snprintf(live_iou, sizeof(live_iou), "%.4f", si.live_mean_iou);
		snprintf(retrack_json, retrack_len, "{\"ms\": %.1f, \"segments\": %u, \"frames\": %zu, \"poses\": %zu, "
			 "\"cpu_ms\": {\"read\": %.1f, \"track\": %.1f, \"write\": %.1f}, "
			 "\"mean_iou\": %s, \"live_mean_iou\": %s, \"lost\": %zu, \"recovered\": %zu%s%s%s}",
			 si.retrack_ms, si.retrack_segments, si.retrack_frames, si.poses,
			 si.read_cpu_ms, si.track_cpu_ms, si.write_cpu_ms, iou, live_iou, si.lost, si.recovered,
			 err ? ", \"error\": \"" : "",
			 err ? esc : "", err ? "\"" : "");
	} else {
		snprintf(retrack_json, retrack_len, "{\"skipped\": \"%s\"}",
			 si.solve_ran && si.solve_err ? "nothing solved: take.bvh is the live track" : esc);
	}
	if (err) {
		log_warn("take %s: %s; take.bvh is the live track", t->name, si.why);
		return false;
	}
	log_info("take %s: %d joints solved in %.0f ms on %u frames, re-tracked %zu frames in %.0f ms",
		 t->name, si.joints_solved, si.solve_ms, si.solve_frames, si.retrack_frames, si.retrack_ms);
	/* A solved skeleton that tracks worse than the configured one (its model covers the
	 * silhouette less well) would make the take worse: keep the live track then. */
	if (!d->cfg.retrack_always && si.iou_n && si.live_iou_n && si.mean_iou < si.live_mean_iou - 0.005) {
		size_t n = strlen(retrack_json);

		if (n && retrack_json[n - 1] == '}')
			snprintf(retrack_json + n - 1, retrack_len - (n - 1), ", \"kept\": \"live: the re-track "
				 "fitted the silhouette worse\"}");
		log_warn("take %s: the re-track on the solved skeleton fitted the silhouette worse (mean IoU %.3f "
			 "against %.3f); take.bvh is the live track", t->name, si.mean_iou, si.live_mean_iou);
		return false;
	}
	snprintf(from, sizeof(from), "%s/take.bvh", dir);
	snprintf(to, sizeof(to), "%s/take-live.bvh", dir);
	if (link(from, to)) {
		log_warn("take %s: link take.bvh to take-live.bvh: %s; take.bvh is the live track", t->name,
			 strerror(errno));
		return false;
	}
	/* mo_bvh_write replaces take.bvh atomically. */
	if ((err = take_bvh_from_files(dir, "skeleton-solved.bvh", "retrack.jsonl", t->fps, &bi, why,
				       sizeof(why)))) {
		log_warn("take %s: take.bvh from the re-track: %s; the live track stays", t->name, why);
		unlink(to);
		return false;
	}
	snprintf(result, result_len, "take.bvh: %zu frames at %.3f fps from %zu re-tracked poses (%zu frames "
		 "between them interpolated or held) on the solved skeleton (skeleton-solved.bvh, %d of %d "
		 "joints solved); the live track is take-live.bvh", bi.frames, bi.fps, bi.poses, bi.filled,
		 si.joints_solved, si.joints);
	return true;
}

/* Renames the partial directory to its final name (another one if that is taken). */
static int publish(const char *takes, const char *partial, char *final_dir, size_t len, const char *name)
{
	struct stat st;

	snprintf(final_dir, len, "%s/%s", takes, name);
	for (int i = 2; stat(final_dir, &st) == 0 && i < 1000; i++)
		snprintf(final_dir, len, "%s/%s-%d", takes, name, i);
	if (rename(partial, final_dir)) {
		int err = -errno;

		log_error("rename %s -> %s: %s", partial, final_dir, strerror(-err));
		return err;
	}
	return fsync_dir(takes);
}

static void recover_frames(const char *dir, struct meta *m);
static int recover_track(const char *dir, struct meta *m, char *source, size_t source_len);

void take_finish(struct daemon *d, struct take *t)
{
	int64_t t0 = now_ns();
	int err = atomic_load(&t->error);
	char errbuf[160];

	release_space(t->dir);   /* what the process step writes fits even on a full disk */

	if (t->fps <= 0)   /* started before the source had a measured rate */
		t->fps = atomic_load(&d->fps_milli) / 1000.0;
	struct meta m = {
		.name = t->name, .source = d->source_uri, .start_wall_s = t->start_wall_s,
		.width = t->width, .height = t->height, .fps = t->fps,
		.duration_s = (double)(t->stop_ns - t->start_ns) * 1e-9,
		.frames_tracked = atomic_load(&t->frames_tracked),
		.frames_written = atomic_load(&t->frames_written),
		.frames_captured = atomic_load(&t->frames_captured), .have_captured = true,
		.dropped = atomic_load(&t->dropped), .gaps = atomic_load(&t->gaps),
		.record_ms = (double)(t->stop_ns - t->start_ns) * 1e-6,
		.stage = d->stage->name, .body = d->stage->body,
		.calibrate_json = *t->calib_json ? t->calib_json : NULL,
		.preview_json = d->live ? "{\"window\": \"sketch vs results played after texturing\"}"
			: d->cfg.preview_images ? "{\"images\": \"preview-1..3.png after texturing (see texture.preview)\"}"
			: NULL,
	};

	if (err) {
		snprintf(errbuf, sizeof(errbuf), "%s: %s (recording stopped there; what was written is kept)",
			 t->error_what, strerror(-err));
		m.error = errbuf;
	}
	char result[600];

	if (atomic_load(&t->track_failed)) {
		char source[1100];

		/* A failed append may have left half a line: cut it, and count what stays. */
		m.frames_tracked = m.dropped = m.gaps = 0;
		recover_track(t->dir, &m, source, sizeof(source));
		m.width = t->width, m.height = t->height, m.fps = t->fps;
		m.start_wall_s = t->start_wall_s;
		m.duration_s = (double)(t->stop_ns - t->start_ns) * 1e-9;
	}
	if (atomic_load(&t->frames_failed)) {
		m.frames_written = 0;
		recover_frames(t->dir, &m);  /* what the failed writer kept, to its last whole frame */
	}
	/* The process step: take.bvh from the live track's poses, then the skeleton solved and
	 * the take re-tracked with it, which replaces take.bvh when all of it works. Without
	 * poses none is made up. */
	char solve_json[1200], retrack_json[700], bg_json[1100], live_json[160], bgn[900], bgm[140];

	process_bvh(t->dir, t->fps, result, sizeof(result));
	m.process_from = exists(t->dir, "take.bvh") ? "track.jsonl" : NULL;
	/* The take is published with the live take.bvh first (the re-track takes about as long
	 * as the live track did), then solved and re-tracked in place. */
	const char *skip = solve_skip(d, t, err || atomic_load(&t->track_failed) || atomic_load(&t->frames_failed));

	if (skip) {
		snprintf(solve_json, sizeof(solve_json), "{\"skipped\": \"%s\"}", skip);
		snprintf(retrack_json, sizeof(retrack_json), "{\"skipped\": \"%s\"}", skip);
	} else {
		snprintf(solve_json, sizeof(solve_json), "{\"pending\": true}");
		snprintf(retrack_json, sizeof(retrack_json), "{\"pending\": true}");
	}
	m.solve_json = solve_json, m.retrack_json = retrack_json;
	m.process = result;
	m.take_bvh = exists(t->dir, "take.bvh");
	if (t->bg_known) {
		json_escape(t->bg_note, bgn, sizeof(bgn));
		json_escape(d->cfg.body_background, bgm, sizeof(bgm));
		snprintf(bg_json, sizeof(bg_json), "{\"body_background\": \"%s\", \"used\": \"%s\", "
			 "\"calibration\": %s}", bgm, bgn, *t->bg_dir && strncmp(t->bg_note, "none", 4) ? "true" : "false");
		m.background_json = bg_json;
		snprintf(live_json, sizeof(live_json), "{\"lost\": %" PRIu64 ", \"recovered\": %" PRIu64 "}",
			 (uint64_t)atomic_load(&t->lost), (uint64_t)atomic_load(&t->recovered));
		m.live_json = live_json;
	}
	m.status = err ? "incomplete" : "complete";
	m.process_ms = (double)(now_ns() - t0) * 1e-6;
	if (write_meta(t->dir, &m) || publish(d->cfg.takes, t->dir, t->final_dir, sizeof(t->final_dir), t->name))
		return;
	log_info("take %s: %" PRIu64 " frames tracked, %" PRIu64 " recorded, %" PRIu64
		 " dropped, %" PRIu64 " gaps -> %s", t->name, m.frames_tracked, m.frames_written,
		 m.dropped, m.gaps, t->final_dir);
	if (skip)
		return;
	if (process_solve(d, t, t->final_dir, result, sizeof(result), solve_json, sizeof(solve_json), retrack_json,
			  sizeof(retrack_json)))
		m.process_from = "retrack.jsonl";
	if (write_meta(t->final_dir, &m))
		log_warn("take %s: could not record the solve and re-track in meta.json", t->name);
}

/* ---- recovery ---------------------------------------------------------------------- */

/* Cuts track.jsonl after its last complete line; counts frame lines and reads the header. */
static int recover_track(const char *dir, struct meta *m, char *source, size_t source_len)
{
	char path[2200];
	uint8_t *data;
	size_t len, keep = 0;

	snprintf(path, sizeof(path), "%s/track.jsonl", dir);
	if (access(path, F_OK))
		return 0;
	if (file_read_all(path, &data, &len))
		return -EIO;
	for (size_t i = len; i > 0; i--)
		if (data[i - 1] == '\n') {
			keep = i;
			break;
		}
	if (keep < len) {
		if (truncate(path, (off_t)keep))
			log_warn("truncate %s: %s", path, strerror(errno));
		else
			log_info("%s: cut a partial last line (%zu bytes)", path, len - keep);
	}
	data[keep] = 0;
	char *s = (char *)data, *p;
	const char *last_t = NULL;
	if ((p = strstr(s, "\"source\":\""))) {
		char *e = strchr(p + 10, '"');

		if (e)
			snprintf(source, source_len, "%.*s", (int)(e - p - 10), p + 10);
	}
	if ((p = strstr(s, "\"width\":")))
		m->width = (unsigned)strtoul(p + 8, NULL, 10);
	if ((p = strstr(s, "\"height\":")))
		m->height = (unsigned)strtoul(p + 9, NULL, 10);
	if ((p = strstr(s, "\"fps\":")))
		m->fps = strtod(p + 6, NULL);
	if ((p = strstr(s, "\"start_wall\":")))
		m->start_wall_s = strtoll(p + 13, NULL, 10);
	for (char *line = s; *line; line = p + 1) {
		p = strchr(line, '\n');
		if (!p)
			break;
		if (!strncmp(line, "{\"t\":", 5)) {
			m->frames_tracked++;
			last_t = line + 5;
			if (strstr(line, "\"gap\":true") && strstr(line, "\"gap\":true") < p)
				m->gaps++;
			char *dr = strstr(line, "\"dropped\":");
			if (dr && dr < p)
				m->dropped += strtoull(dr + 10, NULL, 10);
		}
	}
	if (last_t)
		m->duration_s = strtod(last_t, NULL);
	free(data);
	return 0;
}

/* A frames.y4m still under the writer's temporary name: cut after its last whole frame
 * and give it its final name. */
static void recover_frames(const char *dir, struct meta *m)
{
	DIR *dh = opendir(dir);
	struct dirent *e;
	char tmp[2400] = "", final_path[2200];

	if (!dh)
		return;
	while ((e = readdir(dh)))
		if (!strncmp(e->d_name, ".frames.y4m.tmp.", 16))
			snprintf(tmp, sizeof(tmp), "%s/%s", dir, e->d_name);
		else if (e->d_name[0] == '.' && strstr(e->d_name, ".tmp.")) {
			char stale[2400];

			/* A meta.json or BVH that was never committed: the old file stands. */
			snprintf(stale, sizeof(stale), "%s/%s", dir, e->d_name);
			unlink(stale);
		}
	closedir(dh);
	snprintf(final_path, sizeof(final_path), "%s/frames.y4m", dir);
	if (!*tmp) {
		if (access(final_path, F_OK) == 0)
			m->frames_written = m->frames_tracked;  /* closed before the crash */
		return;
	}
	int fd = open(tmp, O_RDWR | O_CLOEXEC);
	struct stat st;
	if (fd < 0 || fstat(fd, &st)) {
		if (fd >= 0)
			close(fd);
		return;
	}
	size_t len = (size_t)st.st_size, end = 0;
	uint8_t *data = len ? mmap(NULL, len, PROT_READ, MAP_SHARED, fd, 0) : MAP_FAILED;
	struct cap_y4m_header h;
	char err[128];

	if (data != MAP_FAILED && cap_y4m_parse_header(data, len, &h, err, sizeof(err)) == 0) {
		size_t off = h.header_bytes;

		end = off;
		for (;;) {
			size_t line;
			int64_t ts;
			bool has_ts;

			if (cap_y4m_parse_frame_line(data + off, len - off, &line, &ts, &has_ts, err, sizeof(err)) ||
			    off + line + h.frame_bytes > len)
				break;
			off += line + h.frame_bytes;
			end = off;
			m->frames_written++;
		}
	}
	if (data != MAP_FAILED)
		munmap(data, len);
	if (end && ftruncate(fd, (off_t)end) == 0 && fsync(fd) == 0 && rename(tmp, final_path) == 0)
		log_info("%s: kept %" PRIu64 " whole frames", final_path, m->frames_written);
	else
		unlink(tmp);   /* not even a header: nothing to keep */
	close(fd);
}

static void recover_one(struct daemon *d, const char *entry)
{
	char dir[2200], name[MOCAPD_NAME_MAX + 1], final_dir[2300], source[1100] = "";
	size_t n = strlen(entry);
	struct meta m = { .status = "recovered", .stage = "unknown" };

	snprintf(dir, sizeof(dir), "%s/%s", d->cfg.takes, entry);
	snprintf(name, sizeof(name), "%.*s", (int)(n - 9), entry + 1);  /* ".<name>.partial" */
	release_space(dir);
	if (recover_track(dir, &m, source, sizeof(source)))
		return;
	recover_frames(dir, &m);
	m.name = name;
	m.source = source;
	m.error = "the daemon stopped mid-take (crash or kill); recovered from track.jsonl";
	char result[600];

	process_bvh(dir, m.fps, result, sizeof(result));
	m.process = result;
	m.take_bvh = exists(dir, "take.bvh");
	if (write_meta(dir, &m) == 0 && publish(d->cfg.takes, dir, final_dir, sizeof(final_dir), name) == 0)
		log_warn("recovered take %s: %" PRIu64 " frames tracked, %" PRIu64 " recorded -> %s", name,
			 m.frames_tracked, m.frames_written, final_dir);
}

void take_recover_all(struct daemon *d)
{
	DIR *dh = opendir(d->cfg.takes);
	struct dirent *e;
	char names[64][MOCAPD_NAME_MAX + 16];
	int n = 0;

	if (!dh)
		return;
	while ((e = readdir(dh)) && n < 64) {
		size_t len = strlen(e->d_name);

		if (e->d_name[0] == '.' && len > 9 && len < sizeof(names[0]) &&
		    !strcmp(e->d_name + len - 8, ".partial"))
			snprintf(names[n++], sizeof(names[0]), "%s", e->d_name);
	}
	closedir(dh);
	for (int i = 0; i < n; i++)
		recover_one(d, names[i]);
}

static int cmp_str(const void *a, const void *b)
{
	return strcmp(*(char *const *)a, *(char *const *)b);
}

void take_list(struct daemon *d, char *buf, size_t len)
{
	DIR *dh = opendir(d->cfg.takes);
	struct dirent *e;
	char *names[512];
	size_t n = 0, o = 0;

	buf[0] = 0;
	if (!dh)
		return;
	while ((e = readdir(dh)) && n < 512)
		if (e->d_name[0] != '.' && take_name_ok(e->d_name))
			names[n++] = xstrdup(e->d_name);
	closedir(dh);
	qsort(names, n, sizeof(*names), cmp_str);
	for (size_t i = 0; i < n; i++) {
		if (o + strlen(names[i]) + 2 < len)
			o += (size_t)snprintf(buf + o, len - o, "%s%s", o ? " " : "", names[i]);
		free(names[i]);
	}
}

/* ---- texturing --------------------------------------------------------------------- */

/* Replaces meta.json's "texture" line (or makes a small meta.json) with the step's record. */
static int record_texture(const char *dir, const char *record)
{
	char path[2200];
	uint8_t *data = NULL;
	size_t len = 0;
	struct atomic_file af;
	char *cut = NULL;
	int err;

	snprintf(path, sizeof(path), "%s/meta.json", dir);
	if (access(path, F_OK) == 0 && file_read_all(path, &data, &len) == 0)
		cut = strstr((char *)data, "\n  \"texture\": ");
	if ((err = atomic_file_open(&af, path))) {
		free(data);
		return err;
	}
	if (cut)
		fprintf(af.fp, "%.*s\n  \"texture\": %s\n}\n", (int)(cut - (char *)data), (char *)data, record);
	else
		fprintf(af.fp, "{\n  \"texture\": %s\n}\n", record);
	free(data);
	return atomic_file_commit(&af);
}

static int select_role(const struct mo_motion *sk, const char *globs, enum tex_role role,
		       enum tex_role *roles, int **out, int *n_out)
{
	int n = globs && *globs ? mo_select_channels(sk, globs, NULL, 0) : 0;

	if (n < 0)
		return n;
	if (out) {
		*out = xcalloc((size_t)n + 1, sizeof(int));
		*n_out = mo_select_channels(sk, globs, *out, n);
	} else if (n > 0) {
		int *tmp = xcalloc((size_t)n, sizeof(int));

		mo_select_channels(sk, globs, tmp, n);
		for (int i = 0; i < n; i++)
			roles[tmp[i]] = role;
		free(tmp);
	}
	return n;
}

int take_texture(struct daemon *d, const char *take_dir, const char *sketch_path, char *why, size_t why_len)
{
	int64_t t0 = now_ns();
	char path[2200], record[2048];
	struct mo_motion *sketch = NULL, *data = NULL;
	struct tex_result *res = NULL;
	enum tex_role *role = NULL;
	bool *needed = NULL;
	int *map = NULL, *match = NULL, n_match = 0, err, written = 0;
	struct tex_options o;

	snprintf(path, sizeof(path), "%s/take.bvh", take_dir);
	if ((err = mo_bvh_read(path, NULL, &data))) {
		snprintf(why, why_len, "%s: %s", path, strerror(-err));
		goto done;
	}
	if ((err = mo_bvh_read(sketch_path, NULL, &sketch))) {
		snprintf(why, why_len, "sketch %s: %s", sketch_path, strerror(-err));
		goto done;
	}
	role = xcalloc((size_t)sketch->n_channels, sizeof(*role));
	needed = xcalloc((size_t)sketch->n_channels, sizeof(*needed));
	map = xcalloc((size_t)sketch->n_channels, sizeof(*map));
	if (select_role(sketch, d->cfg.match, TEX_UNTOUCHED, role, &match, &n_match) <= 0 ||
	    select_role(sketch, d->cfg.texture, TEX_TEXTURED, role, NULL, NULL) < 0 ||
	    select_role(sketch, d->cfg.synthesize, TEX_SYNTHESIZED, role, NULL, NULL) < 0) {
		err = -EINVAL;
		snprintf(why, why_len, "the sketch %s has no channel matching match=%s (or a bad selection)",
			 sketch_path, d->cfg.match);
		goto done;
	}
	for (int c = 0; c < sketch->n_channels; c++)
		needed[c] = role[c] != TEX_UNTOUCHED;
	for (int i = 0; i < n_match; i++)
		needed[match[i]] = true;
	if ((err = tex_map_channels(sketch, data, NULL, needed, map, why, why_len)))
		goto done;
	tex_options_default(&o);
	o.paths = d->cfg.paths;
	const int *maps[1] = { map };
	const struct mo_motion *datas[1] = { data };
	struct tex_problem pb = { .sketch = sketch, .n_data = 1, .data = datas, .map = maps,
				  .match = match, .n_match = n_match, .role = role };
	if ((err = tex_run(&pb, &o, &res))) {
		snprintf(why, why_len, "texturing failed (see the log)");
		goto done;
	}
	for (int i = 0; i < tex_result_count(res); i++) {
		snprintf(path, sizeof(path), "%s/textured-%d.bvh", take_dir, i + 1);
		if ((err = mo_bvh_write(tex_result_motion(res, i), path))) {
			snprintf(why, why_len, "%s: %s", path, strerror(-err));
			goto done;
		}
		written++;
	}
	err = 0;
done:;
	char sk[1100], wy[600], pv[700] = "";
	double tex_ms = (double)(now_ns() - t0) * 1e-6;

	/* The headless preview: images of the sketch beside the first result. */
	if (!err && written && d->cfg.preview_images) {
		char rec[600];

		take_preview(take_dir, sketch_path, rec, sizeof(rec));
		snprintf(pv, sizeof(pv), ", \"preview\": %s", rec);
	}
	json_escape(sketch_path, sk, sizeof(sk));
	json_escape(err ? why : "", wy, sizeof(wy));
	snprintf(record, sizeof(record), "{\"ms\": %.1f, \"sketch\": \"%s\", \"results\": %d%s%s%s%s}",
		 tex_ms, sk, written, err ? ", \"error\": \"" : "", wy, err ? "\"" : "", pv);
	if (record_texture(take_dir, record))
		log_warn("%s: could not record the texture step in meta.json", take_dir);
	if (err)
		log_warn("texture %s: %s", take_dir, why);
	else
		log_info("texture %s: %d results in %.0f ms%s", take_dir, written, tex_ms,
			 *pv ? " (and the preview images)" : "");
	tex_result_destroy(res);
	mo_motion_destroy(sketch);
	mo_motion_destroy(data);
	free(role);
	free(needed);
	free(map);
	free(match);
	return err;
}
