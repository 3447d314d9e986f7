/* SPDX-License-Identifier: MIT */
/* body_init: a body to track and its starting pose, from a skeleton BVH and a render truth
 * or camera file, made the way `mocap track` makes it (capsules as `mocap render` draws
 * them, the render camera turned into the tracker's scaled orthographic one). mocapd uses
 * it; cli/cmd_track.c has its own copy of the same steps and could use this instead once
 * it moves into a library both link. */
#pragma once
#include <stddef.h>

#include "motion/motion.h"
#include "render/render.h"
#include "tracker/tracker.h"

struct body_model {
	struct mo_motion *skel;        /* hierarchy; its frames are poses to start from */
	struct rnd_truth *truth;       /* optional: the clip's pose per frame and its camera */
	struct rnd_truth *camfile;     /* optional: camera only */
	const struct rnd_camera *camera;  /* of truth or camfile */
	struct trk_body *body;         /* the free channels only (trk_body_create_held) */
	int *map;                      /* body DOF k is skeleton channel map[k] */
	int n_free;                    /* DOFs of body */
	char held[512];                /* the held joints, comma-separated ("" none) */
	struct trk_capsule *caps;
	int n_caps;
	size_t init_frame;             /* frame of skel to start from without a truth file */
	char skel_path[1024], truth_path[1024];
};

/* Reads the skeleton (and truth or camera; at least one of them), builds the chain and the
 * capsules (radius_scale multiplies every radius). The chain holds `mocap track`'s default
 * channels: the CMU hip-joint and clavicle bones (*HipJoint, *Shoulder) whose channels are
 * zero in every pose the tracker may start from (all truth frames, or skel's init_frame),
 * so a restart from any of them keeps them exact. Returns 0, or a negative errno with the
 * reason (file named) in why. */
int body_model_load(const char *skel_path, const char *truth_path, const char *camera_path,
		    double radius_scale, size_t init_frame, struct body_model *out, char *why, size_t why_len);
void body_model_destroy(struct body_model *bm);   /* a zeroed model is fine */

/* The pose to start tracking from at clip frame `frame`: the truth's channels of that
 * frame (modulo its length: a looped clip) or, without truth, skel's init_frame. values
 * has skel->n_channels entries. */
void body_model_start_pose(const struct body_model *bm, unsigned long long frame, double *values);

/* The tracker's camera for frames of width x height: the render camera as the scaled
 * orthographic camera that matches it at the depth of world point x, scaled to the frame
 * size when it differs from the camera's (same aspect assumed: a resized clip). */
void body_model_camera(const struct body_model *bm, const double x[3], unsigned width, unsigned height,
		       struct trk_camera *tc);
