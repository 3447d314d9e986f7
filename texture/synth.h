/* SPDX-License-Identifier: MIT */
/* synth: kernel-density synthesis of cyclic motion with foot constraints (thesis ch. 3).
 *
 * Analysis (3.3.1): the phases of a walk from foot contacts (forward kinematics:
 * height and speed of the ankle and toe joints), every channel split into Laplacian
 * bands (texture.h), and per channel, band and phase a Gaussian kernel density over
 * [value, its previous N values, the values of the joints nearer the body centre].
 * Synthesis (3.3.2): sampling band by band and frame by frame from those conditional
 * densities, centre of the body outward; then alternating hard constraints (the
 * standing foot's ankle on its footstep, leg angles by damped least squares) and soft
 * constraints (ascent on the density of [value, N past, N future, centre joints]).
 * Angles are BVH degrees, positions file units. Not thread-safe per object. */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "motion/motion.h"

/* --- kernel densities --------------------------------------------------------------- */

/* n points in d dimensions (row-major), one Gaussian kernel of width sigma[k] per
 * dimension on each. Dimension 0 is the free variable of the conditionals; 1..d-1 are
 * conditioning features. With index set, a k-d tree (split on conditioning dimensions,
 * a bounding box per node, so any subset of dimensions can be queried) finds the
 * kernels near a query: a kernel is skipped only if its weight is below 1e-12 of the
 * nearest one's, so results match the full sum to that relative precision, and
 * samples pick kernels in point order either way. d is 1..32 (NULL otherwise). */
struct syn_kde;
struct syn_kde *syn_kde_create(const double *pts, size_t n, int d, const double *sigma,
			       bool index);
void syn_kde_destroy(struct syn_kde *k);   /* NULL is fine */
size_t syn_kde_count(const struct syn_kde *k);
/* The normalized joint density at x (d values): (1/n) sum_i prod_k N(x_k; p_ik, s_k). */
double syn_kde_density(const struct syn_kde *k, const double *x);
/* The conditional density of dimension 0 at x0 given the conditioning values c[1..d-1]
 * selected by mask (bit k-1 set: dimension k is conditioned on; 0 = the 1-D marginal).
 * c[0] is ignored. A mixture of Gaussians in x0, so it integrates to 1. */
double syn_kde_cond_density(const struct syn_kde *k, double x0, const double *c,
			    uint32_t mask);
/* A sample of that conditional: a kernel chosen by its conditioning weight, plus
 * Gaussian noise of its width. u1 uniform in (0, 1) picks, g standard normal. */
double syn_kde_cond_sample(const struct syn_kde *k, const double *c, uint32_t mask,
			   double u1, double g);
/* Mean shift in dimension 0 at the full point x: sum_i w_i p_i0 / sum_i w_i with w_i
 * the kernel of point i at x. x0 moving towards it increases the density. Sets
 * *dens (unnormalized: the largest kernel is exp(-d_min^2 / 2)) if not NULL. */
double syn_kde_shift(const struct syn_kde *k, const double *x, double *dens);
/* Kernels evaluated since creation (to measure the spatial index). */
uint64_t syn_kde_evaluations(const struct syn_kde *k);

/* --- phases ------------------------------------------------------------------------- */

enum syn_phase {
	SYN_LEFT_FLAT,    /* left heel (ankle) on the floor */
	SYN_LEFT_TOE,     /* left heel up, left toe still down, right heel not yet down */
	SYN_RIGHT_FLAT,
	SYN_RIGHT_TOE,
	SYN_AIRBORNE,     /* nothing on the floor */
	SYN_N_PHASES
};
const char *syn_phase_name(enum syn_phase p);   /* "left-flat" ... */

/* One leg's joints (indices into the skeleton). */
struct syn_leg {
	int hip, knee, ankle, toe;
	int knee_hinge;   /* the knee channel the IK may move (the one moving most in the
			   * data: a knee is a hinge), or -1 for all of the knee's rotations */
	double hinge_lo, hinge_hi;   /* its range in the IK (degrees; the data's range
				      * and 5 more each way), none if lo >= hi */
};
/* Finds the legs by joint names: a foot/ankle joint per side (Left*, *_L, L_*), its
 * parent the knee, the knee's parent the hip, its first child the toe. leg[0] left,
 * leg[1] right. Returns 0 or -ENOENT (logged, naming the skeleton's joints). */
int syn_find_legs(const struct mo_motion *m, struct syn_leg leg[2]);

/* --- options, model, footsteps ----------------------------------------------------- */

struct syn_options {
	double contact_height;   /* joint height above its lowest level, in skeleton sizes
				  * (mo_skeleton_size), below which it may touch: 0.025 */
	double contact_speed;    /* and slower than this, skeleton sizes per second: 0.35 */
	int n_bands;             /* bands, 4 (the low rest included) */
	int order;               /* N of the conditionals, 4 */
	int future;              /* future points of the soft constraints, 8 */
	double sigma_frac;       /* kernel width / standard deviation, 0.1 */
	double soft_step_frac;   /* soft step / standard deviation, 1/30 */
	int rounds;              /* hard/soft alternations, 3 */
	int hard_iters;          /* per frame, 20 */
	int soft_iters;          /* sweeps per soft round, 10 */
	double hard_tol;         /* foot-on-step tolerance, file units; 0 = size/400 */
	bool use_index;          /* the k-d trees; false evaluates every kernel */
	bool optimize;           /* false: sampling only (for comparisons) */
};
void syn_options_default(struct syn_options *o);

/* A footstep: the ankle of `foot` (0 left, 1 right) held at pos during frames
 * [start, end) of the synthesized motion (the flat contact). */
struct syn_step {
	int foot;
	double pos[3];
	size_t start, end;
};

struct syn_model;   /* opaque: the analysed data */

/* Analyses a walk. The data is copied (a CMU reference frame 0 left out, angles made
 * continuous). Returns 0 and sets *out, or a negative errno (logged). */
int syn_model_create(const struct mo_motion *data, const struct syn_options *o,
		     struct syn_model **out);
void syn_model_destroy(struct syn_model *m);   /* NULL is fine */
/* The analysed frames and their phases (borrowed). */
const struct mo_motion *syn_model_data(const struct syn_model *m);
const uint8_t *syn_model_phases(const struct syn_model *m, size_t *n);
const struct syn_leg *syn_model_legs(const struct syn_model *m);
/* The data's own footsteps (the flat contacts), in time order. Returns how many there
 * are (may exceed max; at most max written). */
int syn_model_steps(const struct syn_model *m, struct syn_step *steps, int max);
/* Total kernels evaluated by the model's densities so far. */
uint64_t syn_model_evaluations(const struct syn_model *m);

/* Footsteps that continue the data's own stride for n_frames: the data's first left and
 * right steps repeated with its mean stride vector, period and contact length. Returns
 * the count (at most max written), or -EINVAL (logged) if the data has fewer than two
 * steps of each foot. */
int syn_continue_steps(const struct syn_model *m, size_t n_frames, struct syn_step *steps,
		       int max);
#define SYN_MAX_STEP_SECONDS 1e6
/* Parses footsteps as JSON: {"steps": [{"foot": "left"|"right", "pos": [x, y, z],
 * "start": SECONDS, "duration": SECONDS}, ...]} (times to frames at frame_time; every
 * step ends within SYN_MAX_STEP_SECONDS).
 * Returns the count, or -EINVAL with "line N: reason" in err. */
int syn_parse_steps(const char *text, size_t len, double frame_time, struct syn_step *steps,
		    int max, char *err, size_t err_len);

/* --- synthesis ---------------------------------------------------------------------- */

struct syn_report {
	size_t constrained_frames;   /* frames with a foot on a step */
	size_t unmet_frames;         /* of those, left further than hard_tol */
	double max_foot_error;       /* over constrained frames, file units */
	double seconds;              /* wall time of the synthesis */
	uint64_t kernel_evaluations;
};

/* Makes n_frames of new motion on the data's skeleton whose feet keep the steps
 * (n_steps may be 0: no hard constraints). The same model, steps and seed give the
 * same motion. Returns 0 and sets *out (and *rep if not NULL), or a negative errno.
 * Unmet constraints are not an error: they are counted in rep and logged once. */
int syn_synthesize(struct syn_model *m, const struct syn_step *steps, int n_steps,
		   size_t n_frames, uint64_t seed, struct mo_motion **out,
		   struct syn_report *rep);

/* Moves the hip angles and the knee hinge of leg so its ankle reaches target at the
 * frame's values (in place): damped least squares on a numeric Jacobian (h = 0.001
 * rad), steps of at most 0.2 rad. Returns the remaining distance; iters <= 0: 20. */
double syn_leg_ik(const struct mo_motion *skel, const struct syn_leg *leg, double *values,
		  const double target[3], int iters, struct mo_xform *scratch);
