/* SPDX-License-Identifier: MIT */
/* atomic_file: a result appears whole or not at all, and a failure keeps the old one. */
#include "common/atomic_file.h"

#include <dirent.h>
#include <string.h>

#include "common/file.h"
#include "tests/check.h"

static int count_entries(const char *dir)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	int n = 0;

	CHECK(d);
	while ((e = readdir(d)))
		if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
			n++;
	closedir(d);
	return n;
}

int main(void)
{
	const char *dir = test_tmpdir();
	char path[4096];
	struct atomic_file af;
	uint8_t *data;
	size_t len;

	snprintf(path, sizeof(path), "%s/result.txt", dir);
	CHECK(atomic_file_open(&af, path) == 0);
	fputs("first\n", af.fp);
	CHECK(count_entries(dir) == 1);         /* only the temporary exists yet */
	CHECK(atomic_file_commit(&af) == 0);
	CHECK(file_read_all(path, &data, &len) == 0);
	CHECK(len == 6 && !memcmp(data, "first\n", 6));
	free(data);

	/* An aborted rewrite leaves the old result and no temporary behind. */
	CHECK(atomic_file_open(&af, path) == 0);
	fputs("half a fi", af.fp);
	atomic_file_abort(&af);
	CHECK(count_entries(dir) == 1);
	CHECK(file_read_all(path, &data, &len) == 0);
	CHECK(len == 6 && !memcmp(data, "first\n", 6));
	free(data);

	/* A directory that does not exist is an error, not a crash. */
	snprintf(path, sizeof(path), "%s/no/such/dir/x", dir);
	CHECK(atomic_file_open(&af, path) < 0);
	CHECK(file_read_all(path, &data, &len) < 0);
	return 0;
}
