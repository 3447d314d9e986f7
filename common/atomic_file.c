/* SPDX-License-Identifier: MIT */
/* atomic_file: temp file + fsync + rename + fsync(dir). */
#define _GNU_SOURCE
#define LOG_TAG "file"
#include "common/atomic_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/log.h"
#include "common/xalloc.h"

static char *dir_of(const char *path)
{
	const char *slash = strrchr(path, '/');

	if (!slash)
		return xstrdup(".");
	if (slash == path)
		return xstrdup("/");
	return xstrndup(path, (size_t)(slash - path));
}

int atomic_file_open(struct atomic_file *af, const char *path)
{
	char *dir;
	const char *base;
	size_t len;
	int fd;
	int err;

	memset(af, 0, sizeof(*af));
	if (!strcmp(path, "-")) {
		af->fp = stdout;
		af->path = xstrdup(path);
		return 0;
	}
	dir = dir_of(path);
	base = strrchr(path, '/') ? strrchr(path, '/') + 1 : path;
	len = strlen(dir) + strlen(base) + 16;
	af->tmp_path = xmalloc(len);
	snprintf(af->tmp_path, len, "%s/.%s.tmp.XXXXXX", dir, base);
	free(dir);
	fd = mkostemp(af->tmp_path, O_CLOEXEC);
	if (fd < 0) {
		err = -errno;
		log_error("%s: cannot create a temporary file: %s", path, strerror(-err));
		free(af->tmp_path);
		af->tmp_path = NULL;
		return err;
	}
	/* mkostemp makes the file 0600; results are meant to be shared like any file. */
	{
		mode_t mask = umask(0);

		umask(mask);
		if (fchmod(fd, 0666 & ~mask) < 0)
			log_debug("%s: fchmod: %s", af->tmp_path, strerror(errno));
	}
	af->fp = fdopen(fd, "w");
	if (!af->fp) {
		err = -errno;
		close(fd);
		unlink(af->tmp_path);
		free(af->tmp_path);
		af->tmp_path = NULL;
		return err;
	}
	af->path = xstrdup(path);
	return 0;
}

static void release(struct atomic_file *af)
{
	free(af->path);
	free(af->tmp_path);
	memset(af, 0, sizeof(*af));
}

int atomic_file_commit(struct atomic_file *af)
{
	char *dir;
	int dfd;
	int err = 0;

	if (!af->fp)
		return -EBADF;
	if (af->fp == stdout) {
		if (fflush(stdout) != 0 || ferror(stdout)) {
			err = -(errno ? errno : EIO);
			log_error("stdout: write failed: %s", strerror(-err));
		}
		release(af);
		return err;
	}
	if (fflush(af->fp) != 0 || ferror(af->fp)) {
		err = -(errno ? errno : EIO);
		log_error("%s: write failed: %s", af->path, strerror(-err));
	} else if (fsync(fileno(af->fp)) < 0) {
		err = -errno;
		log_error("%s: fsync: %s", af->path, strerror(-err));
	}
	if (fclose(af->fp) != 0 && !err) {
		err = -(errno ? errno : EIO);
		log_error("%s: close: %s", af->path, strerror(-err));
	}
	af->fp = NULL;
	if (!err && rename(af->tmp_path, af->path) < 0) {
		err = -errno;
		log_error("%s: rename: %s", af->path, strerror(-err));
	}
	if (err) {
		unlink(af->tmp_path);
		release(af);
		return err;
	}
	dir = dir_of(af->path);
	dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
	if (dfd >= 0) {
		fsync(dfd);
		close(dfd);
	}
	free(dir);
	release(af);
	return 0;
}

void atomic_file_abort(struct atomic_file *af)
{
	if (af->fp && af->fp != stdout)
		fclose(af->fp);
	if (af->tmp_path)
		unlink(af->tmp_path);
	release(af);
}
