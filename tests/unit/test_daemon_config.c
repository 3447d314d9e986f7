/* SPDX-License-Identifier: MIT */
/* mocapd's configuration: every key settable by name (flags use '-' for '_'), bad values
 * refused with a reason and the old value kept, INI files read by libinih with the
 * [mocapd] section or none, other sections ignored, errors naming the line. */
#include <errno.h>
#include <stdint.h>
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
	/* '#' after a blank is a comment, as ';' is (the value was "/x/s.bvh # trailing"). */
	CHECK(!strcmp(c.sketch, "/x/s.bvh"));

	snprintf(path, sizeof(path), "%s/b.conf", test_tmpdir());
	write_file(path, "[mocapd]\npaths = 2\nnonsense here\n");
	CHECK(config_load(&c, path) == -EINVAL);
	write_file(path, "[mocapd]\nwhat = 2\n");
	CHECK(config_load(&c, path) == -EINVAL);
	snprintf(path, sizeof(path), "%s/missing.conf", test_tmpdir());
	CHECK(config_load(&c, path) == -ENOENT);

	/* What the fuzzer and review found: numbers that wrapped or carried junk, a refused
	 * value that zeroed the old one, lines inih misreads, errors naming the wrong line,
	 * and a bad file half applied. */
	static const char *const wrapped[][2] = {
		{ "paths", "-18446744073709551615" }, { "paths", " 2" }, { "paths", "+2" },
		{ "ring_frames", "99999999999999999999" }, { "solve_frames", "-0" },
		{ "max_size", "-4294966656x480" }, { "max_size", "640x 480" }, { "max_size", "640x480 " },
		{ "watchdog_stale_s", "4294967297" }, { "body_background", "flat:nan" },
		{ "body_background", "flat: 9" }, { "body_background", "flat:-0" },
		{ "body_background", "flat:0x10" }, { "takes", "" }, { "control", "" },
	};
	for (size_t i = 0; i < sizeof(wrapped) / sizeof(*wrapped); i++) {
		struct mocapd_config d;

		config_defaults(&c);
		d = c;
		CHECK(config_set(&c, wrapped[i][0], wrapped[i][1], err, sizeof(err)) == -EINVAL);
		CHECK(!memcmp(&c, &d, sizeof(c)));  /* the old value kept, the watchdog's too */
	}
	char sock[200];
	memset(sock, 'a', sizeof(sock) - 1);
	sock[0] = '/', sock[sizeof(sock) - 1] = 0;
	CHECK(config_set(&c, "control", sock, err, sizeof(err)) == -EINVAL && strstr(err, "too long"));
	sock[108] = 0;  /* sun_path holds 108 bytes with the NUL: 107 characters */
	CHECK(config_set(&c, "control", sock, err, sizeof(err)) == -EINVAL);
	sock[107] = 0;
	CHECK(config_set(&c, "control", sock, err, sizeof(err)) == 0 && strlen(c.control) == 107);
	char longkey[100];
	memset(longkey, 'a', sizeof(longkey) - 1);
	memcpy(longkey, "paths", 5);
	longkey[sizeof(longkey) - 1] = 0;
	CHECK(config_set(&c, longkey, "3", err, sizeof(err)) == -EINVAL && strstr(err, "unknown key"));

	struct { const char *text, *want; } bad[] = {
		/* The first error is named, with its own line and reason. */
		{ "paths = 3\npaths = 99\nring_frames = 1\n", "t.conf:2: paths: bad value '99'" },
		{ "x\npaths = 99\n", "t.conf:1: not an INI line" },
		{ "paths = 3\npaths = 99\n[mocapd\n", "t.conf:2: paths" },
		{ "paths = 3\n\n[mocapd\npaths = 99\n", "t.conf:3: not an INI line" },
		/* inih glued an indented line to the previous value: sketch = "paths = 99". */
		{ "sketch = /s.bvh\n    paths = 99\n", "t.conf:2: paths: bad value" },
		{ "paths = 3\0junk\n", "t.conf:1: a NUL byte" },
		{ "[Mocapd]\npaths = 3\n", "t.conf:2: section [Mocapd]" },
		{ "[mocapd]\nwhat = 2\n", "t.conf:2: unknown key 'what'" },
	};
	for (size_t i = 0; i < sizeof(bad) / sizeof(*bad); i++) {
		struct mocapd_config d;
		char msg[300];
		size_t len = strlen(bad[i].text);

		if (strstr(bad[i].want, "NUL"))
			len = 16;  /* the text holds a NUL: its whole length */
		config_defaults(&c);
		d = c;
		CHECK(config_parse(&c, "t.conf", (const uint8_t *)bad[i].text, len, msg, sizeof(msg)) == -EINVAL);
		CHECK(!strncmp(msg, bad[i].want, strlen(bad[i].want)) && !strchr(msg, '\n'));
		CHECK(!memcmp(&c, &d, sizeof(c)));  /* nothing of a bad file applied */
	}
	/* A line inih's 200-byte buffer cannot hold came back in pieces, the tail of a long
	 * comment parsed as a line of its own. */
	char text[400], msg[300];
	snprintf(text, sizeof(text), "# %0200d paths = 7\n", 0);
	config_defaults(&c);
	CHECK(config_parse(&c, "t.conf", (const uint8_t *)text, strlen(text), msg, sizeof(msg)) == -EINVAL);
	CHECK(strstr(msg, "t.conf:1: line too long") && c.paths == 3);
	snprintf(text, sizeof(text), "sketch = /%0188d\n", 0);  /* 198 characters: fits */
	CHECK(strlen(text) == 199);
	CHECK(config_parse(&c, "t.conf", (const uint8_t *)text, strlen(text), msg, sizeof(msg)) == 0);
	CHECK(strlen(c.sketch) == 189);
	/* Indentation is layout; CRLF, a BOM, ':' and other sections are fine. */
	const char good[] = "\xef\xbb\xbf[mocapd]\r\n  paths: 4\r\n\tring_frames = 16 ; c\r\n"
			    "[other]\npaths = 99\n";
	config_defaults(&c);
	CHECK(config_parse(&c, "t.conf", (const uint8_t *)good, strlen(good), msg, sizeof(msg)) == 0);
	CHECK(c.paths == 4 && c.ring_frames == 16);
	return 0;
}
