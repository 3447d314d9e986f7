/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the ground-truth JSON reader of render/ on arbitrary bytes. */
#include <stdint.h>
#include <stdlib.h>

#include "render/render.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct rnd_truth *t = NULL;
	char err[256];

	if (rnd_truth_parse(data, size, &t, err, sizeof(err)) == 0)
		rnd_truth_destroy(t);
	return 0;
}
