/* SPDX-License-Identifier: MIT */
/* log: one-line messages to stderr with a syslog priority prefix journald understands. */
#pragma once
#include <stdarg.h>

enum log_level { LOG_LEVEL_ERROR = 3, LOG_LEVEL_WARN = 4, LOG_LEVEL_INFO = 6, LOG_LEVEL_DEBUG = 7 };

/* Messages above this level are dropped. Default: info, or MOCAP_LOG=debug|info|warn|error.
 * Thread: any (the sink is the one global, written once at start-up). */
void log_set_level(enum log_level level);
enum log_level log_get_level(void);

/* Writes "<P>tag: message\n" to stderr in one write(2). Thread: any. */
void log_write(enum log_level level, const char *tag, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));
void log_vwrite(enum log_level level, const char *tag, const char *fmt, va_list ap);

#ifndef LOG_TAG
#define LOG_TAG "mocap"
#endif
#define log_error(...) log_write(LOG_LEVEL_ERROR, LOG_TAG, __VA_ARGS__)
#define log_warn(...)  log_write(LOG_LEVEL_WARN, LOG_TAG, __VA_ARGS__)
#define log_info(...)  log_write(LOG_LEVEL_INFO, LOG_TAG, __VA_ARGS__)
#define log_debug(...) log_write(LOG_LEVEL_DEBUG, LOG_TAG, __VA_ARGS__)

/* Logs only when err differs from *last (a failure that repeats is logged once). */
#define log_on_change(last, err, ...)                \
	do {                                         \
		if (*(last) != (err)) {              \
			*(last) = (err);             \
			if ((err) != 0)              \
				log_warn(__VA_ARGS__); \
		}                                    \
	} while (0)
