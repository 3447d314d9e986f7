/* SPDX-License-Identifier: MIT */
/* atomic_file: write a result under a temporary name, flush, fsync and rename, so a reader
 * never sees half a file and a failure never truncates an existing result. */
#pragma once
#include <stdio.h>

struct atomic_file {
	FILE *fp;         /* write here between open and commit */
	char *path;       /* final name */
	char *tmp_path;   /* "<dir>/.<name>.tmp.XXXXXX", in the same directory */
};

/* Creates the temporary file beside path. "-" means stdout (commit only flushes).
 * Returns 0 or a negative errno (logged). */
int atomic_file_open(struct atomic_file *af, const char *path);
/* Flushes, fsyncs, renames over path and fsyncs the directory. On any failure the
 * temporary is removed and the old file (if any) is untouched.
 * Returns 0 or a negative errno (logged). Always releases af. */
int atomic_file_commit(struct atomic_file *af);
/* Removes the temporary and releases af. Safe on a zeroed or released af. */
void atomic_file_abort(struct atomic_file *af);
