/* SPDX-License-Identifier: MIT */
/* texture: fragment-based texturing and synthesis of motion (thesis chapter 5).
 *
 * A recorded take (the data) enhances an animator's keyframed sketch. Every sketch
 * channel has a role: matching channels drive the search, synthesized channels are
 * built from all of the data's bands 2..B, textured channels keep the sketch's low
 * bands and take their upper bands from the data, the rest stay untouched. The steps
 * of section 5.3 are public so they can be tested and plotted one by one:
 *   angles (unwrap)  ->  bands (Laplacian pyramid)  ->  fragments + matching  ->
 *   paths  ->  joining  ->  assembly into P result motions.
 * Values are doubles; angles are BVH degrees. Nothing here keeps its arguments. */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "motion/motion.h"

#define TEX_MAX_BANDS 8

/* --- angles ------------------------------------------------------------------------ */

/* True if channel ch of m is a rotation channel. */
bool tex_channel_is_rotation(const struct mo_motion *m, int ch);
/* Makes an angle curve continuous: every step between neighbours is brought into
 * [-180, 180) by adding a multiple of 360 to the rest of the curve. x[i * stride]. */
void tex_unwrap(double *x, size_t n, size_t stride);
/* Brings every value into [-180, 180). */
void tex_wrap180(double *x, size_t n, size_t stride);
/* True if every value of the channel in the file lies within [-180, 180] (the wrapped
 * convention of Bandai and most CMU files); false for curves that run unwrapped (the
 * Character Creator rig). Results are written back in the same convention. */
bool tex_channel_is_wrapped(const struct mo_motion *m, int ch);
/* Makes every joint's rotation curves continuous from frame `first` on: unwrapped, and
 * where a file flips a joint's Euler triple to its equivalent solution (steps over 90
 * degrees), re-picked frame by frame as the solution nearest the previous frame. Every
 * curve starts on the same representative of its first rotation (middle angle within
 * +-90, angles within [-180, 180)), whatever branch or turn the file started on, so two
 * takes can be compared channel by channel. The rotations are unchanged. */
void tex_make_continuous(struct mo_motion *m, size_t first);
/* The same for one joint, without touching m: out[i * n + f] = channel i of the joint
 * at frame first + f (n = frames - first; positions copied as they are). */
void tex_continuous_joint(const struct mo_motion *m, int joint, size_t first, double *out);
/* The same on a joint's curves already gathered as cols[i * n + f]. */
void tex_continuous_columns(const struct mo_joint *jt, double *cols, size_t n);
/* Euler angles (radians) about axes[0..2] (0 = X), applied in that order, of unit
 * quaternion q (w, x, y, z): of the two solutions and their whole-turn shifts, the one
 * nearest `near`. Cheaper than a general decomposition; at gimbal lock it defers to
 * mo_mat_to_euler. */
void tex_quat_to_euler(const int axes[3], const double q[4], const double near[3],
		       double out[3]);
/* True if frame 0 is a reference pose rather than motion: all its rotation values are
 * whole numbers and it jumps into frame 1 by far more than frames move otherwise (the
 * T-pose of the CMU MotionBuilder files). Such a frame is left out of the analysis. */
bool tex_has_reference_frame(const struct mo_motion *m);

/* --- frequency bands (5.3.1) ------------------------------------------------------ */

/* How many bands a signal of n samples supports, at most max_bands (<= TEX_MAX_BANDS):
 * level k smooths with a 5-tap kernel spread by 2^k, so it needs 4 * 2^k < 2n. >= 1. */
int tex_band_count(size_t n, int max_bands);
/* One smoothing level of the pyramid without subsampling (Bruderlin & Williams):
 * out = in convolved with [1 4 6 4 1]/16 at spacing 2^level, ends mirrored. out must
 * not alias in. */
void tex_smooth(const double *in, size_t n, int level, double *out);
/* Laplacian pyramid: bands[b * n + i] for b = 0..n_bands-1 (band 1 of the thesis, the
 * highest frequency, is b = 0; the last holds the low-pass rest and the offset). The
 * bands sum back to x. Needs scratch of 2 * n doubles. */
void tex_pyramid(const double *x, size_t n, int n_bands, double *bands, double *scratch);
/* Sum of bands lo..hi (1-based, inclusive, hi may be n_bands for "to the end") of x's
 * pyramid, computed from two low-pass levels only. scratch: 2 * n doubles. */
void tex_band_range(const double *x, size_t n, int n_bands, int lo, int hi, double *out,
		    double *scratch);

/* --- fragments and matching (5.3.2) ---------------------------------------------- */

/* Breaks a curve at the sign changes of its first derivative (a step of exactly zero
 * continues the previous sign). Writes boundaries b[0] = 0 < b[1] < ... < b[m] = n-1
 * (fragment j spans b[j]..b[j+1] inclusive, so neighbours share one sample) and
 * returns m, the number of fragments (0 if n < 2). b needs room for n entries. */
size_t tex_fragment_breaks(const double *x, size_t n, size_t *b);
/* Linear resampling of n_in samples onto n_out samples with the same end points. */
void tex_resample(const double *in, size_t n_in, double *out, size_t n_out);

/* --- path finding (5.3.3) -------------------------------------------------------- */

enum tex_path_cost {
	TEX_COST_CONSECUTIVE,  /* 0 if the data fragments were consecutive, else 1 (thesis) */
	TEX_COST_DISTANCE,     /* distance between the fragments' ends (the alternative) */
};

struct tex_path_problem {
	int n_frags;           /* sketch fragments */
	int k;                 /* candidates per fragment, best first */
	const int *take;       /* [f * k + r]: which data take candidate r of fragment f is */
	const int *frag;       /*   and which fragment of that take; -1 take = no candidate */
	enum tex_path_cost cost;
	/* For TEX_COST_DISTANCE: end_gap[(f * k + a) * k + b] is the distance from the end
	 * of candidate a of fragment f to the start of candidate b of fragment f+1. */
	const double *end_gap;
};

/* Finds the p best paths (paths[i * n_frags + f] = the rank chosen at fragment f).
 * TEX_COST_CONSECUTIVE: most consecutive joins first, ties by the sum of match ranks,
 * and every path differs from the others in the runs of consecutive fragments it uses
 * (a fragment outside a run takes its best match). TEX_COST_DISTANCE: least total end
 * distance. Returns how many paths were found (<= p) or -ENOMEM. */
int tex_find_paths(const struct tex_path_problem *pp, int p, int *paths);

/* --- joining (5.3.4) ---------------------------------------------------------------- */

/* Joins fragments into one curve of n = b[m] + 1 samples. frags holds the fragments
 * back to back, fragment j with b[j+1] - b[j] + 1 samples; consecutive[j] says whether
 * fragments j and j+1 were consecutive in the data (they then meet already and get no
 * blend). Each fragment is skewed to new end points (the means across each join), then
 * every other join is smoothed with a quadratic fitted from blend samples away to 2
 * samples from the join, mixed in with weight f(t) = cos^2(pi t / (2 blend)), 1 at the
 * join and 0 blend samples away: s = f q + (1 - f) m (eq 5.1-5.2). */
void tex_join(const double *frags, const size_t *b, size_t m, const bool *consecutive,
	      int blend, double *out);

/* --- feet planting (5.4.1) --------------------------------------------------------- */

struct tex_plant_options {
	double height_tol;     /* contact: the foot joint within this many leg lengths (thigh
				* + shin) above its lowest point in the take, default 0.05 */
	double speed_tol;      /* and moving horizontally slower than this many leg lengths
				* per second, default 0.3 */
	int min_frames;        /* shorter contacts are dropped, default 3 */
	int blend;             /* frames the correction fades in and out over, default 5 */
};
void tex_plant_options_default(struct tex_plant_options *o);

struct tex_plant_stats {
	size_t contact_frames; /* over all planted feet */
	/* Largest distance of a foot from its contact's mean position over the contact
	 * frames (file units): in the sketch, in the result before and after planting. */
	double drift_sketch, drift_before, drift_after;
};

/* Foot joints to plant: globs NULL, "" or "auto" picks joints named *foot* or *ankle*
 * (any case, not *toe* or *end*); otherwise comma-separated fnmatch globs on joint names.
 * Every foot's parent (knee) and grandparent (hip) must have three rotation channels.
 * Returns how many (writes up to max), or -EINVAL with the joint named in err. */
int tex_find_feet(const struct mo_motion *m, const char *globs, int *feet, int max,
		  char *err, size_t err_len);
/* Frames of m (from `first`, the rest false) where joint `foot` is on the floor: low
 * (height_tol) and still (speed_tol), gaps of up to 2 frames closed, runs shorter than
 * min_frames dropped; Y is up. contact has m->n_frames entries. Returns the count. */
size_t tex_foot_contacts(const struct mo_motion *m, size_t first, int foot,
			 const struct tex_plant_options *o, bool *contact);
/* Plants res's feet (res on the sketch's skeleton, frame for frame) where the sketch has
 * them in contact: on every contact frame the foot is put on the contact's mean sketch
 * position by an analytic two-bone IK on its knee and hip, the target faded in and out
 * over `blend` frames around the contact. Only the hip and knee rotation channels of the
 * planted legs change, only on those frames, and stay in the sketch file's convention.
 * Returns 0 or -EINVAL (logged). */
int tex_plant_feet(const struct mo_motion *sketch, struct mo_motion *res, const int *feet,
		   int n_feet, const struct tex_plant_options *o, struct tex_plant_stats *st);

/* --- the engine ----------------------------------------------------------------------- */

#define TEX_MATCH_BAND_AUTO 0

enum tex_rotations {
	TEX_ROT_VECTOR,        /* joints whose 3 rotations share a role are analysed as the
				* rotation vector about their mean rotation (default) */
	TEX_ROT_EULER,         /* every channel on its own, as continuous Euler angles */
};

struct tex_options {
	int n_bands;           /* pyramid depth, default 8 (fewer if the signals are short) */
	int match_band;        /* band of the matching channels, default 4, or
				* TEX_MATCH_BAND_AUTO: the band 2..B-1 where the sketch's first
				* matching channel has the most energy (its dominant rhythm) */
	int matches;           /* K, default 10 */
	int paths;             /* P, default 1 */
	bool scale;            /* scale data fragments by the s minimizing |M s - A| */
	int blend;             /* N of the joining, default 10 */
	int texture_lo, texture_hi;   /* bands replaced on textured channels, default 2-3 */
	double max_stretch;    /* reject data fragments more than this times as long, 4 */
	double deriv_weight;   /* weight of the derivative term of the distance, 1 */
	bool demean;           /* remove each fragment's mean before comparing, off */
	enum tex_path_cost cost;
	enum tex_rotations rotations;
	bool keep_analysis;    /* keep what tex_plot() draws in the result, off */
	/* Feet planting (tex_plant_feet on every result): NULL off, "auto" (or "") the
	 * feet found by name, else joint globs (tex_find_feet). */
	const char *plant_feet;
	struct tex_plant_options plant;
};
void tex_options_default(struct tex_options *o);

enum tex_role { TEX_UNTOUCHED, TEX_SYNTHESIZED, TEX_TEXTURED };

/* What to do. Channels are sketch channel indices; map[t][c] is the channel of data
 * take t that pairs with sketch channel c (or -1 where none is needed). */
struct tex_problem {
	const struct mo_motion *sketch;
	int n_data;
	const struct mo_motion *const *data;
	const int *const *map;
	const int *match;      /* matching channels; the first one places the breaks */
	int n_match;
	const enum tex_role *role;   /* per sketch channel */
};

struct tex_result;     /* opaque: the P result motions and what went into them */

/* Runs the whole method. Returns 0 and sets *out, or -EINVAL (logged: the problem names
 * the channel or take) when the inputs cannot be used. */
int tex_run(const struct tex_problem *pb, const struct tex_options *o,
	    struct tex_result **out);
void tex_result_destroy(struct tex_result *r);   /* NULL is fine */
int tex_result_count(const struct tex_result *r);
/* Result i (0 = best), a motion on the sketch's skeleton; borrowed from r. */
const struct mo_motion *tex_result_motion(const struct tex_result *r, int i);

struct tex_path_info {
	int n_frags;           /* sketch fragments */
	int consecutive_joins; /* joins between fragments consecutive in the data */
	double consecutive_frac;  /* fraction of sketch frames inside consecutive runs */
	int planted_feet;      /* with tex_options.plant_feet: how many feet, and */
	struct tex_plant_stats plant;   /* what planting them did */
};
void tex_result_info(const struct tex_result *r, int i, struct tex_path_info *info);

/* Draws the figures of chapter 5 for result r (run with keep_analysis) as NAME.svg and
 * NAME.png (cairo, the SVG's size in pixels) in dir (which must exist): bands of the
 * first matching channel (fig 5.5), its match band cut into fragments (5.6), a sketch fragment against its K matches (5.8), the
 * matches and best path of the first synthesized channel (5.9), joining before and
 * after (5.12-5.13), texturing before and after on the first textured channel (5.10).
 * Each file is written whole or not at all. Returns 0 or a negative errno (logged). */
int tex_plot(const struct tex_result *r, const struct tex_problem *pb, const char *dir);

/* --- config file ------------------------------------------------------------------- */

/* A config file of mocap texture: one "name value" or "name = value" setting per line,
 * '#' starts a comment, blank lines are skipped (but counted). What a name means is the
 * caller's (the same names as the command line's options). */
struct tex_config_setting {
	const char *name;  /* non-empty, without blanks, '=' or '#' */
	const char *value; /* trimmed, or NULL if the line has none */
	int line;          /* 1-based line of the file */
};
struct tex_config {
	int n;
	struct tex_config_setting *setting; /* n, in file order */
	char *text;                         /* the strings above point into it */
};
/* Parses a config file held in data[0..len) (need not be NUL-terminated). Returns 0 and
 * sets *out, or -EINVAL and fills *err (never logs). */
int tex_config_parse(const uint8_t *data, size_t len, struct tex_config **out,
		     struct mo_error *err);
void tex_config_destroy(struct tex_config *cfg); /* NULL is fine */

/* --- channel pairing ------------------------------------------------------------------ */

/* Fills map[c] for every sketch channel c whose role needs data (role != UNTOUCHED or
 * a matching channel): by default the data channel with the same joint name and type;
 * a map text ("SKETCH_JOINT DATA_JOINT" or "SKETCH_JOINT.CHANNEL DATA_JOINT.CHANNEL"
 * per line, '#' comments) renames. Other entries become -1. Returns 0, or -EINVAL with
 * a message naming the channel (or the map's line) in err. */
int tex_map_channels(const struct mo_motion *sketch, const struct mo_motion *data,
		     const char *map_text, const bool *needed, int *map, char *err,
		     size_t err_len);
