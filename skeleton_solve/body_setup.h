/* SPDX-License-Identifier: MIT */
/* body_setup: the body a tracker (or the skeleton solver) follows, made one way for
 * `mocap track`, `mocap solve` and mocapd: the skeleton BVH (optionally with a solved
 * skeleton's offsets), the render truth or camera file, the capsules as `mocap render`
 * draws them, the held channels, the start pose, and the tracker's camera: the render
 * camera converted (body_model_camera, the one place that conversion is made) or fitted to
 * the dancer's silhouette in the calibration pose (body_fit_camera). */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "motion/motion.h"
#include "render/render.h"
#include "tracker/tracker.h"

#ifdef __cplusplus
extern "C" {
#endif

struct body_options {
	const char *skeleton;     /* SKEL.bvh: hierarchy, body shapes, start pose frames */
	const char *solved;       /* NULL, or a BVH whose offsets replace the skeleton's by joint
				   * name (mocap solve's output), before capsules and chain are made */
	const char *truth;        /* NULL, or a render truth file: camera, and a pose per frame */
	const char *camera;       /* NULL, or a camera file (render truth format) */
	const char *shape;        /* NULL, or capsule radius overrides (mocap render --shape) */
	double radius_scale;      /* every capsule radius times this; 0: 1 */
	size_t init_frame;        /* the start pose: this frame of the truth, or of the skeleton */
	const char *hold;         /* channels held (trk_body_create_held patterns); NULL: the
				   * default rule below, "": none */
	bool restarts;            /* the tracker restarts from any truth frame (mocapd after a
				   * gap): the default rule then looks at every truth frame */
	bool camera_later;        /* neither truth nor camera is fine: the camera is fitted later
				   * (body_fit_camera, the calibration pose) */
	bool no_chain;            /* no trk_body (mocap solve needs capsules only) */
};

struct body_model {
	struct mo_motion *skel;        /* hierarchy; its frames are poses to start from */
	struct rnd_truth *truth;       /* optional: the clip's pose per frame and its camera */
	struct rnd_truth *camfile;     /* optional: camera only */
	const struct rnd_camera *camera;  /* of truth or camfile; NULL: fitted later */
	struct trk_body *body;         /* the free channels only (trk_body_create_held) */
	int *map;                      /* body DOF k is skeleton channel map[k] */
	int n_free;                    /* DOFs of body */
	char *held;                    /* the held channels' patterns ("" none) */
	struct trk_capsule *caps;
	int n_caps;
	size_t init_frame;             /* truth (if any) or skel frame of the start pose */
	char skel_path[1024], truth_path[1024];
};

/* Reads and checks everything (sizes, channel counts, the start frame). The default hold
 * rule (mocap track's): the CMU hip-joint and clavicle bones (*HipJoint, *Shoulder) whose
 * channels are zero in the start pose, or with o->restarts in every truth frame, since a
 * held rotation can only be held at one value. Returns 0, or a negative errno with the
 * reason (file named) in why. */
int body_model_load(const struct body_options *o, struct body_model *out, char *why, size_t why_len);
void body_model_destroy(struct body_model *bm);   /* a zeroed model is fine */

/* The tracker's capsules of a render body (the same description: owner joint, axis ends in
 * its frame, radius): the first min(rb->n_segments, max) segments, radii times rscale (the
 * support map's labels are 8-bit: max 254 at most). Returns how many were written. */
int body_capsules(const struct rnd_body *rb, double rscale, struct trk_capsule *caps, int max);

/* The pose to start tracking from at clip frame `frame`: the truth's channels of that frame
 * (modulo its length: a looped clip) or, without truth, the skeleton's init_frame. values
 * has skel->n_channels entries. */
void body_model_start_pose(const struct body_model *bm, unsigned long long frame, double *values);

/* The tracker's camera for frames of width x height: with exact 0, the render camera as the
 * scaled orthographic camera that matches it at the depth of world point x (the body's
 * root; what the skeleton solver's planar side needs), with exact 1 the render camera
 * itself (rnd_camera_exact: a perspective one stays perspective); scaled to the frame size
 * when it differs from the camera's (same aspect assumed: a resized clip). Every field of
 * *tc is set. bm->camera must be set. */
void body_model_camera(const struct body_model *bm, const double x[3], unsigned width, unsigned height,
		       int exact, struct trk_camera *tc);

/* The calibration pose: the dancer stands facing the camera (looking along -Z, +Y up) in
 * the pose `world`; the scaled orthographic camera is the one that puts the body's image box
 * (capsules with their radii) onto the box of the mask fg (w x h, nonzero = dancer): scale
 * from the heights, position from the centres. Returns 0, or -ENODATA (the mask is under 8
 * pixels tall: no dancer). */
int body_fit_camera(const struct trk_capsule *caps, int n_caps, const struct mo_xform *world, const uint8_t *fg,
		    unsigned w, unsigned h, struct trk_camera *cam);

#ifdef __cplusplus
}
#endif
