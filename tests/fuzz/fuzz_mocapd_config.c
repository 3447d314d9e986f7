/* SPDX-License-Identifier: MIT */
/* libFuzzer target: mocapd's configuration (daemon/config.c) on arbitrary bytes, as an INI
 * file (config_parse) and each line's "key = value" as a flag (config_set), every accepted
 * value checked against what its key promises and every refusal against its one-line error. */
#include <ctype.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "daemon/mocapd.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check(bool ok)
{
	if (!ok)
		abort();
}

static bool terminated(const char *field, size_t size)
{
	return memchr(field, 0, size) != NULL;
}

/* What every configuration, however it was reached, must hold. */
static void check_config(const struct mocapd_config *c)
{
	check(terminated(c->source, sizeof(c->source)) && terminated(c->takes, sizeof(c->takes)));
	check(terminated(c->control, sizeof(c->control)) && strlen(c->control) < 108);
	check(c->takes[0] && c->control[0]);
	check(terminated(c->control_group, sizeof(c->control_group)));
	check(terminated(c->sketch, sizeof(c->sketch)) && terminated(c->match, sizeof(c->match)));
	check(terminated(c->texture, sizeof(c->texture)));
	check(terminated(c->synthesize, sizeof(c->synthesize)));
	check(terminated(c->body_init, sizeof(c->body_init)));
	check(terminated(c->body_truth, sizeof(c->body_truth)));
	check(terminated(c->body_camera, sizeof(c->body_camera)));
	check(terminated(c->tracking, sizeof(c->tracking)));
	check(!strcmp(c->tracking, "auto") || !strcmp(c->tracking, "kinematic-chain") ||
	      !strcmp(c->tracking, "global-motion") || !strcmp(c->tracking, "none"));
	check(terminated(c->body_background, sizeof(c->body_background)));
	check(body_background_parse(c->body_background, NULL) == 0);
	check(c->paths >= 1 && c->paths <= 20);
	check(c->max_width >= 16 && c->max_width <= 8192 && c->max_height >= 16 && c->max_height <= 8192);
	check(c->ring_frames >= 2 && c->ring_frames <= 256);
	check(c->watchdog_stale_s >= 1 && c->watchdog_stale_s <= 3600);
	check(c->calibrate_frames >= 2 && c->calibrate_frames <= 3000);
	check(c->solve_frames <= 120);
	check(c->retrack_threads >= 1 && c->retrack_threads <= 8);
}

/* A whole decimal number, digits only, and its value (or ULLONG_MAX if it overflows). */
static bool decimal(const char *v, unsigned long long *out)
{
	unsigned long long x = 0;

	if (!*v)
		return false;
	for (; *v; v++) {
		if (!isdigit((unsigned char)*v))
			return false;
		x = x > (~0ULL - 9) / 10 ? ~0ULL : x * 10 + (unsigned)(*v - '0');
	}
	*out = x;
	return true;
}

/* An accepted value of a number key is written in digits, and is the number stored. */
static void check_number(const char *v, unsigned long long stored)
{
	unsigned long long x;

	check(decimal(v, &x) && x == stored);
}

/* The key as a flag: refused with a one-line reason and nothing changed, or accepted as
 * the value says. */
static void check_flag(const char *key, const char *value)
{
	struct mocapd_config c, before;
	char err[200] = "", norm[64];
	size_t i;

	config_defaults(&c);
	before = c;
	if (config_set(&c, key, value, err, sizeof(err))) {
		check(err[0] && !strchr(err, '\n') && strlen(err) < sizeof(err));
		check(!memcmp(&c, &before, sizeof(c)));
		return;
	}
	check_config(&c);
	for (i = 0; key[i] && i + 1 < sizeof(norm); i++)
		norm[i] = key[i] == '-' ? '_' : key[i];
	check(!key[i]);  /* a key longer than every key is not one */
	norm[i] = 0;
	if (!strcmp(norm, "paths"))
		check_number(value, (unsigned long long)c.paths);
	else if (!strcmp(norm, "calibrate_frames"))
		check_number(value, c.calibrate_frames);
	else if (!strcmp(norm, "solve_frames"))
		check_number(value, c.solve_frames);
	else if (!strcmp(norm, "retrack_threads"))
		check_number(value, c.retrack_threads);
	else if (!strcmp(norm, "ring_frames"))
		check_number(value, c.ring_frames);
	else if (!strcmp(norm, "watchdog_stale_s"))
		check_number(value, (unsigned long long)c.watchdog_stale_s);
	else if (!strcmp(norm, "max_size")) {
		/* as long as a line can be: zeros may lead ("640x000...0480" is 640x480) */
		char w[256], h[256];
		const char *x = strchr(value, 'x');

		check(x && (size_t)(x - value) < sizeof(w) && strlen(x + 1) < sizeof(h));
		memcpy(w, value, (size_t)(x - value));
		w[x - value] = 0;
		snprintf(h, sizeof(h), "%s", x + 1);
		check_number(w, c.max_width);
		check_number(h, c.max_height);
	} else if (!strcmp(norm, "body_background")) {
		double level = -1;

		check(!strcmp(c.body_background, value));
		check(body_background_parse(value, &level) == 0);
		check(level == -1 || (isdigit((unsigned char)value[5]) && level >= 0 && level <= 255));
	}
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct mocapd_config c, before;
	char err[300] = "";
	int lines = 1;

	for (size_t i = 0; i < size; i++)
		lines += data[i] == '\n';
	config_defaults(&c);
	before = c;
	if (config_parse(&c, "fuzz.conf", data, size, err, sizeof(err))) {
		int line = 0;

		/* One line, naming the file and a line of it; the configuration untouched. */
		check(!strchr(err, '\n') && !strncmp(err, "fuzz.conf:", 10));
		line = atoi(err + 10);
		check(line >= 1 && line <= lines);
		check(!memcmp(&c, &before, sizeof(c)));
	} else {
		check_config(&c);
	}

	/* Every "key = value" line as a flag would give it. */
	for (const uint8_t *p = data, *end = data + size; p < end;) {
		const uint8_t *eol = memchr(p, '\n', (size_t)(end - p));
		size_t n = (size_t)((eol ? eol : end) - p);
		char line[256], *eq, *k, *v, *t;

		if (n < sizeof(line) && !memchr(p, 0, n)) {
			memcpy(line, p, n);
			line[n] = 0;
			if ((eq = strchr(line, '='))) {
				*eq = 0;
				k = line + strspn(line, " \t");
				for (t = eq; t > k && strchr(" \t\r", t[-1]);)
					*--t = 0;
				v = eq + 1;
				check_flag(k, v);
			}
		}
		p = eol ? eol + 1 : end;
	}
	return 0;
}
