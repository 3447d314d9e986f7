/* SPDX-License-Identifier: MIT */
/* testlib: paths to shared data and scratch directories for test programs. */
#include "tests/check.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

const char *test_data_path(const char *rel)
{
	static char path[PATH_MAX];
	const char *root = getenv("MOCAP_DATA");

	snprintf(path, sizeof(path), "%s/%s", root ? root : "../shared/data", rel);
	if (access(path, R_OK) != 0)
		SKIP("shared data file %s is not here", path);
	return path;
}

const char *test_tmpdir(void)
{
	static char path[PATH_MAX];
	const char *tmp = getenv("TMPDIR");

	if (path[0])
		return path;
	snprintf(path, sizeof(path), "%s/mocap-test-XXXXXX", tmp ? tmp : "/tmp");
	if (!mkdtemp(path)) {
		perror("mkdtemp");
		exit(1);
	}
	return path;
}
