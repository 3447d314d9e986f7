/* SPDX-License-Identifier: MIT */
/* log: the one global of the project, the level of the stderr sink. */
#include "common/log.h"

#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static atomic_int current_level = -1;

static enum log_level level_from_env(void)
{
	const char *s = getenv("MOCAP_LOG");

	if (!s)
		return LOG_LEVEL_INFO;
	if (!strcmp(s, "debug"))
		return LOG_LEVEL_DEBUG;
	if (!strcmp(s, "warn"))
		return LOG_LEVEL_WARN;
	if (!strcmp(s, "error"))
		return LOG_LEVEL_ERROR;
	return LOG_LEVEL_INFO;
}

void log_set_level(enum log_level level)
{
	atomic_store(&current_level, (int)level);
}

enum log_level log_get_level(void)
{
	int level = atomic_load(&current_level);

	if (level < 0) {
		level = (int)level_from_env();
		atomic_store(&current_level, level);
	}
	return (enum log_level)level;
}

void log_vwrite(enum log_level level, const char *tag, const char *fmt, va_list ap)
{
	char line[1024];
	int n;
	int m;

	if (level > log_get_level())
		return;
	/* The priority prefix is for journald; a person at a terminal reads without it. */
	if (isatty(STDERR_FILENO))
		n = snprintf(line, sizeof(line), "%s: ", tag);
	else
		n = snprintf(line, sizeof(line), "<%d>%s: ", (int)level, tag);
	if (n < 0)
		return;
	if ((size_t)n >= sizeof(line) - 2)
		n = (int)sizeof(line) - 2;
	m = vsnprintf(line + n, sizeof(line) - (size_t)n - 1, fmt, ap);
	if (m < 0)
		m = 0;
	n += m;
	if ((size_t)n > sizeof(line) - 2)
		n = (int)sizeof(line) - 2;
	line[n++] = '\n';
	/* One write so lines from several threads never interleave. */
	if (write(STDERR_FILENO, line, (size_t)n) < 0)
		return;
}

void log_write(enum log_level level, const char *tag, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	log_vwrite(level, tag, fmt, ap);
	va_end(ap);
}
