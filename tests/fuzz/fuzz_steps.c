/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the footsteps JSON parser of texture/ (mocap synth --steps) on arbitrary
 * bytes; what it accepts must be steps in time order with frame ranges a take can have
 * (a step at 1e300 s once wrapped to a garbage frame number). */
#include <stdint.h>
#include <stdlib.h>

#include "texture/synth.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct syn_step st[8];
	char err[200];
	int n = syn_parse_steps((const char *)data, size, 1.0 / 120, st, 8, err, sizeof(err));

	if (n < 0)
		return 0;
	for (int i = 0; i < n && i < 8; i++)
		if ((st[i].foot != 0 && st[i].foot != 1) || st[i].end <= st[i].start ||
		    st[i].end > (size_t)(SYN_MAX_STEP_SECONDS * 120) + 2 ||
		    (i && st[i].start < st[i - 1].start))
			abort();
	return 0;
}
