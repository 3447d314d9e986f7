/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the texture config file parser of texture/ (mocap texture --config) on
 * arbitrary bytes, with every setting it returns checked against its contract. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "texture/texture.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct tex_config *cfg = NULL;
	struct mo_error err;
	int lines = 1;

	for (size_t i = 0; i < size; i++)
		lines += data[i] == '\n';
	if (tex_config_parse(data, size, &cfg, &err) != 0) {
		if (err.line < 1 || err.line > lines || !err.msg[0])
			abort();
		return 0;
	}
	for (int i = 0; i < cfg->n; i++) {
		const struct tex_config_setting *s = &cfg->setting[i];
		size_t vl = s->value ? strlen(s->value) : 0;

		if (!s->name[0] || strpbrk(s->name, " \t\r=#\n") || s->line < 1 || s->line > lines ||
		    (i && s->line <= cfg->setting[i - 1].line))
			abort();
		if (s->value && (!vl || strpbrk(s->value, "#\n") || strchr(" \t\r=", s->value[0]) ||
				 strchr(" \t\r", s->value[vl - 1])))
			abort();
	}
	tex_config_destroy(cfg);
	return 0;
}
