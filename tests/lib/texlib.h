/* SPDX-License-Identifier: MIT */
/* texlib: the texturing problem the texture tests pose on real takes, set up in one place:
 * channel selections by glob, their roles, and the sketch-to-data channel map. */
#pragma once
#include <stdbool.h>

#include "texture/texture.h"

struct test_tex_case {
	int *match, *synth, *tex;      /* channel indices of the sketch */
	int n_match, n_synth, n_tex;
	enum tex_role *role;           /* per sketch channel */
	bool *needed;
	int *map;                      /* sketch channel -> data channel */
	const struct mo_motion *takes[1];
	const int *maps[1];
	struct tex_problem pb;         /* ready for tex_run */
};

/* The channels of m that globs selects (at least one, else the test fails), malloc'ed. */
int test_select_all(const struct mo_motion *m, const char *globs, int **out);
/* Matching, synthesized and textured channels of sketch by glob (synth may be NULL: none);
 * a channel both synthesized and textured is textured. data is the one take. Fails the
 * test if the channels do not map onto data. */
void test_tex_case_init(struct test_tex_case *c, const struct mo_motion *sketch,
			const struct mo_motion *data, const char *match, const char *synth,
			const char *tex);
void test_tex_case_free(struct test_tex_case *c);
