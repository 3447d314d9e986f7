/* SPDX-License-Identifier: MIT */
/* cli: what the mocap subcommands share: the dispatch signature and option helpers. */
#pragma once
#include <stdbool.h>

/* A subcommand gets argv with argv[0] its own name. Returns the process exit status:
 * 0 success, 1 failure (already reported in one line), 2 bad usage. */
typedef int cmd_fn(int argc, char **argv);

#define COMMAND(name, fn, summary) cmd_fn fn;
#include "cli/commands.def"
#undef COMMAND

/* True if argv holds -h or --help before any "--". */
bool cli_wants_help(int argc, char **argv);
/* Parses a whole decimal number or fails with a one-line message naming the option. */
int cli_parse_double(const char *opt, const char *s, double *out);
int cli_parse_long(const char *opt, const char *s, long min, long max, long *out);
/* Parses "WxH" (or "WXH") with min <= W, H <= max. Returns 0 or -EINVAL (not reported). */
int cli_parse_size(const char *s, unsigned min, unsigned max, unsigned *w, unsigned *h);
/* Prints "mocap <cmd>: <message>" to stderr and returns 2 (usage error). */
int cli_usage_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
