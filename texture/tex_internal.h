/* SPDX-License-Identifier: MIT */
/* tex_internal: what tex_engine.c keeps of a run for tex_plot.c; private to texture/. */
#pragma once
#include "texture/texture.h"

struct curves {                /* one motion's analysed channels */
	size_t first;              /* first frame analysed (1 after a reference frame) */
	size_t n;                  /* samples after resampling */
	int n_bands;
	double *match;             /* n_match * n: matching band */
	size_t n_frags;
	size_t *b;                 /* n_frags + 1 breaks */
	double **out;              /* per sketch channel with a role: the bands it gives */
	bool *borrowed;            /* per sketch channel: out[] points into store, not owned */
	double **store;            /* data only: per joint, the columns out[] may reuse */
	double *block;             /* the storage of every joint column (cols, store) */
	double *mean;              /* per sketch channel: mean of out (for scaling) */
	double *ref;               /* per joint of this motion, 9: the rotation rotation
				    * vectors are taken about (joints in TEX_ROT_VECTOR use) */
	int n_joints;
	double **cols;             /* sketch only: per joint, the analysed continuous curves */
	double *match_raw;         /* n_match * n: the matching channels before filtering */
};

struct cand {
	int take, frag;
	double dist, scale;
};

struct tex_result {
	int n;
	struct mo_motion **motions;
	struct tex_path_info *info;
	/* With tex_options.keep_analysis: the analysis, for plots. */
	bool kept;
	struct tex_options o;
	int n_data, n_channels;
	struct curves sk, *data;
	struct cand *cands;    /* [f * K + r] */
	size_t m;              /* sketch fragments */
	int *paths;            /* [i * m + f] ranks */
	bool *vec_joint;
};

void tex_curves_free(struct curves *c, int n_ch);

