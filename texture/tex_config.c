/* SPDX-License-Identifier: MIT */
/* tex_config: the lines of a texture config file (mocap texture --config) from a buffer. */
#include "texture/texture.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"

int tex_config_parse(const uint8_t *data, size_t len, struct tex_config **out,
		     struct mo_error *err)
{
	struct tex_config *cfg = xcalloc(1, sizeof(*cfg));
	char *text = xmalloc(len + 1), *p = text, *text_end = text + len;
	int lineno = 0, cap = 0;

	*out = NULL;
	err->line = 0;
	err->msg[0] = 0;
	memcpy(text, data, len);
	text[len] = 0;
	cfg->text = text;
	while (p < text_end) {
		char *eol = memchr(p, '\n', (size_t)(text_end - p));
		char *line = p, *name, *val, *end, *hash;

		/* Every line counts, blank ones too, so an error names the line an editor
		 * shows (strtok once skipped blank lines and the count drifted). */
		lineno++;
		if (eol)
			*eol = 0;
		p = eol ? eol + 1 : text_end;
		/* A NUL once ended the text early and dropped the rest of the file unseen. */
		if (strlen(line) != (size_t)((eol ? eol : text_end) - line)) {
			err->line = lineno;
			snprintf(err->msg, sizeof(err->msg), "a NUL byte (not a text file?)");
			tex_config_destroy(cfg);
			return -EINVAL;
		}
		if ((hash = strchr(line, '#')))
			*hash = 0;
		name = line + strspn(line, " \t\r");
		if (!*name)
			continue;
		end = name + strcspn(name, " \t\r=");
		/* "= value" once went on as an option with an empty name ("unknown option --"). */
		if (end == name) {
			err->line = lineno;
			snprintf(err->msg, sizeof(err->msg), "expected 'name value' or 'name = value'");
			tex_config_destroy(cfg);
			return -EINVAL;
		}
		val = end + strspn(end, " \t\r=");
		*end = 0;
		for (char *t = val + strlen(val); t > val && strchr(" \t\r", t[-1]);)
			*--t = 0;
		if (cfg->n == cap) {
			cap = cap ? 2 * cap : 16;
			cfg->setting = xreallocarray(cfg->setting, (size_t)cap, sizeof(*cfg->setting));
		}
		cfg->setting[cfg->n++] = (struct tex_config_setting){
			.name = name, .value = *val ? val : NULL, .line = lineno,
		};
	}
	*out = cfg;
	return 0;
}

void tex_config_destroy(struct tex_config *cfg)
{
	if (!cfg)
		return;
	free(cfg->setting);
	free(cfg->text);
	free(cfg);
}
