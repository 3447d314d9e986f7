/* SPDX-License-Identifier: MIT */
/* tracker: image pyramids and gradients, and the gradient-based affine tracker (thesis 2.2.2-2.2.3).
 *
 * Images are float planes with 64-byte aligned rows, so the per-pixel loops vectorize. Every
 * buffer is made once per image size (trk_image_create, trk_affine_create); the per-frame
 * calls never allocate.
 *
 * Coordinates: pixel (x, y) is the centre of column x, row y; (0, 0) is the top-left pixel.
 * Pyramid level l+1 samples level l at its even pixels, so a point at x on level l is at x / 2
 * on level l+1: an affine matrix keeps its linear part across levels and halves its shift. */
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "common/frame.h"
#include "motion/motion.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- images -------------------------------------------------------------------------- */

#define TRK_ALIGN 64 /* bytes; every row of a trk_image starts on this boundary */

struct trk_image {
	float *data;             /* row y at data + y * stride; owned by the image */
	unsigned width, height;
	size_t stride;           /* floats between rows: a multiple of TRK_ALIGN / sizeof(float) */
};

/* Allocates a width x height image (contents zero). Aborts on out of memory, like xcalloc.
 * Returns 0 or -EINVAL (a zero or absurd size). */
int trk_image_create(struct trk_image *img, unsigned width, unsigned height);
void trk_image_destroy(struct trk_image *img); /* zeroes *img; a zeroed image is fine */

/* Converts 8-bit luma (the frame's size must equal dst's) to float, values unchanged. */
void trk_image_from_luma(struct trk_image *dst, const uint8_t *luma, size_t luma_stride);

/* Separable binomial smoothing [1 4 6 4 1]/16 in x and y (a Gaussian of sigma 1), edges
 * replicated. dst has src's size and may not alias it; scratch holds width + 4 floats. */
void trk_smooth(const struct trk_image *src, struct trk_image *dst, float *scratch);
/* One pyramid step: the binomial smoothing of src sampled at its even pixels, so dst is
 * ceil(w/2) x ceil(h/2). scratch holds src->width + 4 floats. */
void trk_pyr_down(const struct trk_image *src, struct trk_image *dst, float *scratch);
/* Spatial gradients by central differences, (I(x+1) - I(x-1)) / 2, one-sided at the edges;
 * gx, gy have src's size. */
void trk_gradient(const struct trk_image *src, struct trk_image *gx, struct trk_image *gy);
/* The temporal difference of eq 2.2, It = I(t) - I(t+1) (after warping I(t+1) back onto
 * I(t)); with this sign Ix ux + Iy uy = It for the displacement u from t to t+1. */
void trk_temporal_diff(const struct trk_image *i0, const struct trk_image *i1, struct trk_image *it);

/* An affine map of the plane, x' = m[0] x + m[1] y + m[2], y' = m[3] x + m[4] y + m[5]. */
struct trk_affine_map {
	double m[6];
};
/* dst(x, y) = src(M (x, y)) by bilinear interpolation. Where M (x, y) falls outside src
 * (beyond the outer pixel centres) dst gets `outside`. Returns the number of such pixels. */
size_t trk_warp_affine(const struct trk_image *src, const struct trk_affine_map *map,
		       struct trk_image *dst, float outside);

/* ---- pyramids ------------------------------------------------------------------------ */

#define TRK_MAX_LEVELS 8

struct trk_pyramid; /* opaque: the levels and their scratch */

/* levels: 0 picks enough levels that the coarsest is about 40 pixels on its short side,
 * at least 3 (fewer only if the image is too small to halve). Returns 0 or -EINVAL. */
int trk_pyramid_create(unsigned width, unsigned height, unsigned levels, struct trk_pyramid **out);
void trk_pyramid_destroy(struct trk_pyramid *pyr); /* NULL is fine */
unsigned trk_pyramid_levels(const struct trk_pyramid *pyr);
/* Rebuilds every level from luma of the pyramid's size. Level 0 is the luma itself, or its
 * binomial smoothing when smooth0 is non-zero; level l+1 = trk_pyr_down(level l). */
void trk_pyramid_build(struct trk_pyramid *pyr, const uint8_t *luma, size_t luma_stride, int smooth0);
/* Borrowed until the next build or destroy. */
const struct trk_image *trk_pyramid_level(const struct trk_pyramid *pyr, unsigned level);

/* ---- affine tracker (eq 2.3-2.8) ----------------------------------------------------- */

/* Parameters phi = [a1 a2 a3 a4 dx dy] of eq 2.3 in full-resolution pixels: the point x of
 * frame t is at W(x) = x + [a1 a2; a3 a4] x + [dx; dy] in frame t+1, so that
 * I(W(x), t+1) = I(x, t) (eq 2.1). The same matrix as OpenCV's findTransformECC warp with
 * frame t as the template: [[1+a1, a2, dx], [a3, 1+a4, dy]]. */
enum trk_status {
	TRK_CONVERGED = 0,    /* the last update moved no corner of the region more than min_step_px */
	TRK_MAX_ITERATIONS,   /* still moving when the finest level ran out of iterations: phi is the last estimate */
	TRK_DEGENERATE,       /* too little texture or too few pixels to fix 6 parameters (eq 2.8 singular) */
	TRK_OUT_OF_VIEW,      /* the warped region left frame t+1 (under 1/4 of it still inside) */
};
const char *trk_status_name(enum trk_status status);

struct trk_affine_config {
	unsigned width, height;   /* frame size */
	unsigned levels;          /* pyramid levels, 0: automatic (see trk_pyramid_create) */
	unsigned max_iterations;  /* per level, 0: 30 */
	double min_step_px;       /* converged when an update moves the region's corners less than
				   * this many full-resolution pixels; 0: 0.001 */
	int no_smoothing;         /* 1: level 0 is the raw luma (default: binomially smoothed, which
				   * makes the gradients of real, noisy frames better behaved) */
	double robust_k;          /* > 0: robust fit, Tukey's biweight with cut-off robust_k gray levels:
				   * pixels whose It exceeds it (occluders, a moving person, loose
				   * clothing) stop pulling. It must stay above what inliers show at
				   * strong edges (20 suits webcam frames; 10 already costs accuracy).
				   * B^T B is then formed every iteration (about 1.5-2x the time).
				   * 0: least squares */
};

struct trk_affine_result {
	enum trk_status status;
	unsigned iterations;        /* all levels */
	unsigned finest_iterations; /* at level 0 */
	double last_step_px;        /* the last update's largest corner move, full-resolution px */
	double rms_residual;        /* of It over the region's pixels inside frame t+1, gray levels */
	size_t pixels;              /* pixels of the region inside frame t+1 at level 0 */
};

struct trk_affine; /* opaque: both pyramids, gradients, and the template's normal matrices */

/* Returns 0 and sets *out, or -EINVAL (logged). */
int trk_affine_create(const struct trk_affine_config *cfg, struct trk_affine **out);
void trk_affine_destroy(struct trk_affine *trk); /* NULL is fine */
/* Takes frame t (the template) and its optional support map (mask: non-zero = the pixel
 * belongs to the tracked region; NULL = the whole frame). Both are read during the call only.
 * Returns 0, -EINVAL (wrong size; logged) or -ENODATA (the mask selects no pixel). */
int trk_affine_set_template(struct trk_affine *trk, const struct frame *f0, const uint8_t *mask,
			    size_t mask_stride);
/* Aligns frame t+1 to the template, coarse to fine: at each level, warp I(t+1) by the current
 * phi, form It and solve eq 2.8 for the update, combine, repeat until converged (the iteration
 * after eq 2.8). phi is the starting guess on entry (zeros: identity; a prediction helps
 * large motion) and the estimate on return, whatever the status. The gradients and B^T B of
 * eq 2.8 come from frame t (the inverse-compositional form, Baker & Matthews 2004), so they
 * are formed once per template, not once per iteration; the fixed point is the same.
 * Returns 0 (see res->status: not converging is reported, not an error), -EINVAL (wrong
 * size; logged) or -ENODATA (no template). */
int trk_affine_track(struct trk_affine *trk, const struct frame *f1, double phi[6],
		     struct trk_affine_result *res);
/* set_template(f0, mask) then track(f1). */
int trk_affine_pair(struct trk_affine *trk, const struct frame *f0, const struct frame *f1,
		    const uint8_t *mask, size_t mask_stride, double phi[6], struct trk_affine_result *res);

/* The map x -> W(x) of phi (for warping, comparing, drawing). */
void trk_affine_phi_to_map(const double phi[6], struct trk_affine_map *map);
/* The largest distance between W(c) and W'(c) over the four corners c of the rectangle
 * [x0, x1] x [y0, y1]: how far apart two estimates put a region. */
double trk_affine_corner_distance(const double phi_a[6], const double phi_b[6], double x0, double y0,
				  double x1, double y1);

/* ---- kinematic chain (eq 2.9-2.13) -------------------------------------------------- */

/* A skeleton as a product of exponentials (eq 2.13). Every channel of a joint is one 1-DOF
 * twist defined in the rest pose (all channels zero), where every joint frame is aligned
 * with the world: a rotation channel about the joint's rest axis through its rest position,
 * a position channel a translation along its rest axis. The twists' parameters are then the
 * BVH channel values themselves (DESIGN.md "Twists and BVH agree exactly"); rotations are
 * taken in degrees, as in the file, and converted here. */
struct trk_body; /* opaque */

/* Builds the chain of a skeleton (its frames are not used). Keeps nothing of skel.
 * Returns 0 and sets *out, or -EINVAL (logged: no joints). */
int trk_body_create(const struct mo_motion *skel, struct trk_body **out);
void trk_body_destroy(struct trk_body *body); /* NULL is fine */
int trk_body_n_joints(const struct trk_body *body);
int trk_body_n_dofs(const struct trk_body *body); /* = the skeleton's channel count */
/* The joint that DOF k (= channel k) moves, and whether it is a rotation (else a position). */
int trk_body_dof_joint(const struct trk_body *body, int k);
int trk_body_dof_rotation(const struct trk_body *body, int k);

/* World transform of every joint for one frame's channel values, by the product of
 * exponentials: the same numbers as mo_fk, computed the tracker's way. world has
 * trk_body_n_joints entries. Does not allocate. */
void trk_body_pose(const struct trk_body *body, const double *values, struct mo_xform *world);
/* The same, plus the current spatial twist of every DOF (eq 2.18): twist[k] = (v, w), so that
 * a point p rigidly attached to a joint that DOF k moves has velocity w x p + v per radian
 * (rotation channels) or per unit (position channels) of that DOF; a DOF not on the point's
 * chain does not move it. twist has trk_body_n_dofs entries. */
void trk_body_twists(const struct trk_body *body, const double *values, struct mo_xform *world,
		     double (*twist)[6]);
/* Whether DOF k is on the chain from the root to joint j (moves joint j's segment). */
int trk_body_dof_moves(const struct trk_body *body, int k, int j);

/* ---- the chain's linear system (eq 2.19-2.26) ---------------------------------------- */

/* A world point X goes to camera coordinates Q = r X + t (image y down when the camera's y
 * points down), then to the image by one of two projections:
 * - focal == 0 (a zeroed struct): scaled orthographic (eq 2.14), the pixel (scale Q_x + cx,
 *   scale Q_y + cy); depth = scale Q_z, in the same units as the image.
 * - focal > 0: perspective from the centre of projection at Q = 0, the pixel
 *   (focal Q_x / Q_z + cx, focal Q_y / Q_z + cy); depth = Q_z, in world units. The scale is
 *   then not used (the depth is the root's translation along the camera axis). */
struct trk_camera {
	double r[9], t[3];
	double scale;     /* scaled orthographic: pixels per world unit */
	double cx, cy;    /* image position of the camera axis */
	double focal;     /* perspective: focal length in pixels; 0: scaled orthographic */
};
void trk_camera_project(const struct trk_camera *cam, const double x[3], double img[2], double *depth);

/* The normal equations B^T B phi = B^T z of eq 2.8 for the body's motion between two frames,
 * with B_i = [H_i J_i] (eq 2.23): phi[0] = ds/s (the pose's scale, eq 2.20), phi[1 + k] the
 * change of DOF k (radians for rotation channels, units for position channels). The body's
 * own root channels carry the rest of the pose (rotation and image-plane translation), so
 * the BVH root gets the dancer's motion; under the scaled orthographic camera a translation
 * along its axis is unobservable and stays put (its column is zero). Under the perspective
 * camera it is observable (the depth) and the scale column is zero instead (phi[0] = 0).
 * Made once per body; no allocation after trk_chain_create. */
struct trk_chain;
int trk_chain_create(const struct trk_body *body, struct trk_chain **out);
void trk_chain_destroy(struct trk_chain *chain); /* NULL is fine */
int trk_chain_n_unknowns(const struct trk_chain *chain); /* 1 + DOFs */
/* Clears the sums and sets the linearization point: the channel values and camera at frame
 * t. Forms the world transforms and every DOF's twist in the camera frame. */
void trk_chain_begin(struct trk_chain *chain, const struct trk_camera *cam, const double *values);
/* World transforms at the linearization point (borrowed until the next begin). */
const struct mo_xform *trk_chain_world(const struct trk_chain *chain);
/* Adds one pixel of joint j's segment: its image position img (pixels) and depth (as from
 * trk_camera_project of the surface point), gradients ix, iy, and it = I(t) - I(t+1) after
 * warping (eq 2.2), with weight w (robust weights, support-map boundaries). Row (eq 2.24,
 * 2.26), scaled orthographic: [ix (x - cx) + iy (y - cy), for each DOF k on j's chain:
 * ix (w_y z - w_z y + v_x) + iy (w_z x - w_x z + v_y)] with (v, w) DOF k's twist in the
 * camera frame at image scale. Perspective, at the camera point P = (X, Y, Z) of the pixel:
 * [0, for each DOF k: g . v + w . (P x g)] with g = (f / Z) (ix, iy, -(ix X + iy Y) / Z),
 * the image velocity's gradient-weighted sum for P's velocity w x P + v. */
void trk_chain_add(struct trk_chain *chain, int joint, const double img[2], double depth, double ix,
		   double iy, double it, double w);
/* Adds a prior that holds the pose near a reference (Tikhonov): weight times the mean
 * diagonal of B^T B over the DOFs goes onto each DOF's diagonal (scale_weight times it onto
 * the scale's), pulling the solution towards -offset. offset has trk_chain_n_unknowns
 * entries: offset[0] = scale / reference scale - 1, offset[1 + k] = current minus reference
 * value of DOF k in the channel's units; NULL: zeros (plain Levenberg damping of the step).
 * DOFs the image barely sees then stay put instead of taking noise-driven steps. Call after
 * the last add. */
void trk_chain_prior(struct trk_chain *chain, double weight, double scale_weight, const double *offset);
/* The same with a weight per unknown: weight[u] (trk_chain_n_unknowns entries, u = 0 the
 * scale, 1 + k DOF k) times the mean diagonal of B^T B over the DOFs goes onto u's diagonal,
 * pulling it towards -offset[u] (NULL: zeros). Call after the last add. */
void trk_chain_prior_dofs(struct trk_chain *chain, const double *weight, const double *offset);
/* Solves (B^T B + damping diag(B^T B)) phi = B^T z (Cholesky); DOFs no pixel constrains get 0.
 * phi has trk_chain_n_unknowns entries. Returns 0 or -EDOM (not positive definite). */
int trk_chain_solve(struct trk_chain *chain, double damping, double *phi);
/* values += phi (in the channels' units: degrees for rotations), cam->scale *= 1 + phi[0]
 * (scaled orthographic only): the exponential-map update, since exp(xi t) exp(xi dt) = exp(xi (t + dt)) for one twist. */
void trk_chain_apply(const struct trk_chain *chain, const double *phi, double *values,
		     struct trk_camera *cam);
/* The normal equations gathered so far (adds, prior): btb gets the full symmetric B^T B
 * (n x n, row-major, n = trk_chain_n_unknowns), btz gets B^T z. For tests and benchmarks;
 * the sums are kept per segment until needed, so this is where they are formed. */
void trk_chain_normal(struct trk_chain *chain, double *btb, double *btz);

/* ---- support maps and the image-driven chain tracker (eq 2.19-2.26 on frames) --------- */

/* A solid of the body: a capsule rigid with joint `joint`, its axis from a to b in that
 * joint's frame (the same description as render/'s segments), radius in world units. */
struct trk_capsule {
	int joint;
	double a[3], b[3];
	double radius;
};

/* Support map of a pose: labels[y * width + x] = index + 1 of the capsule seen at that pixel
 * centre (saturating at 255), 0 for none; depth = the image-scaled camera z of that surface
 * (the depth trk_chain_add takes), INFINITY for none. Z-buffered ray casting: along the
 * camera's axis (scaled orthographic), or from the centre of projection through the pixel
 * centre (perspective; surfaces behind the camera are not seen). Does not allocate. */
void trk_support_render(const struct trk_capsule *caps, int n_caps, const struct mo_xform *world,
			const struct trk_camera *cam, unsigned width, unsigned height, uint8_t *labels,
			float *depth);

#define TRK_REF_BANK_MAX 16 /* entries of a reference bank at most (trk_track_config.reference_bank) */

struct trk_track_config {
	unsigned width, height;  /* frame size */
	unsigned levels;         /* pyramid levels, 0: automatic (see trk_pyramid_create) */
	unsigned iterations;     /* Gauss-Newton iterations per level at most, 0: 8 */
	double damping;          /* Marquardt damping of diag(B^T B), 0: 1e-3 */
	double prior;            /* weight of the prior towards frame t's pose (trk_chain_prior),
				  * 0: none */
	double scale_prior;      /* the same for the camera scale, 0: none; a large value (1e6)
				  * holds the scale (a camera at a known, fixed distance) */
	double min_step_deg;     /* a level is done when no angle moves more than this, 0: 0.01 */
	double robust_k;         /* > 0: Tukey biweight on It with this cut-off (gray levels) */
	int predict;             /* 1: start each frame from a constant-velocity prediction */
	double silhouette;       /* > 0 (needs trk_track_set_background): weight of the silhouette
				  * rows, which pull the model's outline pixels onto the outline of
				  * the frame's foreground (signed distance, trk_signed_distance); 1
				  * makes one outline pixel count as much as one textured pixel
				  * (the mean squared image gradient); 0: none */
	double fg_threshold;     /* foreground: |I - background| above this (gray levels) plus 3
				  * of the pixel's sigmas; 0: 10 */
	double sil_cutoff;       /* Tukey cut-off of the silhouette rows, pixels of the level; 0: 4;
				  * the coverage rows use twice it */
	double coverage;         /* > 0 (with silhouette): weight, relative to the silhouette rows',
				  * of the coverage rows: every foreground pixel the model misses
				  * pulls the model's nearest outline pixel towards it; 0: none */
	double lost_iou;         /* with silhouette: a frame whose model support and foreground
				  * overlap less than this (intersection over union) is lost, and
				  * the track recovers from the last good pose; 0: 0.5 */
	double good_iou;         /* a frame at least this good is remembered as the last good
				  * pose; 0: 0.7 */
	int no_smoothing;        /* 1: level 0 is the raw luma */
	double reference;        /* > 0: weight of the appearance anchor's rows (1: a reference
				  * pixel counts as much as a frame-t pixel): every support pixel of
				  * the start frame, moved with its segment to the estimate, should
				  * show frame t+1 its start brightness (Tukey, cut-off robust_k or
				  * 20 grey levels), unless frame t shows another segment or the far
				  * side there, or its normal turned over 45 degrees; it holds the
				  * track against drift while the body looks as it did; 0: none */
	double reference_refresh; /* > 0 (with reference): a keyframe: once a rotation DOF is this
				  * many degrees from the reference's pose and the frame is good
				  * (quality >= 0.5, and with the silhouette not lost), the reference is
				  * taken again from that frame; 0: the start frame for good. With a
				  * bank (reference_bank >= 2): the novelty that adds an entry, 0: 20 */
	double reference_cutoff; /* > 0: the Tukey cut-off (grey levels) of the reference rows instead
				  * of robust_k or 20. A large one (120) suits a figure that never hides
				  * a part of itself (the planar hop: 12.3 -> 4.2 px), but it costs the
				  * walks and dances, whose rows the cut-off keeps from occluded and
				  * reshaded pixels (docs/tracker.md, seventh part) */
	unsigned reference_bank;  /* >= 2 (with reference, up to TRK_REF_BANK_MAX): a bank of
				  * references instead of one. Entry 0 is the start frame, kept for
				  * good; an entry is added (and then kept: the earliest views have the
				  * least drift) from a good frame (quality >= reference_quality, and
				  * with the silhouette IoU >= reference_iou) once some segment is
				  * turned more than reference_refresh degrees, as the camera sees it,
				  * from its view in every entry. Each step anchors every segment to
				  * the entry whose view of that segment is nearest frame t's (the
				  * start frame whenever it is within reference_prefer degrees of the
				  * nearest). 0 or 1: the single reference above */
	unsigned reference_points; /* bank: support points stored per entry at the finest level
				  * (a quarter per coarser level, at least 64), spread evenly over
				  * the support when it has more; 0: 8192 */
	double reference_quality; /* bank: a frame's least quality, and the least quality of the bank
				  * rows it used (trk_track_result.reference_quality), to give an
				  * entry; 0: 0.5 */
	double reference_iou;    /* bank, with the silhouette: a frame's least IoU to give an entry,
				  * and a segment is stored only if that share of its pixels is
				  * foreground; 0: 0.8 */
	double reference_prefer; /* bank: degrees within which the start frame's view of a segment
				  * is taken over a nearer entry's (it is the only exact one); 0: 10,
				  * < 0: never preferred */
	int limb_search;         /* 1 (with silhouette): per-limb loss detection and re-detection.
				  * After each step, a limb (the chain below a shoulder or hip: the
				  * joint and the next one down, their rotations) one of whose
				  * segments has under limb_lost of its support pixels on foreground
				  * is searched with the rest of the body held: random and
				  * coordinate-descent hypotheses of its angles within limb_range
				  * degrees, scored by how its capsules cover foreground the rest of
				  * the body does not claim; the best replaces the limb's angles (the
				  * next step starts there) if it beats them by limb_margin of the
				  * limb's area (docs/tracker.md, eighth part); 0: off */
	double limb_lost;        /* limb search: a segment's foreground share below which its limb
				  * is lost; 0: 0.3 */
	double limb_range;       /* limb search: half-width (degrees) of the random hypotheses; 0: 40 */
	double limb_margin;      /* limb search: least gain of foreground no other segment claims, as a
				  * share of the limb's area; 0: 0.3 */
	double limb_appearance;  /* limb search: weight of the appearance check. Each limb keeps the
				  * brightness (pyramid level 1) of the surface points the start frame
				  * shows. A hypothesis is also scored by how unlike them frame t+1
				  * looks at its pose (0..1: half of one minus the normalized
				  * correlation along each line of a capsule, per capsule, weighed by
				  * area), times this weight and the limb's area; a move must not look
				  * less like the limb, and must cover clearly more free foreground
				  * or look clearly (0.15) more like it. A limb one of whose segments
				  * looks more unlike than limb_appearance_lost is flagged too, on
				  * foreground or not (docs/tracker.md, tenth part, b); 0: off */
	double limb_appearance_lost; /* limb search with the appearance: a limb is also flagged lost
				  * when one of its segments looks more unlike its start frame than
				  * this (0..1, see limb_appearance; 0.5 is no likeness); 0: 0.3 */
	int limb_appearance_refresh; /* limb search with the appearance, 1: a limb not flagged in a
				  * good frame (not lost, IoU >= good_iou) keeps that frame's
				  * appearance instead of the start frame's (a nearer view, but a
				  * drifted limb keeps its drift); 0: the start frame's */
	unsigned coarse_min_pixels; /* support pixels a segment needs at a coarser level (1 and up) for
				  * its rows to count there (a hand has a few at the coarsest);
				  * 0: 12, as at level 0 (docs/tracker.md, tenth part, b) */
	double fast_predict;     /* > 0 (without predict): a joint whose rotation changed by more than
				  * this many degrees in the last step starts the next step from the
				  * constant-velocity prediction of its rotations; the rest start at
				  * frame t's pose (docs/tracker.md, tenth part, b); 0: off */
	/* Per-DOF priors and joint limits (arrays of trk_body_n_dofs entries, borrowed: they
	 * must outlive the tracker; NULL: none). */
	const double *dof_prior; /* multiplies `prior` for each DOF; NULL: 1 each */
	const double *anchor;    /* weight (relative like `prior`) of a pull towards the pose
				  * given to trk_track_start: for DOFs the image barely sees, such
				  * as a limb's twist about its own axis (trk_twist_share) */
	const double *lo, *hi;   /* joint limits in the channels' units (degrees, position units):
				  * every estimate is clamped into [lo, hi] (trk_cmu_limits) */
};

struct trk_track_result {
	enum trk_status status;  /* CONVERGED, MAX_ITERATIONS, DEGENERATE (no pixels or singular
				  * system: the pose is kept), OUT_OF_VIEW (under 1/4 of the
				  * support pixels land inside frame t+1) */
	unsigned iterations;     /* all levels */
	double last_step_deg;    /* the last update's largest angle change */
	double rms_residual;     /* It over the finest level's support pixels, gray levels, at the
				  * last linearization point */
	size_t pixels;           /* support pixels used at the finest level */
	double quality;          /* 0..1: share of support pixels with |It| under 10 gray levels */
	size_t foreground;       /* foreground pixels of frame t+1 (silhouette rows on), else 0 */
	double iou;              /* with silhouette: model support (at the estimate) against the
				  * foreground, intersection over union; else 0 */
	int lost;                /* with silhouette: iou under lost_iou */
	int recovered;           /* the frame was lost and the pose was reset to the last good
				  * one, moved with the foreground's centroid (values and cam say
				  * where); the next step starts there */
	int keyframe;            /* the reference was taken again from this frame (reference_refresh),
				  * or with a bank this frame became a new entry */
	unsigned bank_entries;   /* with a bank: entries held after this step */
	double reference_quality; /* with a bank: share of the bank rows used at the finest level with
				  * |It| under 10 grey levels (as quality), -1 if none was used */
	unsigned limbs_lost;     /* with limb_search: limbs flagged lost after the step */
	unsigned limbs_redetected; /* of them, put back by the search (values has their new angles) */
};

struct trk_track; /* opaque: both frames' pyramids and gradients, the support data per level */

/* body and caps are borrowed and must outlive the tracker; caps' joints index body's joints.
 * Returns 0 and sets *out, or -EINVAL (logged). */
int trk_track_create(const struct trk_track_config *cfg, const struct trk_body *body,
		     const struct trk_capsule *caps, int n_caps, struct trk_track **out);
void trk_track_destroy(struct trk_track *t); /* NULL is fine */
/* Takes the first frame and its pose (channel values, trk_body_n_dofs of them, and camera).
 * Returns 0 or -EINVAL (wrong size; logged). */
int trk_track_start(struct trk_track *t, const struct frame *f0, const double *values,
		    const struct trk_camera *cam);
/* Tracks the next frame from the previous one: coarse to fine, at each level the support
 * pixels of frame t (from the capsules at frame t's pose, boundary pixels dropped) are moved
 * by the current estimate, frame t+1 and its gradients sampled there, the rows of eq 2.23-2.26
 * accumulated and solved, repeat. values and cam get the estimate (whatever the status); the
 * frame and estimate then become frame t. Does not allocate. Returns 0 (see res->status),
 * -EINVAL (wrong size; logged) or -ENODATA (not started). */
int trk_track_step(struct trk_track *t, const struct frame *f1, double *values, struct trk_camera *cam,
		   struct trk_track_result *res);

/* Adds the last frame (frame t, the one the last step or the start took) to the reference
 * bank as seen at the pose `values` (trk_body_n_dofs channel values; a pose known from outside:
 * a correction, a calibration pose, the truth of a benchmark), every segment with enough pixels
 * stored. The track's own pose is kept. Returns 0, -ENODATA (not started, or no bank) or
 * -ENOSPC (the bank is full). Does not allocate. */
int trk_track_bank_add(struct trk_track *t, const double *values);

/* A body for tracking with some channels held fixed (trk_limits.c): the skeleton rebuilt
 * without the channels that patterns select (mo_select_channels syntax, NULL or "" for none),
 * a held position at its value in `values` (the skeleton's channel values, e.g. the first
 * pose), a held rotation only at 0. map (skel->n_channels entries) gets, for every DOF of the
 * new body, the skeleton channel it is; *n_free their count. Returns 0, or -EINVAL (a
 * malformed pattern or one that matches nothing, a held rotation not 0; logged). */
int trk_body_create_held(const struct mo_motion *skel, const char *patterns, const double *values,
			 struct trk_body **out, int *map, int *n_free);

/* Per DOF of a body made by trk_body_create_held (map, n_free as it returned): how much the
 * DOF is a twist of its segment about its own axis, |cos| of the angle between the channel's
 * rest axis and the joint's first non-zero child offset (1: pure twist, which moves the
 * segment's pixels only through its thin radius; 0 for positions and joints without a child
 * segment). */
void trk_twist_share(const struct mo_motion *skel, const int *map, int n_free, double *share);
/* Anatomical joint limits for CMU skeleton joint names (hips, knees, ankles, toes, spine,
 * neck, head, elbows; the shoulders and wrists are left free, their Euler angles wrap in
 * dance takes), in degrees, wide enough to hold every frame of the CMU walk and dance takes:
 * lo/hi (n_free entries) get the range of each DOF, -INFINITY/INFINITY where none is known.
 * Returns the number of limited DOFs. */
int trk_cmu_limits(const struct mo_motion *skel, const int *map, int n_free, double *lo, double *hi);

/* Background model and foreground silhouettes (trk_silhouette.c). */
struct trk_bg; /* opaque: per-pixel mean and spread of the empty scene, and scratch */
/* Returns 0 and sets *out, or -EINVAL (logged). */
int trk_bg_create(unsigned width, unsigned height, struct trk_bg **out);
void trk_bg_destroy(struct trk_bg *bg); /* NULL is fine */
/* Adds one frame of the empty scene. Returns 0 or -EINVAL (wrong size; logged). */
int trk_bg_add(struct trk_bg *bg, const struct frame *f);
/* A known flat background (a rendered scene, a plain wall): every pixel this level, no spread. */
void trk_bg_set_flat(struct trk_bg *bg, double level);
/* dst (made (w + 1) / 2 x (h + 1) / 2) := src at half size as the tracker's pyramid makes its
 * level 1 (binomial smoothing of the mean and of the spread, pixel x at src's 2x). Returns 0,
 * -EINVAL (wrong size) or -ENODATA (src has no frame); logged. */
int trk_bg_half(const struct trk_bg *src, struct trk_bg *dst);
/* A model from outside (trk_bgtake_estimate): per-pixel mean and spread (width * height each,
 * row after row, spread >= 0 in grey levels), standing for `frames` frames. Returns 0 or
 * -EINVAL (frames 0; logged). */
int trk_bg_set_model(struct trk_bg *bg, const float *mean, const float *sd, size_t frames);
/* on != 0: trk_bg_foreground divides each frame's exposure out first (a camera's automatic
 * gain): the frame's gain g against the model is the median of I / mean over a grid of the
 * model's pixels, and the test becomes |I - g mean| > threshold + 3 g sigma. Off by default
 * (a calibrated kiosk scene or a flat render need none); trk_bgtake turns it on. */
void trk_bg_set_gain(struct trk_bg *bg, int on);
double trk_bg_last_gain(const struct trk_bg *bg); /* the last foreground's g; 1 when off */
size_t trk_bg_frames(const struct trk_bg *bg); /* frames added (1 after set_flat) */
void trk_bg_size(const struct trk_bg *bg, unsigned *width, unsigned *height);
/* Foreground mask of a frame (width * height bytes, 1 = foreground): |I - mean| above
 * threshold + 3 sigma of the pixel, then closed with a 3x3 square and its holes (background
 * not connected to the image border) filled. Returns the foreground pixel
 * count, -EINVAL (wrong size) or -ENODATA (no background frame); logged. Does not allocate. */
int trk_bg_foreground(struct trk_bg *bg, const struct frame *f, double threshold, uint8_t *mask);
/* Signed distance (pixels) to the mask's outline: -0.5 on the last foreground pixels, +0.5 on
 * the first background ones, more negative inside, positive outside (exact Euclidean). out has
 * the model's size. Uses bg's scratch; does not allocate. */
void trk_signed_distance(struct trk_bg *bg, const uint8_t *mask, struct trk_image *out);

/* For every pixel, the index (y * width + x) of the nearest pixel with sites[] != 0 (exact
 * Euclidean; ties either way), in nearest (width * height). Returns 0, or -ENODATA (no site:
 * every entry -1). Uses bg's scratch (bg of the same size); does not allocate. */
int trk_nearest_site(struct trk_bg *bg, const uint8_t *sites, int32_t *nearest);
/* trk_nearest_site at the pixels with where[] != 0 only (where NULL: every pixel; the same
 * sites as trk_nearest_site gives there); nearest is left as it was elsewhere. */
int trk_nearest_site_in(struct trk_bg *bg, const uint8_t *sites, const uint8_t *where, int32_t *nearest);

/* The static background of a take estimated from the take's own frames (trk_bgtake.c), for
 * video without empty frames: the camera is fixed and the person moves, so each pixel shows
 * its scene in more of the frames, or for longer, than anything else. Frames are offered one
 * by one (every frame of the take, in order); a bounded sample evenly spread over the whole
 * take is kept (max_frames planes, allocated at create; add does not allocate). Per pixel a
 * cluster of kept values within `tolerance` grey levels is chosen (by `method`); its mean is
 * the background, its share of the kept frames the pixel's support (confidence), its standard
 * deviation the spread, raised towards 85 grey levels (never foreground) as the support falls
 * from full_support to min_support, so that pixels the person hardly ever uncovered get a weak
 * foreground test rather than a wrong one. */
enum trk_bgtake_method {
	TRK_BGTAKE_RUN = 0,  /* the cluster around the longest run of consecutive still values */
	TRK_BGTAKE_MODE,     /* the cluster with the most values */
	TRK_BGTAKE_MEDIAN,   /* the cluster around the per-pixel median */
};
const char *trk_bgtake_method_name(enum trk_bgtake_method m);
struct trk_bgtake_config {
	unsigned width, height;
	unsigned max_frames;   /* frames kept, even, 2..1024; 0: 64 */
	enum trk_bgtake_method method;
	double tolerance;      /* grey levels either side of a cluster's centre; 0: 6 */
	double min_support;    /* support at and below which a pixel's spread is 85; 0: 0.2 */
	double full_support;   /* support from which the cluster's own spread is kept; 0: 0.5 */
	int no_fill;           /* 0: pixels under `confident` support choose, among their clusters,
				* the one nearest the confident pixels' background filled in across
				* them, or that fill itself (spread 10) if none is near it
				* (trk_bgtake.c, refill); 1: per pixel only */
	double confident;      /* fill: the support from which a pixel is taken as it is; 0: 0.8 */
	int no_gain;           /* 0: each kept frame's exposure (automatic gain) is divided out
				* before the estimate, and bg gets trk_bg_set_gain; 1: none */
	int align;             /* 1: each kept frame is registered to the kept frames' per-pixel
				* median (trk_bgalign, a shift and a gain) and resampled before the
				* estimate, for a camera that shifts by a few pixels; the estimate is
				* then in the median's view (trk_bgtake_shift). 0 (default): a fixed
				* camera */
};
struct trk_bgtake; /* opaque: the kept frames */
/* Returns 0 and sets *out, or -EINVAL (logged). */
int trk_bgtake_create(const struct trk_bgtake_config *cfg, struct trk_bgtake **out);
void trk_bgtake_destroy(struct trk_bgtake *bt); /* NULL is fine */
/* Offers the take's next frame. Returns 0 or -EINVAL (wrong size; logged). */
int trk_bgtake_add(struct trk_bgtake *bt, const struct frame *f);
size_t trk_bgtake_frames(const struct trk_bgtake *bt); /* frames kept */
/* Estimates the background from the kept frames (first dividing out their exposure, which
 * changes them: unless no_gain) into bg (trk_bg_set_model, trk_bg_set_gain; NULL: none) and,
 * where given (each width * height floats, or NULL), the mean, the spread given to bg, and the
 * support (0..1). Returns 0, -EINVAL (bg of another size) or -ENODATA (no frame); logged. */
int trk_bgtake_estimate(struct trk_bgtake *bt, struct trk_bg *bg, float *mean, float *spread,
			float *support);
/* With cfg.align, after trk_bgtake_estimate: kept frame i's shift against the estimate's view
 * (px: the estimate's x is at frame i's x + d). Returns 0 or -ENODATA (not aligned, or no
 * such frame). */
int trk_bgtake_shift(const struct trk_bgtake *bt, size_t i, double d[2]);

/* Registration of a take whose camera shifts by a few pixels (trk_bgalign.c): the motion of a
 * frame against a reference image is a translation d and an exposure gain g, f(x + d) =
 * g ref(x), fitted coarse to fine with Tukey weights (robust_k) and without the pixels the
 * caller excludes (the person). The camera of the taiji clip shows no affine part worth the
 * four extra parameters (docs/tracker.md, tenth part). Buffers are made at create; estimate
 * and frame do not allocate. */
/* A shift under this (px) is not resampled (trk_bgalign_frame, trk_bgtake's align): the
 * bilinear resampling blurs thin lines by more than such a shift moves them. */
#define TRK_BGALIGN_NEGLIGIBLE_PX 0.15
struct trk_bgalign_config {
	unsigned width, height;
	unsigned levels;          /* pyramid levels, 0: automatic (trk_pyramid_create) */
	unsigned max_iterations;  /* per level; 0: 20 */
	double robust_k;          /* Tukey cut-off, grey levels; 0: 20 */
	double max_shift;         /* px: a larger shift is a failed fit; 0: 16 */
	unsigned exclude_px;      /* trk_bgalign_frame: the last foreground grown by this; 0: width / 80, >= 2 */
};
struct trk_bgalign_result {
	enum trk_status status;   /* CONVERGED or MAX_ITERATIONS: d was updated; else it was kept */
	double dx, dy;            /* the shift, full-resolution px: ref(x) is at f(x + d) */
	double gain;              /* g */
	unsigned iterations;      /* all levels */
	double rms_residual;      /* of f / g - ref over the pixels weighted in, at the last level */
	size_t pixels;            /* those pixels */
};
struct trk_bgalign; /* opaque: the reference's pyramid and gradients, a frame's pyramid */
/* Returns 0 and sets *out, or -EINVAL (logged). */
int trk_bgalign_create(const struct trk_bgalign_config *cfg, struct trk_bgalign **out);
void trk_bgalign_destroy(struct trk_bgalign *a); /* NULL is fine */
/* The reference (width * height grey levels) and which pixels may be used: weight[k] >=
 * min_weight (weight NULL: all). Returns 0 or -ENODATA (under 1/16 of the pixels usable; logged). */
int trk_bgalign_set_reference(struct trk_bgalign *a, const float *ref, const float *weight, double min_weight);
/* Fits f's shift against the reference from the guess d (in: the guess, out: the estimate
 * if the fit succeeded, else unchanged); exclude (width * height, non-zero = not used; NULL:
 * none) is in f's coordinates, which for a few pixels' shift are nearly the reference's.
 * Returns 0 (see res->status) or -EINVAL / -ENODATA (wrong size, no reference; logged). */
int trk_bgalign_estimate(struct trk_bgalign *a, const struct frame *f, const uint8_t *exclude, double d[2],
			 struct trk_bgalign_result *res);
/* A per-pixel model in the reference's coordinates moved into those of a frame with shift d:
 * out(y) = in(y - d), bilinear; where y - d is outside the reference the mean is its nearest
 * and the spread 85 (never foreground). w * h floats each. */
void trk_bgalign_warp_model(const float *mean, const float *sd, unsigned w, unsigned h, double dx, double dy,
			    float *out_mean, float *out_sd);
/* A frame with shift d moved into the reference's coordinates: dst(x) = src(x + d), bilinear,
 * edges replicated (dst is w x h, stride w). */
void trk_bgalign_warp_luma(const uint8_t *src, size_t stride, unsigned w, unsigned h, double dx, double dy,
			   uint8_t *dst);
/* For tracking: the take's background (trk_bgtake_estimate's mean, spread and support, in the
 * estimate's view; copied). The reference is the mean where the
 * support is at least 0.5. Returns 0, -EINVAL or -ENODATA (logged). */
int trk_bgalign_set_model(struct trk_bgalign *a, const float *mean, const float *sd, const float *support,
			  size_t frames);
void trk_bgalign_reset(struct trk_bgalign *a); /* forget the last shift and foreground */
/* Per frame, before the tracker's step: f's shift against the model (from the last frame's,
 * without the last frame's foreground grown by exclude_px), the model warped into f's
 * coordinates and handed to bg (trk_bg_set_model; bg keeps its gain setting), and f's
 * foreground against it (threshold: trk_bg_foreground's, <= 0: 10) kept for the next frame.
 * Returns 0 or a negative errno (logged). */
int trk_bgalign_frame(struct trk_bgalign *a, const struct frame *f, double threshold, struct trk_bg *bg,
		      struct trk_bgalign_result *res);
/* The foreground of the last trk_bgalign_frame (width * height), or NULL before the first. */
const uint8_t *trk_bgalign_foreground(const struct trk_bgalign *a);

/* The background the silhouette rows use (borrowed; its size must be the frames'). NULL: none.
 * Returns 0 or -EINVAL (logged). */
int trk_track_set_background(struct trk_track *t, struct trk_bg *bg);

/* Share (0..1) of joint j's support pixels at the last frame that are foreground, or -1 (no
 * pixel, or no silhouette): a segment's own quality. */
double trk_track_segment_quality(const struct trk_track *t, int joint);

/* Sets where the next trk_track_step starts (instead of frame t's pose or the prediction):
 * an outside prediction, or a pose to recover from. Only the camera's scale is taken from
 * cam (scaled orthographic; under perspective nothing: the depth is in the values). Returns 0 or -ENODATA (not started). */
int trk_track_guess(struct trk_track *t, const double *values, const struct trk_camera *cam);

#ifdef __cplusplus
}
#endif
