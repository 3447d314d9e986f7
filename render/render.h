/* SPDX-License-Identifier: MIT */
/* render: synthetic video of a body driven by a motion, with exact ground truth.
 *
 * A body is a set of capsules ("segments"), each rigid with one joint's world frame:
 * a bone from a joint to its child becomes a capsule owned by the joint, so it moves
 * exactly as the BVH says. Images are ray cast per pixel inside each capsule's screen
 * box, with a z-buffer, Lambert shading with one light and a solid (3D) procedural
 * texture in the owner joint's frame, so the texture moves with the limb. Everything
 * random comes from a seeded counter-based generator: the same inputs give the same
 * bytes, and a frame's noise depends only on (seed, frame number).
 *
 * Camera convention (also written into every ground-truth file): camera coordinates are
 * x_cam = R (X - position), x right, y down, z forward (into the scene). Pixel centres
 * sit at integer coordinates: the top-left pixel's centre is (0, 0), u grows right and
 * v down. Scaled orthographic (thesis eq 2.14): u = cx + s * x_cam.x, v = cy + s * x_cam.y.
 * Perspective: u = cx + f * x_cam.x / x_cam.z, v = cy + f * x_cam.y / x_cam.z. */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "motion/motion.h"

/* --- camera ------------------------------------------------------------------------- */

enum rnd_projection { RND_ORTHO, RND_PERSP };

struct rnd_camera {
	enum rnd_projection proj;
	unsigned width, height; /* pixels */
	double r[9];		/* world -> camera rotation, row-major; rows = camera x, y, z */
	double pos[3];		/* centre of projection (perspective); for orthographic a
				 * point behind the scene on the optical axis (depth origin) */
	double scale_px;	/* orthographic: pixels per world unit */
	double focal_px;	/* perspective: focal length in pixels */
	double cx, cy;		/* principal point, pixels */
};

/* Points the camera from eye towards target with up (world) projecting to image "up"
 * (-v). Returns 0, or -EINVAL if eye == target or up is parallel to the view. Keeps
 * proj, size, scale, focal and principal point. */
int rnd_camera_look_at(struct rnd_camera *cam, const double eye[3], const double target[3],
		       const double up[3]);
/* World point -> pixel (uv) and depth (camera z). Returns false if the point is not in
 * front of a perspective camera (uv then undefined). Thread: any. */
bool rnd_project(const struct rnd_camera *cam, const double x[3], double uv[2], double *depth);
/* The viewing ray of pixel position (u, v): origin o and unit direction d (world). */
void rnd_pixel_ray(const struct rnd_camera *cam, double u, double v, double o[3], double d[3]);
/* The camera as a scaled orthographic one (the tracker's model, thesis eq 2.14): a world
 * point X goes to Q = r X + t and to the pixel (scale Q_x + cx, scale Q_y + cy). A
 * perspective camera is matched at the depth of world point x (the body); an orthographic
 * one is exact and ignores x. Thread: any. */
void rnd_camera_scaled_ortho(const struct rnd_camera *cam, const double x[3], double r[9], double t[3],
			     double *scale);
/* The camera exactly, as the tracker's trk_camera holds it: r, t and scale as
 * rnd_camera_scaled_ortho gives them, and focal = focal_px for a perspective camera (the
 * pixel is then (focal Q_x / Q_z + cx, focal Q_y / Q_z + cy)), 0 for an orthographic one.
 * Thread: any. */
void rnd_camera_exact(const struct rnd_camera *cam, const double x[3], double r[9], double t[3], double *scale,
		      double *focal);
/* "scaled_orthographic" or "perspective". */
const char *rnd_projection_name(enum rnd_projection p);

/* --- body --------------------------------------------------------------------------- */

struct rnd_segment {
	int joint;	   /* owner: the capsule is rigid with this joint's frame */
	int child;	   /* the joint the bone ends at, or -1 (a synthetic cap) */
	double a[3], b[3]; /* capsule axis ends in the owner's local frame */
	double radius;	   /* world units */
	const char *part;  /* body-part class that chose the radius ("thigh", ...) */
};

struct rnd_body {
	int n_segments;
	struct rnd_segment *seg;
	double stature; /* size scale (world units) the radii and texture use */
	int n_joints;	/* of the motion it was made for */
};

/* Builds the capsules of a motion's skeleton: one per rigid bone of non-zero length
 * (a joint whose position channels change over the motion is free, not a bone), radii
 * from a body-part table by joint name (CMU, CMU 3dsMax, Bandai, Character Creator
 * names; helper, twist and face bones get none), a default proportional to bone length
 * otherwise, and a head cap for a head joint with no bone above it. frame0 is the frame
 * whose pose defines bone vectors (any frame does for rigid bones). shape_path, if not
 * NULL, is a shape file: lines "GLOB RADIUS" matched (fnmatch) against "Owner" or
 * "Owner/Child", first match wins, radius in world units, 0 hides the bone, '#' starts a
 * comment. Returns 0, -EINVAL (bad shape file or no segment at all, logged with file and
 * line) or another negative errno (logged). */
int rnd_body_create(const struct mo_motion *m, size_t frame0, const char *shape_path,
		    struct rnd_body **out);
void rnd_body_destroy(struct rnd_body *body); /* NULL is fine */

/* A parsed shape file (see rnd_body_create): its rules in file order. */
struct rnd_shape_rule {
	char *glob;    /* fnmatch pattern on "Owner" or, if it holds a '/', "Owner/Child" */
	double radius; /* world units, >= 0 (0 hides the bone) */
	int line;      /* 1-based line of the file */
};
struct rnd_shape {
	int n_rules;
	struct rnd_shape_rule *rule;
};
/* Parses a shape file held in data[0..len) (need not be NUL-terminated). Returns 0 and
 * sets *out, or -EINVAL logged as "path:LINE: reason". Thread: any. */
int rnd_shape_parse(const uint8_t *data, size_t len, const char *path, struct rnd_shape **out);
void rnd_shape_destroy(struct rnd_shape *shape); /* NULL is fine */
/* The first rule matching the bone owner -> child ("cap" for a head cap), or NULL
 * (also for a NULL shape). */
const struct rnd_shape_rule *rnd_shape_match(const struct rnd_shape *shape, const char *owner,
					     const char *child);

/* World end points of a segment for a pose (world has one entry per joint). */
void rnd_segment_world(const struct rnd_segment *s, const struct mo_xform *world, double a[3],
		       double b[3]);

/* Nearest ray parameter t > 0 at which the ray o + t d (|d| = 1) enters the capsule
 * a-b of radius r, or -1 if it misses. Thread: any. */
double rnd_ray_capsule(const double o[3], const double d[3], const double a[3], const double b[3],
		       double r);

/* Whether joint j is visible in an image of the pose: it projects inside the image
 * and the nearest surface on its pixel's ray belongs to a segment that touches the
 * joint (owned by it or ending at it), or no surface lies in front of it. */
bool rnd_joint_visible(const struct rnd_body *body, const struct rnd_camera *cam,
		       const struct mo_xform *world, int joint);

/* --- appearance and images ---------------------------------------------------------- */

enum rnd_texture { RND_TEX_PLAIN, RND_TEX_NOISE, RND_TEX_STRIPES, RND_TEX_CHECKS };
enum rnd_background { RND_BG_FLAT, RND_BG_TEXTURE, RND_BG_IMAGE };

struct rnd_look {
	enum rnd_texture texture;
	double contrast; /* 0..1: texture amplitude relative to the segment's albedo */
	enum rnd_background background;
	double bg_level;       /* 0..255: flat level, or mean of the textured background */
	double bg_contrast;    /* 0..1 for the textured background */
	double light[3];       /* direction towards the light, camera frame (normalized) */
	double ambient;	       /* 0..1 share of light that does not depend on the normal */
	uint64_t seed;	       /* appearance and noise */
	double texture_period; /* world units of the base pattern; 0: 4% of stature */
};

/* Fills the defaults: noise texture contrast 0.5, flat background 90, a light from the
 * camera's upper left, ambient 0.3. */
void rnd_look_default(struct rnd_look *look);
/* Parses "plain", "noise", "stripes" or "checks" (case-sensitive); -1 if unknown. */
int rnd_texture_parse(const char *s);
const char *rnd_texture_name(enum rnd_texture t);

struct rnd_renderer;

/* Buffers for images of width x height; keeps body and look borrowed (they must
 * outlive the renderer). Returns 0 or -EINVAL (size 0 or above 16384 a side). */
int rnd_renderer_create(const struct rnd_body *body, const struct rnd_look *look, unsigned width,
			unsigned height, struct rnd_renderer **out);
void rnd_renderer_destroy(struct rnd_renderer *r); /* NULL is fine */

/* One sample of an image: a pose seen through a camera, with its pixel grid shifted by
 * (du, dv) pixels (sub-pixel jitter for anti-aliasing; 0, 0 samples pixel centres). */
struct rnd_sample {
	const struct mo_xform *world;
	double du, dv;
};

struct rnd_exposure {
	double gain;		   /* multiplies the whole image (exposure drift), 1 = none */
	double noise_sigma;	   /* Gaussian-like sensor noise, grey levels */
	uint64_t frame_key;	   /* noise stream of this frame (e.g. the frame number) */
	const uint8_t *background; /* RND_BG_IMAGE: width*height luma, stride width */
};

/* Renders the average of n samples (motion blur, anti-aliasing), applies gain and noise
 * and writes width*height luma bytes (stride width). Does not allocate. */
void rnd_render_image(struct rnd_renderer *r, const struct rnd_camera *cam,
		      const struct rnd_sample *samples, int n, const struct rnd_exposure *ex,
		      uint8_t *luma);
/* The segment visible at each pixel centre for one pose: 0 background, segment index
 * + 1 otherwise (saturating at 255). depth (may be NULL) gets the ray parameter of the
 * visible surface, or INFINITY. Does not allocate. */
void rnd_render_labels(struct rnd_renderer *r, const struct rnd_camera *cam,
		       const struct mo_xform *world, uint8_t *labels, float *depth);
/* Per-segment chroma (Cb, Cr) for 4:2:0 output: a mild tint per segment and neutral
 * for the background, averaged over each 2x2 block using labels (width*height). cb and
 * cr get ((width+1)/2) * ((height+1)/2) bytes. bg_cb/bg_cr (NULL: neutral 128) give the
 * background's chroma at that resolution. */
void rnd_render_chroma(const struct rnd_renderer *r, const uint8_t *labels, const uint8_t *bg_cb,
		       const uint8_t *bg_cr, uint8_t *cb, uint8_t *cr);

/* --- poses in time ------------------------------------------------------------------ */

/* World transforms at fractional frame f of a motion: FK of the neighbouring frames,
 * rotations slerped and translations interpolated (clamped to the first/last frame).
 * scratch has m->n_joints entries. Does not allocate. */
void rnd_pose_at(const struct mo_motion *m, double f, struct mo_xform *world,
		 struct mo_xform *scratch);

/* Exposure gain at time t (seconds) for a drift amplitude (0 = none): a smooth
 * deterministic wander of +-amplitude from the seed, like a webcam's auto exposure. */
double rnd_exposure_gain(uint64_t seed, double amplitude, double t);

/* --- framing ------------------------------------------------------------------------ */

/* World bounding box of every segment (radius included) over frames [first, last) of
 * a motion; every step-th frame. */
void rnd_body_bounds(const struct rnd_body *body, const struct mo_motion *m, size_t first,
		     size_t last, size_t step, double lo[3], double hi[3]);
/* Aims the camera (proj, width, height and for perspective focal_px already set) from
 * azimuth az and elevation el (degrees; az 0 looks along -Z from the +Z side, +Y up,
 * positive az swings the camera towards +X) so the box fills the image but for a margin
 * (fraction of each side). Sets r, pos, cx, cy and (orthographic) scale_px. */
void rnd_camera_frame_box(struct rnd_camera *cam, double az_deg, double el_deg, const double lo[3],
			  const double hi[3], double margin);

/* --- ground truth ------------------------------------------------------------------- */

/* The JSON beside a render: the camera with its formulas spelled out, the joints
 * (names, parents, offsets, channel names), the segments (label = index + 1, owner
 * joint, capsule), then per frame the pixel position (uv), world position (xyz) and
 * visibility of every joint and the frame's BVH channel values. Written in three calls
 * so frames stream out as they are rendered. fp is a FILE *. */
struct rnd_truth_info {
	const char *source; /* the BVH path */
	const char *video;  /* the y4m path */
	const char *labels; /* the label y4m path, or NULL */
	unsigned fps_num, fps_den;
	double frame_time; /* seconds */
	size_t n_frames;
	bool color;		   /* 4:2:0 */
	const char *settings_json; /* a JSON object with the render settings, or NULL */
};
void rnd_truth_write_camera(void *fp, const struct rnd_camera *cam);
void rnd_truth_begin(void *fp, const struct rnd_truth_info *info, const struct mo_motion *m,
		     const struct rnd_body *body, const struct rnd_camera *cam);
/* world: the pose of frame source_frame of m; first: the first frame written. */
void rnd_truth_frame(void *fp, const struct mo_motion *m, const struct rnd_body *body,
		     const struct rnd_camera *cam, const struct mo_xform *world, size_t index,
		     size_t source_frame, double time_s, bool first);
void rnd_truth_end(void *fp);

/* A truth file read back, for tests and measurements. Arrays are row-major by frame:
 * uv[(f * n_joints + j) * 2 + k] (NaN for a joint behind a perspective camera),
 * xyz[(f * n_joints + j) * 3 + k], visible[f * n_joints + j] (0/1),
 * channels[f * n_channels + c]. */
struct rnd_truth {
	struct rnd_camera camera;
	double frame_time;
	int n_joints;
	char **names;
	int *parent;
	size_t n_frames;
	int n_channels;
	size_t *source_frame;
	double *time;
	double *uv, *xyz;
	uint8_t *visible;
	double *channels;
};
/* Parses a truth file held in data[0..len). Returns 0 and sets *out, or -EINVAL with a
 * message in err (never logs). Numbers are read in the C locale. */
int rnd_truth_parse(const uint8_t *data, size_t len, struct rnd_truth **out, char *err,
		    size_t err_len);
/* Reads a file; on failure logs "path: reason" and returns a negative errno. */
int rnd_truth_read(const char *path, struct rnd_truth **out);
void rnd_truth_destroy(struct rnd_truth *t); /* NULL is fine */
