/* SPDX-License-Identifier: MIT */
/* skeleton_solve: joint axes and locations of the filmed body by multi-frame factorization
 * of its joints' twists (thesis 2.3, eq 2.27-2.40).
 *
 * Per frame pair j a joint k that rotates by theta_j about a fixed axis omega through a fixed
 * point q moves its segment (relative to its parent) by the twist theta_j (omega, v) with
 * v = -omega x q (eq 2.11-2.12). Stacking the t columns theta_j (omega; v) gives the matrix A
 * of eq 2.39, rank 1 for a revolute joint: its SVD gives omega and v up to one constant, which
 * |omega| = 1 fixes (eq 2.40), and the angles theta_j. Only v1, v2 are seen under scaled
 * orthographic projection (eq 2.27), so A has the 5 rows (omega; v1; v2), or 3 rows
 * (omega_z; v1; v2) for motion in the image plane (the thesis's planar experiment).
 *
 * Two layers: skel_factor_hinge works on A itself (any frame the caller chose); the planar
 * image side (skel_planar_*) builds A for every joint from frames and a prior pose. */
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "common/frame.h"
#include "motion/motion.h"
#include "tracker/tracker.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the factorization (eq 2.39-2.40) ------------------------------------------------- */

enum skel_status {
	SKEL_SOLVED = 0,
	SKEL_TOO_FEW_FRAMES,  /* t < 2: one column is always "rank 1", nothing checks the fit */
	SKEL_NO_MOTION,       /* the joint never turned more than min_rotation_rad */
	SKEL_NOT_REVOLUTE,    /* the first singular vector has no rotation part: a translation */
	SKEL_BAD_INPUT,       /* NaN or infinite entries */
	SKEL_IMPLAUSIBLE,     /* (image side) a fit the checks reject: confidence under the
			       * threshold, or the joint further from the prior than any bone error */
};
const char *skel_status_name(enum skel_status status);

struct skel_hinge {
	enum skel_status status;
	double omega[3];      /* unit axis; sign: along the prior axis if given, else +z (planar) */
	double v[2];          /* v1, v2 of -omega x q (the observed part) */
	double q[3];          /* joint location: the least-squares solution of v = -omega x q
			       * nearest q_prior (v fixes only the components across omega and,
			       * under orthography, across the viewing axis) */
	int q_free;           /* directions of q taken from the prior: 1 (along omega) normally,
			       * 2 when omega lies in the image plane (depth then hides one more) */
	double along;         /* (q - q_prior) . omega: 0, the component the hinge cannot fix */
	double sigma[2];      /* the two largest singular values of A */
	double confidence;    /* 1 - sigma[1] / sigma[0]: 1 for an exact rank-1 A */
	double max_rotation_rad; /* largest |theta_j| */
};

struct skel_factor_config {
	double min_rotation_rad; /* below this largest |theta_j| the joint counts as not moving,
				  * 0: 0.5 degree (the angle noise of a tracked frame pair) */
	const double *axis_prior; /* NULL or a direction the axis should point along (sign) */
};

/* Factors A (rows x t, row-major: a[r * t + j]; rows = 5 for (omega; v1; v2) or 3 for
 * (omega_z; v1; v2)) into the hinge (omega, q) and the angles theta[0..t) (may be NULL).
 * q_prior (3 values, NULL = origin) fills the components of q the motion cannot fix.
 * Returns 0 (out->status SKEL_SOLVED), -EDOM (out->status says why the joint cannot be
 * solved; out->q = q_prior, omega = the prior axis or z, theta = 0) or -EINVAL (bad rows/t,
 * NULL a or out). Does not allocate for t <= 256. */
int skel_factor_hinge(const double *a, int rows, int t, const double *q_prior,
		      const struct skel_factor_config *cfg, struct skel_hinge *out, double *theta);

/* A ball joint (hip, shoulder) turns about a different axis each frame pair, so A is not rank
 * 1; its centre q is still common to every pair: v_j = -omega_j x q = q x omega_j, two rows per
 * pair linear in q (v1, v2 under scaled orthography). a holds the 5 x t twists
 * (omega_j theta_j; v1_j theta_j; v2_j theta_j) as skel_factor_hinge takes them; theta need
 * not be known, the rows scale with it. Least squares over all pairs, with the directions the
 * pairs leave open (all axes parallel: a hinge's axis) taken from q_prior (NULL: origin).
 * out gets q, the number of directions taken from the prior (0 for a ball joint seen
 * turning about two axes or more), the rms of the rows' residuals and the smallest
 * singular value's ratio to the largest of the 3x3 normal matrix. Returns 0, -EDOM (t < 2
 * or no rotation in any pair: q = q_prior) or -EINVAL. */
struct skel_ball {
	enum skel_status status;
	double q[3];
	int q_free;
	double rms_residual;
	double conditioning; /* lambda_min / lambda_max of the normal matrix: 0 for a hinge */
};
int skel_ball_center(const double *a, int t, const double *q_prior, struct skel_ball *out);

/* ---- planar rigid motions (SE(2)) ----------------------------------------------------- */

/* A rigid map of the image plane, x' = R(angle) x + d (pixels; image y down, so a positive
 * angle turns +x towards +y). */
struct skel_rigid2 {
	double angle, d[2];
};
void skel_rigid2_apply(const struct skel_rigid2 *m, const double x[2], double out[2]);
/* out = a o b (b first). out may alias a or b. */
void skel_rigid2_compose(const struct skel_rigid2 *a, const struct skel_rigid2 *b, struct skel_rigid2 *out);
void skel_rigid2_invert(const struct skel_rigid2 *m, struct skel_rigid2 *out);
/* The twist of m seen from origin o (the exponential coordinates of SE(2)): col[0] = theta,
 * col[1..2] = theta v with v = -omega x (q - o) for a rotation about q: the column of A of
 * eq 2.39 in the planar case, exact for any angle (no first-order approximation). */
void skel_rigid2_log(const struct skel_rigid2 *m, const double o[2], double col[3]);

/* ---- the planar image side (eq 2.27-2.38 with omega_x = omega_y = 0) ------------------ */

/* Each segment (the pixels of the capsules one joint owns, from trk_support_render at the prior
 * pose of frame 0) is followed frame pair by frame pair (j-1, j) by a rigid motion of the image
 * plane: the 3 planar unknowns of eq 2.27 (omega_z theta, v1 theta, v2 theta) fitted to the
 * rows J~ of eq 2.29, [Iy x - Ix y, Ix, Iy], over the segment's frame-0 pixels carried into
 * frame j-1 by its motion so far; iterated with warping, coarse to fine, with an offset and a
 * linear ramp of brightness across the segment (the shading of a turning limb changes) and
 * Tukey weights (pixels an occluder covers). The pair motions compose into the motion from
 * frame 0 to frame j. A joint's motion is its segment's seen from its parent's segment,
 * M_parent^-1 M_joint: a rotation about the joint's fixed point in frame 0's image whatever
 * the parent does, so one A per joint holds all t pairs and is rank 1. The fitted locations
 * give new offsets; with passes > 1 support maps are redrawn from them and all is repeated. */
struct skel_planar_config {
	unsigned width, height;  /* frame size */
	unsigned levels;         /* pyramid levels, 0: automatic (trk_pyramid_create) */
	unsigned iterations;     /* per level at most, 0: 30 */
	unsigned passes;         /* support maps redrawn from the solved skeleton, 0: 1. A joint
				  * solved on a pass and not on the next keeps its solution. 2 passes
				  * measured: the leg 0.2 px instead of 0.2-0.6 at 640x480 from 10
				  * frames, but some 30-100 frame cases worse and twice the time */
	double robust_k;         /* Tukey cut-off, grey levels; 0: 20, < 0: least squares */
	double erode_px;         /* pixels nearer a segment's outline than this are not used, 0: 1.5 */
	double min_rotation_deg; /* a joint that turns less is reported as not moving, 0: 2 */
	size_t min_pixels;       /* fewer support pixels: the segment is not followed, 0: 70 */
	double joint_margin;     /* pixels nearer a joint than this share of its bone (parent to
				  * joint, prior, in the image) are used by no segment: a bone 20 %
				  * off moves the border between parent and child there. 0: 0.3
				  * (measured: 0.1-0.2 leave the tail 1.4-2.5 px off at 640x480,
				  * 0.35 loses small segments at 320x240), < 0: none */
	size_t max_pixels;       /* a segment uses at most this many pixels per level (an even
				  * spread), 0: 800 (1500 and all measured no better) */
	unsigned window;         /* frames per factorization window (longer takes are solved in
				  * windows sharing their end frames, and averaged), 0: 10 */
	double min_confidence;   /* a fit below this (1 - s2/s1) is rejected, 0: 0.75 */
	double max_move;         /* a joint moving further from the prior than this share of the
				  * prior's distance to its parent joint (+ 3 px) is rejected, 0: 0.5 */
	unsigned refine;         /* > 0: after the last pass every solved hinge's location and
				  * per-frame angles are refined together, at most this many
				  * Gauss-Newton steps on the brightness of its segment's frame-0
				  * pixels over all frames (parent motion as tracked); 0: none
				  * (see docs/skeleton_solve.md for what it gains) */
};

struct skel_joint_fit {
	int joint;               /* index in the skeleton */
	int parent_segment;      /* the joint whose segment the motion is measured against, -1 */
	enum skel_status status; /* SKEL_SOLVED or why not (no pixels count as SKEL_NO_MOTION) */
	double uv[2];            /* solved image position at frame 0 (the prior's if unsolved) */
	double prior_uv[2];      /* where the prior skeleton put it */
	struct skel_hinge hinge; /* q relative to prior_uv, image pixels */
	size_t pixels;           /* support pixels of the joint's segment at level 0 */
	double rms_residual;     /* of the segment's fits over the frames, grey levels */
	double refine_cost[2];   /* with cfg.refine: the mean Tukey cost before and after (0 0:
				  * not refined) */
	double refine_shift;     /* with cfg.refine: how far the refinement moved uv, pixels; 0:
				  * not kept (the cost did not fall, or it moved further than
				  * 3 px + 0.1 of the segment's radius from the SVD's location) */
};

struct skel_planar;

int skel_planar_create(const struct skel_planar_config *cfg, struct skel_planar **out);
void skel_planar_destroy(struct skel_planar *sp); /* NULL is fine */
/* Solves the joint locations from frames[0..n_frames) (n_frames - 1 frame pairs (0, j)).
 * skel: the prior skeleton (offsets to correct); values0: its channel values at frame 0 (the
 * tracked or initial pose); cam: the camera; caps: its capsules (as the tracker takes them),
 * whose ends at a child's offset follow the solved offsets between passes. fits gets
 * skel->n_joints entries (a joint with no rotation channel, an End Site or the root: status
 * SKEL_NO_MOTION, uv = prior). *out (may be NULL) gets a copy of skel with every solved joint's
 * OFFSET moved so that it projects to the solved uv at frame 0 (depth kept), End Sites and
 * unsolved joints kept. Returns 0 (even if some joints are unsolved: see fits), -EINVAL
 * (logged: sizes, too few frames) or -ENODATA (no joint solved). */
int skel_planar_solve(struct skel_planar *sp, const struct frame *const *frames, int n_frames,
		      const struct mo_motion *skel, const double *values0, const struct trk_camera *cam,
		      const struct trk_capsule *caps, int n_caps, struct skel_joint_fit *fits,
		      struct mo_motion **out);

/* Moves the capsule ends that sat at a child joint's offset in old_skel to that child's offset
 * in solved (same hierarchy): the tracker's capsules for the solved skeleton. Returns the
 * number of ends moved, or -EINVAL (different joint counts). */
int skel_capsules_follow(const struct mo_motion *old_skel, const struct mo_motion *solved,
			 struct trk_capsule *caps, int n_caps);

/* ---- using a solved skeleton (skel_take.c) -------------------------------------------- */

/* Copies every joint's OFFSET (End Sites included) from src into dst by joint name: a solved
 * skeleton's file (the BVH writer's safe form, every joint 3 rotation channels) into the
 * tracker's skeleton, whose channels are kept. Every joint of dst must be in src with the
 * same parent (same hierarchy); otherwise nothing is changed. src_name names src in the log
 * (NULL: "solved skeleton"). Returns the number of joints copied, or -EINVAL (logged). */
int skel_offsets_by_name(struct mo_motion *dst, const struct mo_motion *src, const char *src_name);
/* The same from a BVH file (mocap solve's output). Returns 0 or a negative errno (logged,
 * naming the file). */
int skel_offsets_from_bvh(const char *path, struct mo_motion *dst);

/* The appliance's flow in one call: solve the joint locations on the first frames of a take
 * (or a warm-up where every limb moves) with skel_planar_solve, then give back what the
 * tracker needs to follow the whole take with this dancer's proportions: the skeleton (the
 * prior's hierarchy and channels, solved offsets), its trk_body (hold: channels held fixed,
 * trk_body_create_held's patterns, NULL or "" none; map/n_free say which skeleton channel
 * every DOF is) and the capsules moved with the offsets (skel_capsules_follow). Start the
 * tracker with trk_track_create(cfg, out->body, out->caps, out->n_caps) and the pose values0
 * (through map) at frames[0]. */
struct skel_take {
	struct mo_motion *skel;       /* solved skeleton, one frame: values0 */
	struct trk_body *body;
	int *map, n_free;             /* DOF k of body is channel map[k] of skel */
	struct trk_capsule *caps;
	int n_caps;
	struct skel_joint_fit *fits;  /* skel->n_joints: per joint, solved or why not */
	int n_solved;
};
/* Returns 0 (out filled; some joints may be unsolved, see fits), -ENODATA (no joint solved:
 * out is still filled, with the prior's offsets, so the take can be tracked anyway), or
 * -EINVAL (logged: bad input, a hold pattern the skeleton refuses; out is empty). Free out
 * with skel_take_release (also fine on an empty or zeroed one). */
int skel_solve_take(struct skel_planar *sp, const struct frame *const *frames, int n_frames,
		    const struct mo_motion *prior, const double *values0, const struct trk_camera *cam,
		    const struct trk_capsule *caps, int n_caps, const char *hold, struct skel_take *out);
void skel_take_release(struct skel_take *take);

/* ---- the 3D image side (eq 2.27-2.40 under scaled orthography) ------------------------ */

/* Every segment (its support pixels at frame 0's prior pose, with the depth of the prior's
 * capsules there, trk_support_render) is followed frame pair by frame pair (j-1, j) by a
 * rigid motion of space seen through the scaled orthographic camera: the 5 observable
 * unknowns of eq 2.27 (omega dtheta, v1 dtheta, v2 dtheta), fitted to the rows J~ of eq
 * 2.29, [-Iy z, Ix z, Iy x - Ix y, Ix, Iy] (x, y, z the pixel's surface point relative to the
 * segment's centroid), with brightness offset and ramp and Tukey weights as the planar side;
 * iterated with warping, coarse to fine, inverse compositional. The steps compose into the
 * motion M_j from frame 0 to frame j (v3, the motion along the viewing axis, is unseen and is
 * fixed per joint so that the joint keeps one depth on both sides). A joint's motion is its
 * segment's seen from its parent's, M_parent^-1 M_joint: a rotation about the joint's fixed
 * place whatever the parent does. Its twists (omega theta_j; v1 theta_j; v2 theta_j) for
 * j = 1..t form the 5 x t matrix A: skel_factor_hinge when it is rank 1 (knees, elbows: the
 * confidence passes), else skel_ball_center (hips, shoulders: three rotation channels). The
 * joint's depth correction and the fit are iterated (the v3 fix uses the joint's place). */
enum skel_joint_kind {
	SKEL_KIND_AUTO = 0, /* a hinge if A is rank 1 (confidence >= min_confidence), else a ball */
	SKEL_KIND_HINGE,    /* only a hinge fit; a low confidence: SKEL_IMPLAUSIBLE */
	SKEL_KIND_BALL,     /* only the ball centre */
};

struct skel_solve3d_config {
	unsigned width, height;  /* frame size */
	unsigned levels;         /* pyramid levels, 0: automatic (trk_pyramid_create) */
	unsigned iterations;     /* per level at most, 0: 20 */
	double robust_k;         /* Tukey cut-off, grey levels; 0: 20, < 0: least squares */
	double erode_px;         /* pixels nearer a segment's outline than this are not used, 0: 1.5 */
	double min_rotation_deg; /* a joint that turns less is reported as not moving, 0: 3 */
	size_t min_pixels;       /* fewer support pixels: the segment is not followed, 0: 60 */
	size_t max_pixels;       /* per segment and level at most (an even spread), 0: 600 */
	double joint_margin;     /* share of a bone (in the image) around each joint no segment
				  * uses (the prior's border between parent and child is unsure
				  * there), 0: 0.25, < 0: none */
	double min_confidence;   /* a hinge fit needs 1 - s2/s1 above this, 0: 0.8 */
	double max_move;         /* a joint further from the prior than this share of the prior
				  * bone to its parent (+ 3 px) is rejected, 0: 0.5 */
	unsigned refine;         /* rounds of the v3 fix and the fit, 0: 3 */
	unsigned window;         /* frames per factorization window (longer takes are solved in
				  * windows sharing their end frames, each taken back to frame 0
				  * through the parent's motion, and averaged), 0: all frames in one.
				  * 10 measured no better on the CMU renders (the segments' own
				  * tracking, not the factorization, loses them) */
	double min_conditioning; /* an AUTO joint whose hinge fit fails is taken as a ball only if
				  * skel_ball_center's conditioning is at least this, 0: 0.02 */
	int pair0;               /* > 0: every pair's composed motion is polished (finest level)
				  * against frame 0, the pair (0, j) itself, which does not drift;
				  * 0: composed steps only. Measured worse: the leg test's knee 2.3
				  * -> 7.9 px (frame 0's template against a limb turned tens of
				  * degrees, with the prior capsules' depths) */
	const enum skel_joint_kind *kinds; /* per joint of the skeleton (borrowed: it must
					    * outlive the solver), NULL: all AUTO */
};

struct skel_joint3d {
	int joint;               /* index in the skeleton */
	int parent_segment;      /* the joint whose segment the motion is measured against, -1 */
	enum skel_status status; /* SKEL_SOLVED or why not */
	int ball;                /* 1: solved as a ball joint (skel_ball_center), 0: a hinge */
	double pos[3];           /* solved world position at frame 0 (the prior's if unsolved) */
	double prior_pos[3];     /* where the prior skeleton put it */
	double axis[3];          /* hinges: the unit axis in world coordinates at frame 0 */
	struct skel_hinge hinge; /* the hinge fit (omega in camera coordinates, q relative to the
				  * prior, image pixels and image-scaled depth) */
	struct skel_ball ball_fit; /* the ball fit (same frame), when tried */
	size_t pixels;           /* support pixels of the joint's segment at level 0 */
	double rms_residual;     /* of the segment's fits over the frames, grey levels */
};

struct skel_solve3d;

int skel_solve3d_create(const struct skel_solve3d_config *cfg, struct skel_solve3d **out);
void skel_solve3d_destroy(struct skel_solve3d *s); /* NULL is fine */
/* Solves the joint locations from frames[0..n_frames) (pairs (0, j), j = 1..n_frames-1), as
 * skel_planar_solve takes them: skel the prior, values0 its channel values at frame 0, cam the
 * camera, caps its capsules. fits gets skel->n_joints entries (a joint with no rotation
 * channel, an End Site, the root: SKEL_NO_MOTION). *out (may be NULL) gets a copy of skel with
 * every solved joint's OFFSET moved to its solved 3D place at frame 0 (unsolved joints and
 * End Sites ride on their parents). Allocates its per-solve buffers once per call (none per
 * frame). Returns 0 (some joints may be unsolved: see fits), -EINVAL (logged: sizes, fewer
 * than 2 frames) or -ENODATA (no joint solved; with 2 frames every joint is
 * SKEL_TOO_FEW_FRAMES, one pair cannot show a rank). */
int skel_solve3d_solve(struct skel_solve3d *s, const struct frame *const *frames, int n_frames,
		       const struct mo_motion *skel, const double *values0, const struct trk_camera *cam,
		       const struct trk_capsule *caps, int n_caps, struct skel_joint3d *fits,
		       struct mo_motion **out);

/* ---- the 3D side through the kinematic chain (skel_chain.c) --------------------------- */

/* Segments followed by the tracker itself (trk_track_*: the whole chain, silhouette and
 * coverage rows, the caller's camera: scaled orthographic or perspective) with every joint k
 * to be solved given three position channels before its rotations, whose values are its
 * OFFSET (trk_body's position channels replace the offset). Let the true offset be o and the
 * model's o' = o - e. A step j-1 -> j that follows the child's true motion moves the channels
 * from o' + d_{j-1} to o' + d_j with d_j - R_rel,j d_{j-1} = (I - R_rel,j) e (in the parent's
 * frame; R_rel,j = R_k(j) R_k(j-1)^T, the change of the joint's rotation relative to its
 * parent): v = -omega x q of the thesis for a finite turn. Two rows per pair (the image-plane
 * components in the camera frame; depth is barely seen), least squares over all pairs (3x3
 * normal matrix; directions no rotation sees, such as a hinge's axis, are taken from the
 * prior and counted), iteratively reweighted. offsets += e, capsules follow, re-track from
 * frame 0: `passes` times. Or (method SEARCH) each bone's length searched on how well the plain
 * tracker follows the frames with it (mean IoU with the foreground). docs/skeleton_solve.md
 * "Through the kinematic chain" has what each gives on real motion (the rows: nothing yet). */
enum skel_chain_method {
	SKEL_CHAIN_RELATION = 0, /* the offsets from the rows above */
	SKEL_CHAIN_SEARCH,       /* only the length search (below) */
	SKEL_CHAIN_BOTH,         /* the rows, then the search from their answer */
};

struct skel_chain_config {
	enum skel_chain_method method;
	struct trk_track_config track; /* the tracker's settings (width, height required); its
					* per-DOF arrays are not used (the solver's body has other
					* DOFs): see limits and offset_prior */
	struct trk_bg *bg;       /* background for track.silhouette > 0 (borrowed), NULL: none */
	const char *hold;        /* channels held, trk_body_create_held patterns; NULL: none */
	int limits;              /* 1: trk_cmu_limits on the rotation channels (CMU names) */
	unsigned passes;         /* tracking passes, each followed by an offset update; 0: 4 */
	int all_at_once;         /* 1: every chosen joint's offset free on every pass; 0: the joints
				  * of even depth on even passes, of odd depth on odd ones (a joint
				  * and its parent are never free together) */
	int reset;               /* 1: the offsets are put back to the model's before every step
				  * (trk_track_start on frame j-1, d_{j-1} = 0); 0: carried */
	int consecutive;         /* 1: rows from the pairs (j-1, j); 0: from (0, j), where the
				  * composed motion is the same relation with d_0 = 0 and a turn
				  * that grows with j */
	double joint_margin;     /* > 0: every capsule's ends pulled in by this share of its length
				  * plus its radius (at most 0.4 of it) for the solve's tracking, so
				  * that the pixels around a joint, whose labels a wrong bone moves,
				  * are used by no segment; 0: none */
	double offset_prior;     /* the tracker's prior (towards frame t) on the position channels,
				  * times track.prior; 0: 1 */
	size_t min_pixels;       /* a joint whose own segment shows fewer support pixels at frame 0
				  * (prior pose) is not solved; 0: 150 */
	double min_rotation_deg; /* a joint whose largest turn (R_rel's angle over the rows) is
				  * under this is SKEL_NO_MOTION; 0: 8 (a knee held still on the
				  * swinging leg of the test reads 4.7 degrees: the tracker's
				  * own noise) */
	double min_conditioning; /* directions of the normal matrix under this share of its largest
				  * eigenvalue come from the prior (q_free); 0: 0.05 */
	double max_move;         /* |e| above this share of the prior bone (+ 2 % of the
				  * skeleton's size) is SKEL_IMPLAUSIBLE; 0: 0.5 */
	double max_split;        /* the halves of the pairs solved apart must give e within this
				  * share of the prior bone (+ 0.1 % of the skeleton's size), else
				  * SKEL_IMPLAUSIBLE; 0: 0.1 */
	int no_verify;           /* 1: skip the final check (summary: the plain tracker on the
				  * solved skeleton must follow the frames at least as well as on the
				  * prior, else every joint goes back to the prior) */
	unsigned search_sweeps;  /* SEARCH, BOTH: every chosen bone's length (and the End Sites
				  * below them) scaled by 1 +- search_step in turn, up to 3 steps
				  * while the plain tracker's fit over the frames (summary) improves;
				  * this many sweeps, the step halved each; 0: 4 */
	double search_step;      /* 0: 0.1 */
	unsigned search_coarse;  /* SEARCH, BOTH: the first this many of the sweeps on the frames,
				  * camera and background at half size (the tracker's own level 1:
				  * about a fifth of the time per try), the rest at full size;
				  * 0: all but the last (docs/skeleton_solve.md: measured) */
	int search_full_size;    /* 1: every sweep at full size (search_coarse ignored) */
	double abort_margin;     /* > 0: a search try whose running fit falls behind the best's by
				  * more than this a frame (after frame 5) is stopped as lost; 0:
				  * every try runs over all frames */
	const int *solve;        /* per joint: non-zero = try to solve it; NULL: every joint with a
				  * free rotation channel, a parent and enough pixels */
};

struct skel_chain_fit {
	int joint;
	enum skel_status status; /* SKEL_SOLVED, or why the prior's offset was kept */
	double offset[3];        /* the solved OFFSET (the prior's if unsolved) */
	double prior_offset[3];
	int q_free;              /* directions of e taken from the prior (0..3) */
	double conditioning;     /* lambda_min / lambda_max of the last pass's normal matrix */
	double rms_residual;     /* of the rows, world units, last pass */
	double rms_step;         /* rms of the rows' right side (the observed d motion) */
	int pairs;               /* frame pairs used, last pass */
	double rotation_deg;     /* the largest relative turn over the rows, last pass */
	double axis[3];          /* rank-1 fit (skel_factor_hinge) of the relative rotations: the
				  * hinge axis in world coordinates at frame 0 */
	double axis_confidence;  /* its 1 - s2/s1 (1: a pure hinge) */
	double bend_axis[3];     /* every joint with one child bone, whatever its status: the
				  * normal of the plane the child bone's direction (relative to the
				  * parent, world at frame 0) sweeps over a tracking run on the
				  * answer; blind to the limb's twist about itself, which the rank-1
				  * axis is not (docs/skeleton_solve.md) */
	double bend_confidence;  /* 1 - lambda_min / lambda_mid of that scatter (1: planar) */
	double bend_deg;         /* the child bone's largest turn from frame 0 in that run */
	size_t pixels;           /* the joint's own support pixels at frame 0 */
	double last_e;           /* |e| of the last pass (world units): how far it still moved */
	double split;            /* |e(first half) - e(second half)|, last pass (INFINITY: a half
				  * did not pin the same directions) */
};

struct skel_chain_summary {
	int n_solved;            /* joints solved in the answer */
	int verified;            /* 1: the check below ran */
	double fit_prior, fit_solved; /* the plain tracker over the frames on the prior and on the
				  * solved skeleton: mean IoU with the foreground (with a
				  * background), else minus the mean rms residual (grey levels) */
	int reverted;            /* joints put back to the prior because fit_solved < fit_prior */
	int evaluations;         /* tracking runs of the length search */
	int evaluations_coarse;  /* of them, on the half-size view (search_coarse) */
};

/* Solves the OFFSETs of the chosen joints from frames[0..n_frames) (n_frames >= 3), skel the
 * prior, values0 its channel values at frame 0 (the pose the tracker starts from), cam the
 * camera, caps the prior's capsules. fits gets skel->n_joints entries. *out (may be NULL) gets
 * a copy of skel with the solved offsets (End Sites and unsolved joints kept); summary (may
 * be NULL) the final check's and the search's figures. Allocates per call (the tracker, its
 * body, the rows), not per frame; every search step is one tracking run over the frames.
 * Returns 0 (some joints may be unsolved), -EINVAL (logged) or -ENODATA (no joint solved: *out
 * is still the prior's copy). */
int skel_chain_solve(const struct skel_chain_config *cfg, const struct frame *const *frames, int n_frames,
		     const struct mo_motion *skel, const double *values0, const struct trk_camera *cam,
		     const struct trk_capsule *caps, int n_caps, struct skel_chain_fit *fits,
		     struct skel_chain_summary *summary, struct mo_motion **out);

/* skel_solve_take with skel_chain_solve instead of the planar side (cfg->hold gives the body's
 * held channels; out->fits in the planar side's terms: status, pixels, uv and prior_uv at frame
 * 0, hinge empty). The same returns and ownership as skel_solve_take. */
int skel_solve_take_chain(const struct skel_chain_config *cfg, const struct frame *const *frames, int n_frames,
			  const struct mo_motion *prior, const double *values0, const struct trk_camera *cam,
			  const struct trk_capsule *caps, int n_caps, struct skel_take *out);

#ifdef __cplusplus
}
#endif
