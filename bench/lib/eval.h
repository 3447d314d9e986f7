/* SPDX-License-Identifier: MIT */
/* eval: what the texture and synthesis benchmarks share: loading and cutting takes,
 * channel selection, band-by-band scores against a hidden truth, a regression baseline. */
#pragma once
#include <stdbool.h>
#include <stddef.h>

#include "motion/motion.h"
#include "texture/texture.h"

#define NB 8   /* pyramid bands the scores use */

struct eval_case {
	const char *name, *data, *truth;   /* truth NULL: the data's second half */
	const char *match, *legs, *upper;
	int match_band;
};

/* The cases texture_eval and synth_eval's PCA part are scored on. */
extern const struct eval_case ev_cases[];
extern const size_t ev_n_cases;

struct scores {
	double coord[NB + 1];  /* mean correlation per band */
	double coord_all, realism, glitch_med, glitch_max, rms;
	int n;
};

struct mo_motion *ev_load(const char *dir, const char *file);
struct mo_motion *ev_cut(const struct mo_motion *m, size_t a, size_t b, size_t step);
int *ev_sel(const struct mo_motion *m, const char *globs, int *n);
double *ev_col(const struct mo_motion *m, int ch);
double ev_corr(const double *a, const double *b, size_t n);
double ev_energy(const double *x, size_t n);
double ev_max_d2(const double *x, size_t n);
void ev_keyframe(double *x, size_t n, size_t every);
void ev_to_vectors(struct mo_motion *m, const struct mo_motion *ref_motion);
int ev_cmp_double(const void *a, const void *b);
void ev_score(const struct mo_motion *res_e, const struct mo_motion *truth_e,
		  const struct mo_motion *data_e, const int *ch, int n_ch, struct scores *s);
void ev_print_scores(const char *method, const struct scores *s, int nb);
void ev_regress(const double *const *x, int m, const double *y, size_t n, double *w);

/* One evaluation case made ready: the data and the hidden truth at ~30 fps (a CMU
 * reference frame skipped), the channel selections on the truth, and the animator's
 * sketch (root and legs keyed every 10 frames and spline-interpolated, the rest held). */
struct ev_setup {
	struct mo_motion *dfile, *tfile, *data, *truth, *sketch;
	int n_match, n_legs, n_up, n_root;
	int *match, *legs, *up, *root;
	bool *keyed;
};
void ev_setup_make(const char *dir, const struct eval_case *c, struct ev_setup *s);
void ev_setup_free(struct ev_setup *s);
/* The linear-regression baseline: each of the up channels of base, as least squares on
 * the matching angles fitted on the data and applied to the sketch's. */
void ev_regression_fill(const struct ev_setup *s, struct mo_motion *base);
/* The roles the two benchmarks give a case's channels: the upper body synthesized, the legs
 * textured, the rest untouched (the truth's channel count; free() it). */
enum tex_role *ev_roles(const struct ev_setup *s);
/* The report of a case: its heading (data, truth, frame rate, channel counts, match band)
 * and the column heads of the score table (bands 2 to min(6, nb)). */
void ev_print_case(const struct eval_case *c, const struct ev_setup *s, int nb);
/* The table's last rows: the linear-regression baseline (written into base, a copy of the
 * sketch) and the truth scored against itself (1.0 on coordination and realism; its
 * glitch ratio says how the truth's roughest step compares with the data's). */
void ev_print_regression(const struct ev_setup *s, struct mo_motion *base, int nb);
void ev_print_truth(const struct ev_setup *s, int nb);
