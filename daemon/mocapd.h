/* SPDX-License-Identifier: MIT */
/* mocapd: what the daemon's files share: configuration, the pipeline state, the take. */
#pragma once
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "capture/capture.h"
#include "skeleton_solve/body_setup.h"
#include "daemon/stages.h"

#define MOCAPD_NAME_MAX 64

struct disp_live;
struct disp_view;
struct calib;

struct mocapd_config {
	char source[1024];        /* "" or "auto": first camera, else the bundled clip */
	char takes[1024];         /* take directories go here */
	char control[512];        /* control socket path */
	char control_group[64];   /* group of the control socket, "" = the daemon's */
	char sketch[1024];        /* "" = the shipped default sketch */
	char match[512], texture[512], synthesize[512];   /* texture channel selections */
	int paths;                /* P textured results */
	bool headless;
	bool record_frames;       /* frames.y4m in each take */
	bool preview_images;      /* preview-1..3.png in each textured take (offscreen render) */
	bool global_motion;       /* the affine global-motion stage (else no per-frame tracking) */
	char tracking[32];        /* auto | kinematic-chain | global-motion | none */
	char body_init[1024];     /* skeleton BVH of the body to track (its capsules, start pose) */
	char body_truth[1024];    /* render truth file: camera, and the pose of every clip frame */
	char body_camera[1024];   /* camera only (render truth format); pose = body_init's frame */
	char body_background[64]; /* auto | calibration | flat:LEVEL | none: the body stage's
				   * empty scene (silhouette drift control, loss detection) */
	unsigned max_width, max_height;  /* largest frame the rings hold */
	unsigned ring_frames;     /* frames between capture and tracking */
	double watchdog_stale_s;  /* a stage silent this long stops the watchdog pings */
	unsigned calibrate_frames; /* empty-scene frames in the background model */
	unsigned solve_frames;    /* process step: skeleton solved on a take's first N frames,
				   * then the take re-tracked with it; 0: neither */
	bool retrack_always;      /* the re-track replaces the live take.bvh even when it fits
				   * the silhouette worse (default: only when not worse) */
	unsigned retrack_threads; /* the re-track in this many segments at once (1-8) */
	bool solve_chain;         /* solve_method=chain: the process step solves through the
				   * tracker's chain (skel_solve_take_chain, a bone-length search on
				   * the silhouette fit) instead of the planar factorization */
};

void config_defaults(struct mocapd_config *c);
/* Sets one key ("source", "record_frames", ...; '-' and '_' alike). Returns 0 or -EINVAL
 * with a reason in err. */
int config_set(struct mocapd_config *c, const char *key, const char *value, char *err, size_t err_len);
/* Parses INI text held in data[0..len) (need not be NUL-terminated; keys at the top or
 * under [mocapd], other sections ignored, '#' and ';' comments, at most 198 characters a
 * line). *c changes only if every line is good. Returns 0, or -EINVAL with one line
 * "NAME:LINE: reason" in err (never logs). */
int config_parse(struct mocapd_config *c, const char *name, const uint8_t *data, size_t len,
		 char *err, size_t err_len);
/* Reads an INI file with config_parse. Returns 0, -ENOENT (not logged), or another
 * negative errno (logged with the file, and the line if it is the text's fault). */
int config_load(struct mocapd_config *c, const char *path);
/* Checks a body_background value; for flat:LEVEL sets *level (else -1; level may be NULL).
 * Returns 0 or -EINVAL. */
int body_background_parse(const char *v, double *level);

/* A take being recorded. Created by the main thread on `start`. Which frames belong to it
 * is decided once, by the capture thread, as each frame is handed on: it tags the frame
 * (struct frame's tag, take_tag_in()) while the take is open and not `stopping`, and sets
 * `captured_all` when it first sees `stopping`. The track and write threads obey the tag:
 * each writes exactly the tagged frames it pops, opens its file on the first, and closes
 * it once no tagged frame can still come (a later-tagged frame popped, or the ring empty
 * after captured_all), then sets its *_done flag. So track.jsonl and frames.y4m hold the
 * same frames, less only what a ring dropped or a disk refused (frames_captured counts
 * the tagged ones). The main thread frees the take after both are done. */
struct take {
	char name[MOCAPD_NAME_MAX + 1];
	uint64_t id;               /* 1, 2, ... in this run; set before the take is published */
	atomic_bool captured_all;  /* capture thread: no frame after this is the take's */
	atomic_uint_fast64_t frames_captured;  /* frames the capture thread tagged as the take's */
	char dir[2048];            /* <takes>/.<name>.partial until processed, then <takes>/<name> */
	char final_dir[2048];
	int64_t start_ns;          /* CLOCK_MONOTONIC */
	int64_t start_wall_s;
	int64_t stop_ns;
	atomic_bool stopping;
	atomic_bool track_done, write_done;
	atomic_uint_fast64_t frames_tracked, frames_written, dropped, gaps;
	atomic_uint_fast64_t lost, recovered;   /* body frames the tracker lost / recovered */
	atomic_int error;          /* first write error (-ENOSPC ...): recording stopped */
	char error_what[64];       /* which file, set before error */
	atomic_bool track_failed, frames_failed;  /* that file stopped; the other goes on */
	unsigned width, height;
	double fps;
	char calib_json[700];      /* the calibration this take was recorded after, "" none */
	/* Set by the tracking thread when it makes the take's body stage, read by the process
	 * step after track_done: the background the live track used (the re-track uses it too). */
	bool bg_known;
	char bg_dir[1100];         /* calibrate's directory, "" none */
	double bg_flat;            /* a flat level, -1 none */
	char bg_note[400];
	bool have_cam0;            /* the camera of the take's first pose (tracking thread) */
	struct trk_camera cam0;
};

struct daemon {
	struct mocapd_config cfg;
	const char *config_path;
	int argc;
	char **argv;
	atomic_bool quit;

	/* source */
	char source_uri[1100];
	char source_why[256];
	char source_desc[256];
	struct cap_ring *track_ring, *write_ring;
	atomic_bool source_ok;
	atomic_bool camera_lost;
	atomic_uint_fast64_t frames, dropped, gaps, disconnects;
	atomic_uint fps_milli;
	atomic_int_fast64_t last_gap_ts; /* timestamp of the last frame after a gap */
	atomic_int_fast64_t capture_beat_ns, track_beat_ns, write_beat_ns;

	/* take */
	pthread_mutex_t mu;        /* guards take, last_take, state_note */
	pthread_cond_t cond;       /* take threads acknowledge a stop */
	struct take *take;
	char last_take[MOCAPD_NAME_MAX + 1];
	char state_note[256];      /* why the last take ended as it did (disk full, ...) */
	unsigned take_counter;
	uint64_t take_ids;         /* main thread: the last take's id */
	atomic_int quality_milli;  /* last frame's stage quality x 1000, -1 none */
	const struct tracking_stage *stage;
	struct body_model model;   /* loaded at start when the body tracker is configured */
	bool have_model;
	char body_note[300];       /* why there is (no) body tracking, for status and meta.json */
	atomic_int_fast64_t arrival_ns[256];  /* when capture handed frame seq & 255 on */
	atomic_int_fast64_t latency_us;       /* last frame: hand-off to pose available */
	char bg_note[400];         /* under mu: the background the current/last take's body
				    * stage uses, set by the tracking thread at a take's start */

	/* texture worker */
	pthread_mutex_t job_mu;
	pthread_cond_t job_cond;
	struct job *jobs;
	atomic_int jobs_pending;
	char job_note[256];        /* the last job's outcome, for status */

	/* calibration (calib.c) */
	_Atomic(struct calib *) calib;  /* collecting, or NULL */
	char calib_json[700];      /* under mu: the last calibration's record, "" none */

	/* preview window (screen.c), main thread only unless noted */
	struct disp_live *live;    /* hand-over the capture and tracking threads put into */
	struct disp_view *view;
	bool playback;             /* showing sketch vs results, not live */
	int64_t playback_until;
	int64_t last_draw_ns;
#define SCREEN_MAX_FIGURES 5
	struct mo_motion *pb_motion[SCREEN_MAX_FIGURES];
	atomic_uint playbacks;     /* playbacks shown, for status */
	bool preview_pending;      /* under mu: the worker textured preview_dir */
	char preview_dir[2048], preview_sketch[1024];
};

int64_t now_ns(void);

/* The tag of frames in take t; a frame captured before it has a smaller tag, one captured
 * after it a larger one (the capture thread's tags never decrease). */
static inline uint64_t take_tag_in(const struct take *t)
{
	return 2 * t->id - 1;
}

/* pipeline.c: the capture, track and write threads. */
int pipeline_start(struct daemon *d);
void pipeline_stop(struct daemon *d);
/* Frees the body model; after jobs_stop (the process step uses it). */
void pipeline_release_model(struct daemon *d);
/* Picks the source as the config says, logging which and why. */
void pipeline_choose_source(struct daemon *d);

/* take.c: take directories, meta.json, recovery, processing and texturing. */
int take_name_ok(const char *name);
/* Creates the partial directory and the first meta.json. Returns 0 or a negative errno,
 * with a reason in why. */
int take_begin(struct daemon *d, struct take *t, char *why, size_t why_len);
/* Once both threads are done: the process step, meta.json, rename to the final name.
 * Runs on the texture worker. */
void take_finish(struct daemon *d, struct take *t);
/* Every ".<name>.partial" under takes/ left by a crash becomes a take marked recovered. */
void take_recover_all(struct daemon *d);
/* Writes textured-<n>.bvh from take.bvh and the sketch; records the step in meta.json.
 * Returns 0 or a negative errno, with the reason in why. */
int take_texture(struct daemon *d, const char *take_dir, const char *sketch, char *why, size_t why_len);
/* Writes "name name ..." of complete takes into buf. */
void take_list(struct daemon *d, char *buf, size_t len);

/* take_bvh.c: take.bvh from track.jsonl's poses and the take's skeleton.bvh. */
struct take_bvh_info {
	size_t frames;   /* in take.bvh */
	size_t poses;    /* tracked poses read */
	size_t filled;   /* frames between them, interpolated or held */
	double fps;
};
/* Returns 0, -ENOENT (no skeleton.bvh: no body tracker ran), -ENODATA (no poses) or another
 * negative errno; why says which. fps_hint is used when track.jsonl's header has none. */
int take_bvh_from_track(const char *dir, double fps_hint, struct take_bvh_info *info, char *why,
			size_t why_len);
/* The same from other files of the take (the process step's re-track: skeleton-solved.bvh
 * and retrack.jsonl, lines of track.jsonl's format). */
int take_bvh_from_files(const char *dir, const char *skel_name, const char *track_name, double fps_hint,
			struct take_bvh_info *info, char *why, size_t why_len);
/* dir/name (skeleton.bvh, skeleton-solved.bvh): the hierarchy poses are on, one frame
 * (pose, or zeros). */
int take_write_skeleton(const char *dir, const char *name, const struct mo_motion *skel, const double *pose);

/* take_solve.c: the process step's skeleton solve and re-track. */
struct take_solve_info {
	/* solve */
	bool solve_ran;            /* skel_solve_take was called */
	int solve_err;             /* its return (0, -ENODATA, ...) */
	int joints_solved, joints;
	char solved_names[600];    /* comma-separated */
	unsigned solve_frames;     /* frames it used */
	uint64_t first_seq;        /* source sequence of the first */
	double solve_ms;
	const char *solve_method;  /* "planar" or "chain" */
	/* re-track */
	bool retracked;            /* retrack.jsonl and skeleton-solved.bvh written */
	size_t retrack_frames, poses, lost, recovered, iou_n;
	double mean_iou, retrack_ms;
	/* The re-track's thread CPU time: reading frames.y4m, the tracker, the lines written. */
	double read_cpu_ms, track_cpu_ms, write_cpu_ms;  /* summed over the segments */
	unsigned retrack_segments; /* tracked at once (retrack_threads, fewer for a short take) */
	double live_mean_iou;      /* of the live track's tracked poses, over live_iou_n */
	size_t live_iou_n;
	char why[400];             /* why the live track's take.bvh stays, "" if it does not */
};
/* Solves the skeleton on the first solve_frames frames of frames.y4m (up to the first gap)
 * from the take's start pose, then tracks every recorded frame again with the solved body
 * and the same background (bg_dir or bg_flat >= 0, as the live stage used; cam0: the live
 * track's first camera, used when the model has none, i.e. fitted to the calibration pose), writing
 * skeleton-solved.bvh and retrack.jsonl (track.jsonl's line format) into dir; the re-track
 * runs as up to `threads` segments at once, split at gaps (where it restarts anyway). Returns 0, or
 * a negative errno with the reason in info->why (no frames, nothing solved, ...); the
 * files are then not written. */
int take_solve_retrack(const struct body_model *bm, const char *dir, unsigned solve_frames,
		       const char *bg_dir, double bg_flat, double fps, const struct trk_camera *cam0,
		       unsigned threads, bool chain, struct take_solve_info *info);

/* preview.c: preview-1..3.png (sketch beside textured-1) rendered offscreen into the take;
 * record gets the step's JSON. Returns 0 or a negative errno (-EPERM: no JIT allowed). */
int take_preview(const char *take_dir, const char *sketch_path, char *record, size_t record_len);
/* Whether memory may be mapped writable and executable (llvmpipe's JIT needs it). */
bool preview_jit_allowed(void);

/* calib.c: the background model of the calibrate step. */
int calib_begin(struct daemon *d, char *why, size_t why_len);  /* main thread */
void calib_frame(struct daemon *d, const struct frame *f);     /* tracking thread, per frame */
void calib_poll(struct daemon *d);                             /* main: write it when done */
void calib_status(struct daemon *d, char *buf, size_t len);   /* JSON for status */
void calib_link_into(struct daemon *d, const char *take_dir);  /* background.pgm into a take */

/* screen.c: the preview window on the main thread. */
int screen_open(struct daemon *d);       /* 0, or a negative errno (logged): headless */
/* One turn: status, hand-over, playback switching, draw. Returns 1 when the live window
 * was closed (the daemon stops), 0 otherwise. */
int screen_step(struct daemon *d);
void screen_live(struct daemon *d);      /* back to the live view (a take starts) */
void screen_take_textured(struct daemon *d, const char *take_dir, const char *sketch); /* any thread */
void screen_close(struct daemon *d);

/* jobs.c: the texture worker thread (process finished takes, texture on request). */
int jobs_start(struct daemon *d);
void jobs_stop(struct daemon *d);
void jobs_push_finish(struct daemon *d, struct take *t);
void jobs_push_texture(struct daemon *d, const char *take_dir, const char *sketch);

/* The shipped default sketch, beside the executable or installed; "" if neither. */
void default_sketch_path(char *buf, size_t len);
/* Directory of the running executable. */
void exe_dir(char *buf, size_t len);
