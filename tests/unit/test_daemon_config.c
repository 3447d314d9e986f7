/* SPDX-License-Identifier: MIT */
/* mocapd's configuration: every key settable by name (flags use '-' for '_'), bad values
 * refused with a reason and the old value kept, INI files read by libinih with the
 * [mocapd] section or none, other sections ignored, errors naming the line. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "daemon/mocapd.h"
#include "tests/check.h"

static void write_file(const char *path, const char *text)
{
	FILE *fp = fopen(path, "w");

	CHECK(fp && fputs(text, fp) >= 0 && fclose(fp) == 0);
}

int main(void)
{
	struct mocapd_config c;
	char err[200], path[1024];

	config_defaults(&c);
	CHECK(!strcmp(c.source, "auto") && c.record_frames && c.paths == 3);
	CHECK(!strcmp(c.control, "/run/mocapd/control"));

	CHECK(config_set(&c, "takes", "/tmp/x", err, sizeof(err)) == 0 && !strcmp(c.takes, "/tmp/x"));
	CHECK(config_set(&c, "record-frames", "no", err, sizeof(err)) == 0 && !c.record_frames);
	CHECK(config_set(&c, "record_frames", "On", err, sizeof(err)) == 0 && c.record_frames);
	CHECK(config_set(&c, "max_size", "640x480", err, sizeof(err)) == 0);
	CHECK(c.max_width == 640 && c.max_height == 480);
	CHECK(config_set(&c, "paths", "5", err, sizeof(err)) == 0 && c.paths == 5);

	/* Refused, with a reason, leaving the value alone. */
	CHECK(config_set(&c, "paths", "0", err, sizeof(err)) == -EINVAL && c.paths == 5);
	CHECK(strstr(err, "paths") != NULL);
	CHECK(config_set(&c, "paths", "3x", err, sizeof(err)) == -EINVAL && c.paths == 5);
	CHECK(config_set(&c, "headless", "maybe", err, sizeof(err)) == -EINVAL && !c.headless);
	CHECK(config_set(&c, "max_size", "640x480x3", err, sizeof(err)) == -EINVAL && c.max_width == 640);
	CHECK(config_set(&c, "colour", "red", err, sizeof(err)) == -EINVAL && strstr(err, "unknown key"));
	/* body_background: auto by default; flat levels within 0..255, else refused unchanged. */
	double level;
	CHECK(!strcmp(c.body_background, "auto"));
	CHECK(config_set(&c, "body-background", "flat:90", err, sizeof(err)) == 0 &&
	      body_background_parse(c.body_background, &level) == 0 && level == 90);
	CHECK(config_set(&c, "body_background", "flat:256", err, sizeof(err)) == -EINVAL &&
	      !strcmp(c.body_background, "flat:90"));
	CHECK(config_set(&c, "body_background", "flat:", err, sizeof(err)) == -EINVAL);
	CHECK(config_set(&c, "body_background", "grey", err, sizeof(err)) == -EINVAL && strstr(err, "calibration"));
	CHECK(config_set(&c, "body_background", "calibration", err, sizeof(err)) == 0 &&
	      body_background_parse(c.body_background, &level) == 0 && level == -1);
	char longv[2000];
	memset(longv, 'a', sizeof(longv) - 1);
	longv[sizeof(longv) - 1] = 0;
	CHECK(config_set(&c, "source", longv, err, sizeof(err)) == -EINVAL && !strcmp(c.source, "auto"));

	/* Files: keys at the top and under [mocapd]; other sections are other programs'. */
	snprintf(path, sizeof(path), "%s/a.conf", test_tmpdir());
	write_file(path, "; comment\nsource = v4l2:/dev/video2\n[other]\npaths = 9\n[mocapd]\n"
			 "paths = 2\nsketch = /x/s.bvh # trailing\n");
	config_defaults(&c);
	CHECK(config_load(&c, path) == 0);
	CHECK(!strcmp(c.source, "v4l2:/dev/video2") && c.paths == 2);
	CHECK(!strncmp(c.sketch, "/x/s.bvh", 8));

	snprintf(path, sizeof(path), "%s/b.conf", test_tmpdir());
	write_file(path, "[mocapd]\npaths = 2\nnonsense here\n");
	CHECK(config_load(&c, path) == -EINVAL);
	write_file(path, "[mocapd]\nwhat = 2\n");
	CHECK(config_load(&c, path) == -EINVAL);
	snprintf(path, sizeof(path), "%s/missing.conf", test_tmpdir());
	CHECK(config_load(&c, path) == -ENOENT);
	return 0;
}
