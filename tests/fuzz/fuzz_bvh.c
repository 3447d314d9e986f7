/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the BVH reader on arbitrary bytes, and the writer on what it accepts
 * (the written form must parse again). */
#include <stdint.h>
#include <stdlib.h>

#include "motion/motion.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct mo_motion *m = NULL, *back = NULL;
	struct mo_error err;
	size_t len;
	char *text;

	if (mo_bvh_parse(data, size, NULL, &m, &err) != 0)
		return 0;
	text = mo_bvh_format(m, &len);
	if (text && mo_bvh_parse((const uint8_t *)text, len, NULL, &back, &err) != 0)
		abort(); /* the writer produced something the reader refuses */
	free(text);
	mo_motion_destroy(back);
	mo_motion_destroy(m);
	return 0;
}
