/* SPDX-License-Identifier: MIT */
/* motion: skeletons, motion curves, BVH read/write, forward kinematics, rotations.
 *
 * A motion is a skeleton plus a frames x channels array of doubles and a frame time.
 * Joints are stored in BVH file order (depth first, a parent before its children), End
 * Sites included as joints with no channels. Rotation channels are Euler angles in
 * degrees applied in the order listed (the BVH convention: "Zrotation Xrotation
 * Yrotation" is R = Rz * Rx * Ry). In memory a position channel always *replaces* the
 * matching OFFSET component (the reading most files and Blender use); the reader can
 * instead take the file's position channels as added to the OFFSET, and folds the
 * OFFSET into the values so the in-memory meaning stays the same. */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "motion/rot.h"

#define MO_MAX_CHANNELS_PER_JOINT 6

enum mo_channel {
	MO_XPOS, MO_YPOS, MO_ZPOS,
	MO_XROT, MO_YROT, MO_ZROT,
};

struct mo_joint {
	char *name;               /* unique; End Sites are named "<parent>_End" */
	int parent;               /* index of the parent joint, -1 for a root */
	double offset[3];         /* rest offset from the parent, in file units */
	bool end_site;            /* an End Site: no channels, no children */
	int n_channels;           /* 0..6 */
	uint8_t channels[MO_MAX_CHANNELS_PER_JOINT]; /* enum mo_channel, in file order */
	int first_channel;        /* index of channels[0] in a frame's values */
};

struct mo_motion {
	int n_joints;             /* joints and End Sites */
	struct mo_joint *joints;
	int n_channels;           /* per frame */
	size_t n_frames;
	double frame_time;        /* seconds per frame */
	double *values;           /* n_frames * n_channels, row-major by frame */
};

/* --- data --------------------------------------------------------------------------- */

/* An empty motion (no joints, no frames). Free with mo_motion_destroy(). */
struct mo_motion *mo_motion_create(void);
void mo_motion_destroy(struct mo_motion *m);   /* NULL is fine */
struct mo_motion *mo_motion_clone(const struct mo_motion *m);

/* Appends a joint (parent must already exist, or -1) with the given channels; End Sites
 * pass end_site=true and n_channels=0. Must be called before any frames are added.
 * Returns the new joint's index. The name is copied. */
int mo_motion_add_joint(struct mo_motion *m, const char *name, int parent,
			const double offset[3], const uint8_t *channels, int n_channels,
			bool end_site);
/* Resizes the frame array to n_frames (new frames are zero). */
void mo_motion_set_frames(struct mo_motion *m, size_t n_frames);

static inline double *mo_frame(const struct mo_motion *m, size_t frame)
{
	return m->values + frame * (size_t)m->n_channels;
}

/* Joint index by exact name, or -1. */
int mo_find_joint(const struct mo_motion *m, const char *name);
/* "Xposition" ... "Zrotation". */
const char *mo_channel_name(enum mo_channel c);
/* Parses "Xposition", "Zrotation" (case-insensitive, as real files vary). Returns
 * the channel or -1. */
int mo_channel_parse(const char *s, size_t len);
/* The joint that owns a channel index. */
int mo_channel_joint(const struct mo_motion *m, int channel);

/* Selects channels by pattern: "JOINT.CHANNEL" with fnmatch(3) globs on both sides
 * ("Left*.Xrotation", "*.?rotation"), or "JOINT" alone for all of a joint's channels
 * ("Spine*"). Several patterns may be given separated by commas. Writes up to max
 * channel indices in ascending order without repeats and returns how many matched in
 * all (which may exceed max), or -EINVAL for a malformed pattern. */
int mo_select_channels(const struct mo_motion *m, const char *patterns, int *out, int max);

/* Length of the skeleton's bounding box diagonal in the rest pose (all channels zero
 * except that positions stay at OFFSET), a size scale for tolerances. */
double mo_skeleton_size(const struct mo_motion *m);

/* --- BVH ---------------------------------------------------------------------------- */

enum mo_pos_mode {
	MO_POS_REPLACE,       /* a position channel replaces the OFFSET component (Blender) */
	MO_POS_ADD,           /* it is added to the OFFSET (three.js) */
};

struct mo_bvh_options {
	enum mo_pos_mode pos_mode;
	bool allow_truncated;   /* keep the complete frames of a short MOTION section */
};

struct mo_error {
	int line;               /* 1-based line of the input, 0 if not tied to a line */
	char msg[200];
};

/* Parses a BVH file held in data[0..len) (need not be NUL-terminated). opt may be NULL
 * for the defaults. Locale-independent. Returns 0 and sets *out, or -EINVAL and fills
 * *err (never logs). */
int mo_bvh_parse(const uint8_t *data, size_t len, const struct mo_bvh_options *opt,
		 struct mo_motion **out, struct mo_error *err);
/* Reads a file; on failure logs "path:line: reason" and returns a negative errno. */
int mo_bvh_read(const char *path, const struct mo_bvh_options *opt, struct mo_motion **out);

/* A sketch keys file (mocap sketch): lines "skeleton FILE.bvh", "fps N", "duration SEC"
 * and "JOINT.CHANNEL T:V T:V ..." (seconds, increasing; at most 1024 keys), '#' comments. */
struct mo_key_curve {
	char *channel;  /* "JOINT.CHANNEL" as written; resolved against a skeleton later */
	int line;       /* 1-based line of the keys file */
	int n;          /* keys, >= 1 */
	double *t, *v;  /* n times (s, increasing, >= 0) and values (finite) */
};
struct mo_keys {
	char *skeleton;        /* the last skeleton line, relative to path's folder, or NULL */
	double fps, duration;  /* 0 where the file gives none */
	int n_curves;
	struct mo_key_curve *curve;
};
/* Parses a keys file held in data[0..len) (need not be NUL-terminated); path places a
 * relative skeleton and may be NULL. Returns 0 and sets *out, or -EINVAL and fills *err
 * (never logs). */
int mo_keys_parse(const uint8_t *data, size_t len, const char *path, struct mo_keys **out,
		  struct mo_error *err);
void mo_keys_destroy(struct mo_keys *k); /* NULL is fine */

/* Writes the safe form (see mo_bvh.c) to a stream. Returns 0 or -EIO. */
int mo_bvh_write_stream(const struct mo_motion *m, void *file /* FILE * */);
/* Writes to path through a temporary + fsync + rename ("-" is stdout).
 * Returns 0 or a negative errno (logged). */
int mo_bvh_write(const struct mo_motion *m, const char *path);
/* Formats into a malloc'ed buffer (for tests and benchmarks). */
char *mo_bvh_format(const struct mo_motion *m, size_t *len);

/* --- kinematics --------------------------------------------------------------------- */

/* Rigid transform: x_world = r * x + t, r row-major 3x3. */
struct mo_xform {
	double r[9];
	double t[3];
};

/* World transform of every joint (End Sites included) for one frame's values.
 * world has m->n_joints entries. Position channels replace OFFSET components, rotation
 * channels apply in their listed order. Does not allocate. Thread: any. */
void mo_fk(const struct mo_motion *m, const double *frame_values, struct mo_xform *world);

/* --- whole-motion operations -------------------------------------------------------- */

/* A new motion at another frame time (seconds): positions interpolated linearly, each
 * joint's rotation by quaternion slerp, so wrapped Euler angles do not matter. Euler
 * angles of the result are chosen continuous with the previous frame. */
struct mo_motion *mo_motion_resample(const struct mo_motion *m, double frame_time);

/* Converts every rotating joint to three rotation channels in the given order (the
 * same rotation, Euler angles chosen continuous from frame to frame). Position channels
 * keep their place before the rotations. */
struct mo_motion *mo_motion_reorder(const struct mo_motion *m, enum mo_rot_order order);
