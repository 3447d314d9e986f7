/* SPDX-License-Identifier: MIT */
/* config: mocapd's settings, from /etc/mocapd.conf (INI, read by Debian's libinih) and the
 * command line, which knows the same keys as flags (--record-frames=no ...). */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <ctype.h>
#include <errno.h>
#include <stddef.h>
#include <ini.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/un.h>
#include <unistd.h>

#include "common/digits.h"
#include "common/file.h"
#include "common/log.h"

void config_defaults(struct mocapd_config *c)
{
	memset(c, 0, sizeof(*c));
	snprintf(c->source, sizeof(c->source), "auto");
	snprintf(c->takes, sizeof(c->takes), "/var/lib/mocapd/takes");
	snprintf(c->control, sizeof(c->control), "/run/mocapd/control");
	/* The default sketch's channels (CMU names): match on the left leg, give the legs the
	 * take's detail, build arms and spine from the take. */
	snprintf(c->match, sizeof(c->match), "LeftUpLeg.Xrotation,LeftLeg.Xrotation");
	snprintf(c->texture, sizeof(c->texture), "LeftUpLeg.?rotation,RightUpLeg.?rotation,"
		 "LeftLeg.?rotation,RightLeg.?rotation");
	snprintf(c->synthesize, sizeof(c->synthesize), "LeftArm.?rotation,RightArm.?rotation,"
		 "LeftForeArm.?rotation,RightForeArm.?rotation,Spine,LowerBack");
	c->paths = 3;
	c->record_frames = true;
	c->preview_images = true;
	c->global_motion = true;
	snprintf(c->tracking, sizeof(c->tracking), "auto");
	snprintf(c->body_background, sizeof(c->body_background), "auto");
	c->max_width = 1280;
	c->max_height = 720;
	c->ring_frames = 8;
	c->watchdog_stale_s = 5;
	c->calibrate_frames = 30;
	/* 30 frames (1 s): on the bundled walk 10 and 20 frames solved one joint, 30 three
	 * (mocap solve on the clip from its truth pose); the copies cost w x h bytes each. */
	c->solve_frames = 30;
	/* Both cores: after stop the live tracking thread is idle. */
	c->retrack_threads = 2;
}

static int parse_bool(const char *v, bool *out)
{
	if (!strcasecmp(v, "yes") || !strcasecmp(v, "true") || !strcasecmp(v, "on") || !strcmp(v, "1"))
		*out = true;
	else if (!strcasecmp(v, "no") || !strcasecmp(v, "false") || !strcasecmp(v, "off") || !strcmp(v, "0"))
		*out = false;
	else
		return -EINVAL;
	return 0;
}

/* Digits only (common/digits.h: strtoul wrapped "-18446744073709551615" to 1). */
static int parse_uint(const char *v, unsigned lo, unsigned hi, unsigned *out)
{
	long x;

	if (!digits_in_range(v, (long)lo, (long)hi, &x))
		return -EINVAL;
	*out = (unsigned)x;
	return 0;
}

/* "WxH", both digits only (sscanf's %u wrapped "-4294966656x480" to 640x480). */
static int parse_size(const char *v, unsigned lo, unsigned hi, unsigned *w, unsigned *h)
{
	const char *x = strchr(v, 'x');
	char wbuf[16];

	if (!x || (size_t)(x - v) >= sizeof(wbuf))
		return -EINVAL;
	memcpy(wbuf, v, (size_t)(x - v));
	wbuf[x - v] = 0;
	if (parse_uint(wbuf, lo, hi, w) || parse_uint(x + 1, lo, hi, h))
		return -EINVAL;
	return 0;
}

int body_background_parse(const char *v, double *level)
{
	char *end;
	double l;

	if (level)
		*level = -1;
	if (!strcmp(v, "auto") || !strcmp(v, "calibration") || !strcmp(v, "none"))
		return 0;
	if (strncmp(v, "flat:", 5))
		return -EINVAL;
	/* Digits and a point: strtod also takes blanks, signs, "nan", "inf" and hex. */
	if (!isdigit((unsigned char)v[5]) || v[5 + strspn(v + 5, "0123456789.")])
		return -EINVAL;
	errno = 0;
	l = strtod(v + 5, &end);
	if (*end || errno || !(l >= 0 && l <= 255))
		return -EINVAL;
	if (level)
		*level = l;
	return 0;
}

#define SUN_PATH_MAX sizeof(((struct sockaddr_un *)0)->sun_path)
#define STR(field) { #field, sizeof(((struct mocapd_config *)0)->field), offsetof(struct mocapd_config, field) }

int config_set(struct mocapd_config *c, const char *key_in, const char *v, char *err, size_t err_len)
{
	static const struct { const char *key; size_t size, off; } strs[] = {
		STR(source), STR(takes), STR(control), STR(control_group), STR(sketch),
		STR(match), STR(texture), STR(synthesize), STR(tracking), STR(body_init),
		STR(body_truth), STR(body_camera), STR(body_background),
	};
	char key[64];
	unsigned u = 0;
	int rc = 0;

	/* Longer than every key, it is none of them (not its first 63 characters). */
	if (strlen(key_in) >= sizeof(key)) {
		snprintf(err, err_len, "unknown key '%.40s...'", key_in);
		return -EINVAL;
	}
	snprintf(key, sizeof(key), "%s", key_in);
	for (char *p = key; *p; p++)
		if (*p == '-')
			*p = '_';
	for (size_t i = 0; i < sizeof(strs) / sizeof(*strs); i++)
		if (!strcmp(key, strs[i].key)) {
			if (strlen(v) >= strs[i].size) {
				snprintf(err, err_len, "%s: value too long", key);
				return -EINVAL;
			}
			/* Where takes go and where mocapctl finds the daemon cannot be "". */
			if (!*v && (!strcmp(key, "takes") || !strcmp(key, "control"))) {
				snprintf(err, err_len, "%s: needs a path", key);
				return -EINVAL;
			}
			/* A longer socket path was only refused at bind time, after the config
			 * had been taken. */
			if (!strcmp(key, "control") && strlen(v) >= SUN_PATH_MAX) {
				snprintf(err, err_len, "control: socket path too long (at most %zu bytes)",
					 SUN_PATH_MAX - 1);
				return -EINVAL;
			}
			if (!strcmp(key, "tracking") && strcmp(v, "auto") && strcmp(v, "kinematic-chain") &&
			    strcmp(v, "global-motion") && strcmp(v, "none")) {
				snprintf(err, err_len, "tracking: bad value '%s' (auto, kinematic-chain, "
					 "global-motion, none)", v);
				return -EINVAL;
			}
			if (!strcmp(key, "body_background") && body_background_parse(v, NULL)) {
				snprintf(err, err_len, "body_background: bad value '%s' (auto, calibration, "
					 "flat:LEVEL with LEVEL 0..255, none)", v);
				return -EINVAL;
			}
			memcpy((char *)c + strs[i].off, v, strlen(v) + 1);
			return 0;
		}
	if (!strcmp(key, "headless"))
		rc = parse_bool(v, &c->headless);
	else if (!strcmp(key, "record_frames"))
		rc = parse_bool(v, &c->record_frames);
	else if (!strcmp(key, "preview_images"))
		rc = parse_bool(v, &c->preview_images);
	else if (!strcmp(key, "global_motion"))
		rc = parse_bool(v, &c->global_motion);
	else if (!strcmp(key, "paths")) {
		if (!(rc = parse_uint(v, 1, 20, &u)))
			c->paths = (int)u;
	}
	else if (!strcmp(key, "calibrate_frames"))
		rc = parse_uint(v, 2, 3000, &c->calibrate_frames);
	else if (!strcmp(key, "solve_frames"))
		rc = parse_uint(v, 0, 120, &c->solve_frames);
	else if (!strcmp(key, "retrack_always"))
		rc = parse_bool(v, &c->retrack_always);
	else if (!strcmp(key, "retrack_threads"))
		rc = parse_uint(v, 1, 8, &c->retrack_threads);
	else if (!strcmp(key, "solve_method")) {
		if (!strcmp(v, "planar") || !strcmp(v, "chain"))
			c->solve_chain = !strcmp(v, "chain");
		else
			rc = -EINVAL;
	}
	else if (!strcmp(key, "ring_frames"))
		rc = parse_uint(v, 2, 256, &c->ring_frames);
	else if (!strcmp(key, "watchdog_stale_s")) {
		/* (A refused value once left 0 here: the old value is kept.) */
		if (!(rc = parse_uint(v, 1, 3600, &u)))
			c->watchdog_stale_s = u;
	} else if (!strcmp(key, "max_size")) {
		unsigned w, h;

		if (!(rc = parse_size(v, 16, 8192, &w, &h)))
			c->max_width = w, c->max_height = h;
	} else {
		snprintf(err, err_len, "unknown key '%s'", key_in);
		return -EINVAL;
	}
	if (rc)
		snprintf(err, err_len, "%s: bad value '%s'", key_in, v);
	return rc;
}

/* libinih reads the text line by line through read_line(), so the handler knows which
 * line it is on, a refused key stops the parse at its line, and the lines inih would
 * misread are refused or normalized first (see read_line). */
struct ini_ctx {
	struct mocapd_config *c;
	const char *p, *end;      /* the text not yet handed to inih */
	int line;                 /* lines handed to inih so far: the one it is on */
	int fail_line;            /* first line we refused, 0: none */
	char err[200];
};

static void fail(struct ini_ctx *x, const char *fmt, const char *arg)
{
	x->fail_line = x->line;
	snprintf(x->err, sizeof(x->err), fmt, arg);
}

static char *read_line(char *str, int num, void *stream)
{
	struct ini_ctx *x = stream;
	const char *eol, *start, *stop;
	size_t n;

	if (x->fail_line || x->p >= x->end)
		return NULL;  /* a refused line ends the parse: its error is the one reported */
	x->line++;
	eol = memchr(x->p, '\n', (size_t)(x->end - x->p));
	stop = eol ? eol : x->end;
	start = x->p;
	x->p = eol ? eol + 1 : x->end;
	/* inih works on C strings: "paths = 3\0junk" would end the line unseen. */
	if (memchr(start, 0, (size_t)(stop - start))) {
		fail(x, "a NUL byte (not a text file?)%s", "");
		return NULL;
	}
	/* inih takes an indented line as the previous key's value continued, so an indented
	 * "paths = 5" under "sketch = s.bvh" set the sketch to "paths = 5": indentation is
	 * layout here, and every line stands on its own. */
	while (start < stop && (*start == ' ' || *start == '\t'))
		start++;
	/* '#' starts a comment after a blank too, as in the shipped file (inih only knows
	 * that of ';'): "sketch = s.bvh # mine" once named the file "s.bvh # mine". */
	for (const char *q = start; q < stop; q++)
		if (*q == '#' && q > start && (q[-1] == ' ' || q[-1] == '\t')) {
			stop = q;
			break;
		}
	n = (size_t)(stop - start);
	/* inih's line buffer is num bytes; a longer line came back in pieces, each parsed as
	 * a line of its own (the tail of a long comment could set a key). */
	if (n + 1 >= (size_t)num) {
		char limit[16];

		snprintf(limit, sizeof(limit), "%d", num - 2);
		fail(x, "line too long (at most %s characters; longer values as flags)", limit);
		return NULL;
	}
	memcpy(str, start, n);
	str[n] = 0;
	return str;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
	struct ini_ctx *x = user;

	if (*section && strcmp(section, "mocapd")) {
		char bare[16];
		size_t n = 0;

		/* "[Mocapd]" or "[ mocapd ]" once had every key under it silently ignored. */
		for (const char *q = section; *q && n + 1 < sizeof(bare); q++)
			if (*q != ' ' && *q != '\t')
				bare[n++] = (char)tolower((unsigned char)*q);
		bare[n] = 0;
		if (!strcmp(bare, "mocapd")) {
			fail(x, "section [%s]: mocapd's is [mocapd]", section);
			return 0;
		}
		return 1;  /* other programs' sections are theirs */
	}
	if (config_set(x->c, name, value, x->err, sizeof(x->err))) {
		x->fail_line = x->line;
		return 0;
	}
	return 1;
}

int config_parse(struct mocapd_config *c, const char *name, const uint8_t *data, size_t len,
		 char *err, size_t err_len)
{
	struct mocapd_config tmp = *c;
	struct ini_ctx x = { .c = &tmp, .p = (const char *)data, .end = (const char *)data + len };
	int rc = ini_parse_stream(read_line, &x, on_key, &x);

	/* inih returns the first line it found bad; ours stopped the parse at once. */
	if (rc > 0 && (!x.fail_line || rc < x.fail_line)) {
		snprintf(err, err_len, "%s:%d: not an INI line (key = value, or [section])", name, rc);
		return -EINVAL;
	}
	if (x.fail_line) {
		snprintf(err, err_len, "%s:%d: %s", name, x.fail_line, x.err);
		return -EINVAL;
	}
	if (rc) {
		snprintf(err, err_len, "%s: cannot be parsed (inih: %d)", name, rc);
		return -EINVAL;
	}
	*c = tmp;
	return 0;
}

int config_load(struct mocapd_config *c, const char *path)
{
	char err[300];
	uint8_t *data;
	size_t len;
	int rc;

	/* A missing default file is the caller's to judge; any other trouble is not (an
	 * unreadable /etc/mocapd.conf once counted as missing and was silently skipped). */
	if (access(path, F_OK) && errno == ENOENT)
		return -ENOENT;
	rc = file_read_all(path, &data, &len);
	if (rc)
		return rc;
	rc = config_parse(c, path, data, len, err, sizeof(err));
	free(data);
	if (rc)
		log_error("%s; configuration not used", err);
	return rc;
}
