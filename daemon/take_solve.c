/* SPDX-License-Identifier: MIT */
/* take_solve: the process step's second half. The live track ran on the configured
 * skeleton; after the take this dancer's joint locations are solved on the take's first
 * frames (skeleton_solve/, thesis 2.3) and every recorded frame is tracked again with the
 * solved body, so take.bvh has the dancer's proportions. It works from the take directory
 * alone (frames.y4m for the pixels, track.jsonl for which source frame each recorded frame
 * was and where the gaps are), on the texture worker, never on the per-frame path. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"
#include "daemon/stages.h"

#include <errno.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "common/atomic_file.h"
#include "common/file.h"
#include "common/log.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "skeleton_solve/skeleton_solve.h"

/* What track.jsonl says about one frame the tracking thread saw. */
struct seen {
	int64_t ts;
	uint64_t seq;
	bool gap;
};

/* The frame lines of track.jsonl, in order, and its header's frame rate (kept in *fps when
 * it has none), so take.bvh from the re-track puts frames where the live one did. Returns
 * how many (0: none or unreadable). */
static size_t read_seen(const char *dir, struct seen **out, double *fps, struct take_solve_info *info)
{
	char path[2200];
	uint8_t *data = NULL;
	size_t len = 0, n = 0, cap = 0;
	struct seen *v = NULL;

	*out = NULL;
	snprintf(path, sizeof(path), "%s/track.jsonl", dir);
	if (file_read_all(path, &data, &len))
		return 0;
	for (char *line = (char *)data, *nl; *line; line = nl + 1) {
		if (!(nl = strchr(line, '\n')))
			break;
		*nl = 0;
		char *ts = strstr(line, "\"ts_ns\":"), *seq = strstr(line, "\"seq\":");
		char *hf = strstr(line, "\"fps\":");

		if (!strncmp(line, "{\"header\":", 10) && hf && strtod(hf + 6, NULL) > 1)
			*fps = strtod(hf + 6, NULL);

		if (strncmp(line, "{\"t\":", 5) || !ts || !seq)
			continue;
		if (n == cap)
			v = xreallocarray(v, cap = cap ? 2 * cap : 1024, sizeof(*v));
		v[n++] = (struct seen){ strtoll(ts + 8, NULL, 10), strtoull(seq + 6, NULL, 10),
					strstr(line, "\"gap\":true") != NULL };
		char *iou = strstr(line, "\"iou\":");

		if (iou) {   /* the live track's, beside the re-track's in meta.json */
			info->live_mean_iou += strtod(iou + 6, NULL);
			info->live_iou_n++;
		}
	}
	free(data);
	if (info->live_iou_n)
		info->live_mean_iou /= (double)info->live_iou_n;
	*out = v;
	return n;
}

/* The track.jsonl line of the next recorded frame, timestamp ts, or NULL (the tracking
 * ring dropped it). Both files are in recording order, but timestamps are not monotonic (a
 * replay clip starts again from 0 after its gap), so the lines are followed in order: the
 * next unmatched line, or one a few lines on (frames the writer's ring dropped). */
static const struct seen *match(const struct seen *s, size_t n, size_t *k, int64_t ts)
{
	for (size_t j = *k; j < n && j < *k + 8; j++)
		if (s[j].ts == ts) {
			*k = j + 1;
			return &s[j];
		}
	return NULL;
}

static int open_frames(const char *dir, struct cap_source **src)
{
	char uri[2300];

	snprintf(uri, sizeof(uri), "file:%s/frames.y4m", dir);
	return cap_open(&(struct cap_config){ .uri = uri }, src);
}

static double ms_since(int64_t t0)
{
	return (double)(now_ns() - t0) * 1e-6;
}

/* This thread's CPU time: what each part of the re-track costs, whatever else the machine
 * runs beside it. */
static int64_t cpu_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Reads the solve's frames: from the first recorded frame the tracker also saw (its
 * sequence number gives the start pose), n of them at most, up to the first gap. Frames
 * are copied (luma only, all the solver reads). Returns how many, or a negative errno. */
static int read_solve_frames(const char *dir, const struct seen *seen, size_t n_seen, unsigned n,
			     uint8_t **luma, struct frame *frames, uint64_t *first_seq, char *why, size_t why_len)
{
	struct cap_source *src = NULL;
	const struct frame *f;
	size_t k = 0;
	int got = 0, err;

	if ((err = open_frames(dir, &src))) {
		snprintf(why, why_len, "frames.y4m: %s", strerror(-err));
		return err;
	}
	while (got < (int)n && cap_next(src, -1, &f) == 0) {
		const struct seen *s = match(seen, n_seen, &k, f->timestamp_ns);

		if (!got && !s) {
			cap_release(src, f);
			continue;   /* recorded before the tracker picked the take up */
		}
		if (got && s && s->gap) {
			cap_release(src, f);
			break;      /* the dancer's pose is not known across a gap */
		}
		if (!got)
			*first_seq = s->seq;
		luma[got] = xmalloc((size_t)f->width * f->height);
		for (unsigned y = 0; y < f->height; y++)
			memcpy(luma[got] + (size_t)y * f->width, f->luma + (size_t)y * f->stride, f->width);
		frames[got] = (struct frame){ .luma = luma[got], .width = f->width, .height = f->height,
					      .stride = f->width, .timestamp_ns = f->timestamp_ns };
		got++;
		cap_release(src, f);
	}
	cap_close(src);
	return got;
}

/* One recorded frame of the re-track, in frames.y4m's order: its place in the file, the
 * source sequence and gap as the live track saw them, and its track.jsonl line (NULL: the
 * tracking ring dropped it). */
struct rec {
	size_t file_index;
	int64_t ts;
	uint64_t seq;
	bool gap;
	const struct seen *s;
};

/* A run of recorded frames tracked by one tracker, on its own thread, into its own lines. */
struct segment {
	const struct body_model *sb;
	const struct stage_config *sc;
	const char *dir;
	const struct rec *recs;
	size_t first, end;        /* recs[first..end): from a gap (but the first) to one */
	int64_t ts0;              /* of track.jsonl's first frame, for "t" */
	/* out */
	char *buf;                /* its retrack.jsonl lines */
	size_t len;
	size_t frames, poses, lost, recovered, iou_n;
	double iou_sum, read_cpu_ms, track_cpu_ms, write_cpu_ms;
	int err;
	char why[200];
};

static void *segment_run(void *arg)
{
	struct segment *g = arg;
	struct cap_source *src = NULL;
	const struct frame *f;
	void *state = NULL;
	FILE *out = open_memstream(&g->buf, &g->len);
	const int nc = g->sb->skel->n_channels;
	size_t fi = 0, i = g->first;
	int err;

	if (!out) {
		g->err = -errno;
		snprintf(g->why, sizeof(g->why), "re-track: %s", strerror(errno));
		return NULL;
	}
	if ((err = stage_kinematic_chain.create(g->sc, &state))) {
		snprintf(g->why, sizeof(g->why), "re-track: cannot make the tracker on the solved body: %s",
			 strerror(-err));
		goto done;
	}
	if ((err = open_frames(g->dir, &src))) {
		snprintf(g->why, sizeof(g->why), "re-track: frames.y4m: %s", strerror(-err));
		goto done;
	}
	stage_kinematic_chain.reset(state);
	int64_t c0 = cpu_ns(), c1, c2;

	while (i < g->end && (err = cap_next(src, -1, &f)) == 0) {
		const struct rec *r = &g->recs[i];

		if (fi++ != r->file_index) {
			cap_release(src, f);   /* before this segment */
			continue;
		}
		c1 = cpu_ns();
		g->read_cpu_ms += (double)(c1 - c0) * 1e-6;
		if (f->timestamp_ns != r->ts) {
			cap_release(src, f);
			err = -EIO;
			snprintf(g->why, sizeof(g->why), "re-track: frames.y4m changed while it was read");
			goto done;
		}
		struct stage_result res = { .quality = -1 };
		struct frame copy = *f;

		copy.sequence = r->seq;
		/* The segment's first frame is a start anyway, from the truth's pose at that gap,
		 * as in one segment. */
		copy.flags = (copy.flags & ~FRAME_GAP) | (r->gap && i > g->first ? FRAME_GAP : 0);
		g->frames++;
		int ferr = stage_kinematic_chain.frame(state, &copy, &res);

		c2 = cpu_ns();
		g->track_cpu_ms += (double)(c2 - c1) * 1e-6;
		if (ferr == 0 && res.have_pose) {
			fprintf(out, "{\"t\":%.6f,\"ts_ns\":%" PRId64 ",\"seq\":%" PRIu64 ",\"dropped\":0%s,"
				"\"pose\":{\"status\":\"%s\",\"q\":%.3f,\"iter\":%u,\"rms\":%.3f,\"ch\":[",
				(double)(f->timestamp_ns - g->ts0) * 1e-9, f->timestamp_ns, r->seq,
				r->gap ? ",\"gap\":true" : "", res.pose_status, res.quality,
				res.iterations, res.pose_rms);
			for (int c = 0; c < nc; c++)
				fprintf(out, "%s%.6g", c ? "," : "", res.pose[c]);
			fputc(']', out);
			if (res.have_iou) {
				fprintf(out, ",\"iou\":%.3f,\"lost\":%s,\"recovered\":%s", res.iou,
					res.lost ? "true" : "false", res.recovered ? "true" : "false");
				g->iou_sum += res.iou;
				g->iou_n++;
				g->lost += res.lost;
				g->recovered += res.recovered;
			}
			fputs("}}\n", out);
			g->poses++;
		}
		cap_release(src, f);
		i++;
		c0 = cpu_ns();
		g->write_cpu_ms += (double)(c0 - c2) * 1e-6;
	}
	if (i < g->end) {
		if (!err)
			err = -EIO;
		snprintf(g->why, sizeof(g->why), "re-track: frames.y4m: %s", strerror(-err));
	} else {
		err = 0;
	}
done:
	if (fclose(out) && !err) {
		err = -ENOMEM;
		snprintf(g->why, sizeof(g->why), "re-track: %s", strerror(-err));
	}
	cap_close(src);
	stage_kinematic_chain.destroy(state);
	g->err = err;
	return NULL;
}

/* The recorded frames from the first one the tracker saw, with their sequence and gaps as
 * the live track saw them (a frame the live track dropped follows the one before it). */
static int list_frames(const char *dir, const struct seen *seen, size_t n_seen, struct rec **out, size_t *n)
{
	struct cap_source *src = NULL;
	const struct frame *f;
	struct rec *v = NULL;
	size_t k = 0, cap = 0, fi = 0;
	uint64_t seq = 0;
	int err;

	*n = 0;
	if ((err = open_frames(dir, &src)))
		return err;
	while ((err = cap_next(src, -1, &f)) == 0) {
		const struct seen *s = match(seen, n_seen, &k, f->timestamp_ns);

		if (*n || s) {
			if (*n == cap)
				v = xreallocarray(v, cap = cap ? 2 * cap : 1024, sizeof(*v));
			bool gap = s && s->gap && *n;

			seq = s ? s->seq : seq + 1;
			v[(*n)++] = (struct rec){ fi, f->timestamp_ns, seq, gap, s };
		}
		fi++;
		cap_release(src, f);
	}
	cap_close(src);
	*out = v;
	return err == -ENODATA ? 0 : err;
}

/* Where segment k of n_seg (k >= 1) starts: the gap nearest to k/n_seg of the frames, within
 * half a segment either side and after `after`; 0: none. The tracker restarts from the
 * truth's pose at a gap anyway, so a split there changes no pose. (A split elsewhere, the
 * second segment started from the live track's pose of that frame, was tried on the hop
 * fixture and lost the track: 7.99 px against 5.88, lost 23 frames against 4.) */
static size_t split_at(const struct rec *recs, size_t n, unsigned k, unsigned n_seg, size_t after)
{
	size_t target = n * k / n_seg, w = n / n_seg / 2;

	for (size_t d = 0; d <= w; d++)
		for (int sgn = -1; sgn <= 1; sgn += 2) {
			size_t j = sgn < 0 ? target - (d <= target ? d : target) : target + d;

			if (j > after && j < n && recs[j].gap)
				return j;
		}
	return 0;
}

/* Every recorded frame from the first one the tracker saw, tracked again by the
 * kinematic-chain stage on the solved body, one retrack.jsonl line each: in up to n_seg
 * segments at once (after stop the live tracking thread is idle, so the second core is
 * free), each but the first starting at a gap, where the tracker restarts from the truth's
 * pose anyway: the poses are those of one segment. A take without gaps (a camera) is
 * tracked in one. Each segment's lines are kept in memory (about 0.7 kB a frame) and
 * written in order. */
static int retrack(const struct body_model *sb, const char *dir, unsigned w, unsigned h, double fps,
		   const char *bg_dir, double bg_flat, const struct seen *seen, size_t n_seen,
		   unsigned n_seg, struct take_solve_info *info)
{
	struct stage_config sc = { .width = w, .height = h, .fps = fps, .model = sb,
				   .bg_dir = bg_dir && *bg_dir ? bg_dir : NULL, .bg_flat = bg_flat };
	struct atomic_file af = { 0 };
	struct rec *recs = NULL;
	struct segment g[8] = { 0 };
	pthread_t th[8];
	bool started[8] = { false };
	char path[2200], note[400] = "";
	size_t n = 0;
	unsigned ns = 0;
	double iou_sum = 0;
	int err;

	if ((err = list_frames(dir, seen, n_seen, &recs, &n))) {
		snprintf(info->why, sizeof(info->why), "re-track: frames.y4m: %s", strerror(-err));
		goto done;
	}
	/* The header's note: what background the stage used (made once more, here). */
	void *probe = NULL;

	sc.note = note, sc.note_len = sizeof(note);
	if ((err = stage_kinematic_chain.create(&sc, &probe))) {
		snprintf(info->why, sizeof(info->why), "re-track: cannot make the tracker on the solved body: %s",
			 strerror(-err));
		goto done;
	}
	stage_kinematic_chain.destroy(probe);
	sc.note = NULL, sc.note_len = 0;
	/* Segments of at least 30 frames (a second): a start costs a frame's track. */
	n_seg = n_seg < 1 ? 1 : n_seg > 8 ? 8 : n_seg;
	while (n_seg > 1 && n / n_seg < 30)
		n_seg--;
	g[0] = (struct segment){ .sb = sb, .sc = &sc, .dir = dir, .recs = recs, .first = 0, .ts0 = seen[0].ts };
	ns = 1;
	for (unsigned k = 1; k < n_seg; k++) {
		size_t j = split_at(recs, n, k, n_seg, g[ns - 1].first);

		if (j) {
			g[ns] = g[0];
			g[ns++].first = j;
		}
	}
	for (unsigned k = 0; k < ns; k++)
		g[k].end = k + 1 < ns ? g[k + 1].first : n;
	for (unsigned k = 1; k < ns; k++) {
		int e = pthread_create(&th[k], NULL, segment_run, &g[k]);

		if (e) {   /* tracked on this thread instead, after the first */
			log_warn("re-track: no thread for segment %u: %s", k, strerror(e));
			continue;
		}
		started[k] = true;
	}
	segment_run(&g[0]);
	for (unsigned k = 1; k < ns; k++) {
		if (started[k])
			pthread_join(th[k], NULL);
		else
			segment_run(&g[k]);
	}
	info->retrack_segments = ns;
	for (unsigned k = 0; k < ns; k++) {
		info->retrack_frames += g[k].frames;
		info->poses += g[k].poses;
		info->iou_n += g[k].iou_n;
		info->lost += g[k].lost;
		info->recovered += g[k].recovered;
		iou_sum += g[k].iou_sum;
		info->read_cpu_ms += g[k].read_cpu_ms;
		info->track_cpu_ms += g[k].track_cpu_ms;
		info->write_cpu_ms += g[k].write_cpu_ms;
		if (g[k].err && !err) {
			err = g[k].err;
			snprintf(info->why, sizeof(info->why), "%s", g[k].why);
		}
	}
	if (err)
		goto done;
	if (!info->poses) {
		err = -ENODATA;
		snprintf(info->why, sizeof(info->why), "re-track: no pose tracked");
		goto done;
	}
	snprintf(path, sizeof(path), "%s/retrack.jsonl", dir);
	if ((err = atomic_file_open(&af, path))) {
		snprintf(info->why, sizeof(info->why), "re-track: %s: %s", path, strerror(-err));
		goto done;
	}
	fprintf(af.fp, "{\"header\":{\"version\":1,\"retrack_of\":\"track.jsonl\",\"width\":%u,\"height\":%u,"
		"\"fps\":%.3f,\"stage\":\"%s\",\"skeleton\":\"skeleton-solved.bvh\",\"background\":\"%s\"}}\n",
		w, h, fps, stage_kinematic_chain.name, note);
	for (unsigned k = 0; k < ns; k++)
		fwrite(g[k].buf, 1, g[k].len, af.fp);
	info->mean_iou = info->iou_n ? iou_sum / (double)info->iou_n : -1;
	if ((err = atomic_file_commit(&af)))
		snprintf(info->why, sizeof(info->why), "re-track: %s: %s", path, strerror(-err));
done:
	atomic_file_abort(&af);
	for (unsigned k = 0; k < 8; k++)
		free(g[k].buf);
	free(recs);
	return err;
}

int take_solve_retrack(const struct body_model *bm, const char *dir, unsigned solve_frames,
		       const char *bg_dir, double bg_flat, double fps, const struct trk_camera *cam0,
		       unsigned threads, bool chain, struct take_solve_info *info)
{
	struct seen *seen = NULL;
	size_t n_seen;
	uint8_t **luma = xcalloc(solve_frames + 1, sizeof(*luma));
	struct frame *frames = xcalloc(solve_frames + 1, sizeof(*frames));
	const struct frame **fp = xcalloc(solve_frames + 1, sizeof(*fp));
	struct skel_planar *sp = NULL;
	struct trk_bg *bg = NULL;
	struct skel_take st = { 0 };
	struct mo_xform *world = xcalloc((size_t)bm->skel->n_joints, sizeof(*world));
	double *values0 = xcalloc((size_t)bm->skel->n_channels + 1, sizeof(double));
	struct trk_camera cam = { 0 }; /* focal 0: scaled orthographic unless set */
	char path[2200];
	int got = 0, err;
	int64_t t0;

	memset(info, 0, sizeof(*info));
	info->joints = bm->skel->n_joints;
	info->solve_method = chain ? "chain" : "planar";
	snprintf(path, sizeof(path), "%s/frames.y4m", dir);
	if (access(path, R_OK)) {
		snprintf(info->why, sizeof(info->why), "no frames.y4m (record_frames=no): nothing to solve on");
		err = -ENOENT;
		goto done;
	}
	if (!(n_seen = read_seen(dir, &seen, &fps, info))) {
		snprintf(info->why, sizeof(info->why), "track.jsonl has no frames");
		err = -ENODATA;
		goto done;
	}
	got = read_solve_frames(dir, seen, n_seen, solve_frames, luma, frames, &info->first_seq, info->why,
				sizeof(info->why));
	if (got < 0) {
		err = got;
		got = 0;
		goto done;
	}
	info->solve_frames = (unsigned)got;
	if (got < 3) {
		snprintf(info->why, sizeof(info->why), "only %d frames before the first gap (3 needed)", got);
		err = -ENODATA;
		goto done;
	}
	for (int i = 0; i < got; i++)
		fp[i] = &frames[i];
	/* The pose the live track started the take from, and its camera. */
	body_model_start_pose(bm, info->first_seq, values0);
	mo_fk(bm->skel, values0, world);
	if (bm->camera) {
		body_model_camera(bm, world[0].t, frames[0].width, frames[0].height, 0, &cam);
	} else if (cam0) {
		cam = *cam0;   /* fitted to the calibration pose by the live track */
	} else {
		snprintf(info->why, sizeof(info->why), "no camera: the live track never fitted one");
		err = -ENODATA;
		goto done;
	}
	struct skel_planar_config pc = { .width = frames[0].width, .height = frames[0].height };

	t0 = now_ns();
	if (chain) {
		/* mocap solve --chain's settings: the live stage's tracker (scale held, the
		 * silhouette of the take's background where it has one) searching bone lengths */
		unsigned w = frames[0].width, h = frames[0].height;

		if ((bg_dir && *bg_dir) || bg_flat >= 0) {
			if ((err = trk_bg_create(w, h, &bg))) {
				snprintf(info->why, sizeof(info->why), "solver: %s", strerror(-err));
				goto done;
			}
			if (bg_dir && *bg_dir)
				err = stage_chain_load_background(bg_dir, w, h, bg);
			else
				trk_bg_set_flat(bg, bg_flat);
			if (err) {
				snprintf(info->why, sizeof(info->why), "solver: background %s: %s", bg_dir, strerror(-err));
				goto done;
			}
		}
		struct skel_chain_config cc = {
			.method = SKEL_CHAIN_SEARCH, .bg = bg, .hold = bm->held,
			.track = { .width = w, .height = h, .iterations = 8, .prior = 1e-3, .scale_prior = 1e6,
				   .silhouette = bg ? 1 : 0, .coverage = bg ? 0.3 : 0 },
		};
		info->solve_ran = true;
		err = skel_solve_take_chain(&cc, fp, got, bm->skel, values0, &cam, bm->caps, bm->n_caps, &st);
	} else {
		if ((err = skel_planar_create(&pc, &sp))) {
			snprintf(info->why, sizeof(info->why), "solver: %s", strerror(-err));
			goto done;
		}
		info->solve_ran = true;
		err = skel_solve_take(sp, fp, got, bm->skel, values0, &cam, bm->caps, bm->n_caps, bm->held, &st);
	}
	info->solve_ms = ms_since(t0);
	info->solve_err = err;
	if (err) {
		snprintf(info->why, sizeof(info->why), "%s", err == -ENODATA
			 ? "no joint solved on the first frames (the limbs did not move enough, or the start pose is off)"
			 : "the solver refused the input (see the log)");
		goto done;
	}
	info->joints_solved = st.n_solved;
	size_t o = 0;

	for (int j = 0; j < bm->skel->n_joints && st.fits; j++)
		if (st.fits[j].status == SKEL_SOLVED && o + strlen(bm->skel->joints[j].name) + 2 < sizeof(info->solved_names))
			o += (size_t)snprintf(info->solved_names + o, sizeof(info->solved_names) - o, "%s%s",
					      o ? "," : "", bm->skel->joints[j].name);
	/* The solved body in place of the configured one; truth and camera stay. */
	struct body_model sb = *bm;

	sb.skel = st.skel, sb.body = st.body, sb.map = st.map, sb.n_free = st.n_free;
	sb.caps = st.caps, sb.n_caps = st.n_caps, sb.init_frame = 0;
	t0 = now_ns();
	err = retrack(&sb, dir, frames[0].width, frames[0].height, fps, bg_dir, bg_flat, seen, n_seen, threads, info);
	info->retrack_ms = ms_since(t0);
	if (!err && (err = take_write_skeleton(dir, "skeleton-solved.bvh", st.skel, values0)))
		snprintf(info->why, sizeof(info->why), "skeleton-solved.bvh: %s", strerror(-err));
	info->retracked = !err;
done:
	skel_take_release(&st);
	skel_planar_destroy(sp);
	trk_bg_destroy(bg);
	for (int i = 0; i < got; i++)
		free(luma[i]);
	free(luma);
	free(frames);
	free(fp);
	free(seen);
	free(world);
	free(values0);
	return err;
}
