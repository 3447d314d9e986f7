/* SPDX-License-Identifier: MIT */
/* stages: the tracking stage's interface, so the kinematic-chain tracker (and later the
 * skeleton solver) drop into mocapd without touching its threads.
 *
 * The tracking thread owns the stage: create once, reset at the start of a take and after
 * a gap, frame() for every frame it pops, destroy at exit. frame() runs on the per-frame
 * path: it must not allocate or block. A stage that tracks a body fills res->pose with one
 * frame of channel values on skeleton(); mocapd then writes them into track.jsonl and the
 * process step (and kill -9 recovery) turns those lines into take.bvh. */
#pragma once
#include <stdbool.h>
#include <stddef.h>

#include "common/frame.h"
#include "motion/motion.h"

struct body_model;
struct trk_camera;

struct stage_config {
	unsigned width, height;  /* of the frames to come */
	double fps;              /* nominal, 0 if unknown */
	const struct body_model *model;  /* body stages: skeleton, capsules, camera, start poses
					  * (skeleton_solve/body_setup.h), loaded once by the daemon */
	/* Body stages: the empty scene the silhouette rows compare frames with (drift control
	 * and loss detection, docs/tracker.md "third part"). bg_dir: a directory holding
	 * calibrate's background.pgm and background-sd.pgm; else bg_flat >= 0: a flat level;
	 * else none (the plain frame-to-frame track). */
	const char *bg_dir;
	double bg_flat;
	char *note;              /* create writes what it used ("calibration 320x240 ...") */
	size_t note_len;
};

/* What a stage knows about one frame. Fields a stage does not fill stay as reset. */
struct stage_result {
	bool have_motion;        /* global image motion of this frame vs the previous one */
	double phi[6];           /* trk_affine parameters [a1 a2 a3 a4 dx dy], full-resolution px */
	const char *motion_status; /* trk_status_name() */
	double rms_residual;     /* gray levels */
	bool have_pose;          /* a body pose for this frame */
	const double *pose;      /* skeleton()->n_channels values, borrowed until the next frame() */
	double quality;          /* 0..1 confidence of the pose, or of the motion fit */
	const char *pose_status; /* "start" (pose set, not tracked), or trk_status_name() */
	unsigned iterations;     /* of the body fit */
	double pose_rms;         /* It over the support pixels, gray levels */
	bool have_iou;           /* a background: the three below are set */
	double iou;              /* model support against the foreground, intersection over union */
	bool lost, recovered;    /* iou under the tracker's lost_iou; reset to the last good pose */
	const float (*joints_2d)[2];  /* with a pose: every joint of skeleton() in frame pixels,
				       * borrowed until the next frame() (the window's overlay) */
	const struct trk_camera *camera; /* with a pose: the camera it is seen through (converted
				       * from the configured one, or fitted to the calibration pose),
				       * borrowed until the next frame() */
};

struct tracking_stage {
	const char *name;        /* "global-motion", later "kinematic-chain" */
	bool body;               /* true if it produces poses (a take.bvh can come from video) */
	/* Returns 0 and sets *state, or a negative errno (logged). */
	int (*create)(const struct stage_config *cfg, void **state);
	void (*reset)(void *state);
	/* Returns 0 (see *res) or a negative errno; an error skips the frame, never the take. */
	int (*frame)(void *state, const struct frame *f, struct stage_result *res);
	/* The skeleton poses are on (body stages only), borrowed from the stage. */
	const struct mo_motion *(*skeleton)(void *state);
	void (*destroy)(void *state);   /* NULL is fine */
};

/* The affine tracker of tracker/ on whole frames: how the picture moved since the
 * previous frame. Not a body tracker: body = false. */
extern const struct tracking_stage stage_global_motion;
/* The kinematic-chain twist tracker of tracker/ (thesis 2.2.4), frame to frame, started
 * from the configured pose on a take's first frame and again after every gap (a replay
 * clip that loops, a camera that came back). body = true. */
extern const struct tracking_stage stage_kinematic_chain;
/* The background model calibrate stored in dir (background.pgm and background-sd.pgm,
 * w x h) into bg, as the kinematic-chain stage loads it. Returns 0 or a negative errno. */
struct trk_bg;
int stage_chain_load_background(const char *dir, unsigned w, unsigned h, struct trk_bg *bg);
/* Records nothing but what the source says (timestamp, sequence, dropped). */
extern const struct tracking_stage stage_none;
