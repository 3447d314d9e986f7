/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the shape file parser of render/ (--shape) on arbitrary bytes, and every
 * rule it accepts matched against CMU-like bone names (the globs go to fnmatch). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "common/log.h"
#include "render/render.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static const char *const bones[][2] = {
		{ "Hips", "LeftUpLeg" }, { "LeftUpLeg", "LeftLeg" }, { "Head", "cap" },
		{ "Spine1", "Neck" }, { "RightHand", "RThumb" },
	};
	struct rnd_shape *shape = NULL;

	/* Errors are expected: below LOG_LEVEL_ERROR nothing is written, so the run stays fast. */
	log_set_level((enum log_level)0);
	if (rnd_shape_parse(data, size, "fuzz.shape", &shape) != 0)
		return 0;
	for (int i = 0; i < shape->n_rules; i++) {
		const struct rnd_shape_rule *r = &shape->rule[i];

		/* What the parser promises: a non-empty glob without blanks, a radius >= 0. */
		if (!r->glob[0] || strpbrk(r->glob, " \t\r\n#") || !isfinite(r->radius) ||
		    r->radius < 0 || r->line < 1 || (i && r->line <= shape->rule[i - 1].line))
			abort();
	}
	for (size_t b = 0; b < sizeof(bones) / sizeof(bones[0]); b++)
		rnd_shape_match(shape, bones[b][0], bones[b][1]);
	rnd_shape_destroy(shape);
	return 0;
}
