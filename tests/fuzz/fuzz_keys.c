/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the sketch keys file parser of motion/ (mocap sketch KEYS) on arbitrary
 * bytes, with what it accepts checked against its contract. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "motion/motion.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct mo_keys *k = NULL;
	struct mo_error err;

	if (mo_keys_parse(data, size, "dir/fuzz.keys", &k, &err) != 0) {
		if (err.line < 1 || !err.msg[0])
			abort(); /* an error must name its line and say why */
		return 0;
	}
	if (k->fps < 0 || k->duration < 0 || (k->skeleton && !k->skeleton[0]))
		abort();
	for (int i = 0; i < k->n_curves; i++) {
		const struct mo_key_curve *c = &k->curve[i];

		if (c->n < 1 || c->n > 1024 || !strchr(c->channel, '.'))
			abort();
		for (int j = 0; j < c->n; j++)
			if (!isfinite(c->t[j]) || !isfinite(c->v[j]) || c->t[j] < 0 ||
			    (j && !(c->t[j] > c->t[j - 1])))
				abort();
	}
	mo_keys_destroy(k);
	return 0;
}
