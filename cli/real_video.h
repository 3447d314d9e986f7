/* SPDX-License-Identifier: MIT */
/* real_video: what mocap track and mocap solve share for real video, which has neither a
 * camera file nor empty frames: `--background take[:N[:METHOD]]` (the spec's parsing and the
 * first pass over the video, trk_bgtake) and `--init-box` (the camera from the dancer's box). */
#pragma once
#include "skeleton_solve/body_setup.h"
#include "tracker/tracker.h"

struct take_background {
	int on;                 /* --background take[...] was given */
	long frames;            /* N: frames kept (64) */
	enum trk_bgtake_method method;
	int no_fill, no_gain;
};

/* Parses spec ("take", "take:N", "take:N:METHOD[-nofill][-nogain]", "take::METHOD...") into
 * tb. Returns 0, or 2 after a one-line usage error naming mocap <cmd>. */
int take_background_parse(const char *cmd, const char *spec, struct take_background *tb);

/* Reads every frame of video (w x h) into the estimate and hands it to bg; with save_path the
 * estimate as a 3-frame mono Y4M (the background, the support x 255, 3 x the spread), written
 * atomically; one stderr line unless quiet. Returns 0, or -1 after a one-line error naming
 * mocap <cmd> and the file. */
int take_background_load(const char *cmd, const char *video, const struct take_background *tb, unsigned w,
			 unsigned h, struct trk_bg *bg, const char *save_path, int quiet);

/* take_background_load for a camera that shifts by a few pixels (mocap track
 * --align-background): the kept frames are registered to the first before the estimate
 * (trk_bgtake_config.align; the stderr line then also gives their shifts), and *aligner gets
 * the aligner that registers each tracked frame to it (trk_bgalign_frame; the caller destroys
 * it). Returns 0, or -1 after a one-line error (*aligner NULL). */
int take_background_align(const char *cmd, const char *video, const struct take_background *tb, unsigned w,
			  unsigned h, struct trk_bg *bg, const char *save_path, int quiet, struct trk_bgalign **aligner);

/* --init-box X0,Y0,X1,Y1: box[4] in pixels, at least 8 apart. Returns 0, or 2 after a one-line
 * usage error naming mocap <cmd>. */
int init_box_parse(const char *cmd, const char *spec, double box[4]);

/* The scaled orthographic camera that puts the body (caps at the pose `world`) onto box in a
 * w x h frame (body_fit_camera on the box as a mask). Returns 0, or -1 after a one-line error
 * naming mocap <cmd> (the box misses the frame). */
int init_box_camera(const char *cmd, const double box[4], const struct trk_capsule *caps, int n_caps,
		    const struct mo_xform *world, unsigned w, unsigned h, struct trk_camera *cam);
