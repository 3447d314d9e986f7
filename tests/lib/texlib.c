/* SPDX-License-Identifier: MIT */
/* texlib: one set-up of a texturing problem for the texture tests (see texlib.h). */
#include "tests/lib/texlib.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

int test_select_all(const struct mo_motion *m, const char *globs, int **out)
{
	int n = mo_select_channels(m, globs, NULL, 0);

	CHECK(n > 0);
	*out = malloc(n * sizeof(int));
	return mo_select_channels(m, globs, *out, n);
}

void test_tex_case_init(struct test_tex_case *c, const struct mo_motion *sketch,
			const struct mo_motion *data, const char *match, const char *synth,
			const char *tex)
{
	char err[200];

	memset(c, 0, sizeof(*c));
	c->n_match = test_select_all(sketch, match, &c->match);
	if (synth)
		c->n_synth = test_select_all(sketch, synth, &c->synth);
	c->n_tex = test_select_all(sketch, tex, &c->tex);
	c->role = calloc(sketch->n_channels, sizeof(*c->role));
	c->needed = calloc(sketch->n_channels, sizeof(*c->needed));
	c->map = malloc(sketch->n_channels * sizeof(*c->map));
	for (int i = 0; i < c->n_synth; i++)
		c->role[c->synth[i]] = TEX_SYNTHESIZED, c->needed[c->synth[i]] = true;
	for (int i = 0; i < c->n_tex; i++)
		c->role[c->tex[i]] = TEX_TEXTURED, c->needed[c->tex[i]] = true;
	for (int i = 0; i < c->n_match; i++)
		c->needed[c->match[i]] = true;
	if (tex_map_channels(sketch, data, NULL, c->needed, c->map, err, sizeof(err)) != 0) {
		fprintf(stderr, "tex_map_channels: %s\n", err);
		CHECK(!"the sketch's channels map onto the data");
	}
	c->takes[0] = data;
	c->maps[0] = c->map;
	c->pb = (struct tex_problem){ .sketch = sketch, .n_data = 1, .data = c->takes, .map = c->maps,
				      .match = c->match, .n_match = c->n_match, .role = c->role };
}

void test_tex_case_free(struct test_tex_case *c)
{
	free(c->match), free(c->synth), free(c->tex);
	free(c->role), free(c->needed), free(c->map);
	memset(c, 0, sizeof(*c));
}
