/* SPDX-License-Identifier: MIT */
/* config: mocapd's settings, from /etc/mocapd.conf (INI, read by Debian's libinih) and the
 * command line, which knows the same keys as flags (--record-frames=no ...). */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <errno.h>
#include <stddef.h>
#include <ini.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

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

static int parse_uint(const char *v, unsigned lo, unsigned hi, unsigned *out)
{
	char *end;
	unsigned long x = strtoul(v, &end, 10);

	if (end == v || *end || x < lo || x > hi)
		return -EINVAL;
	*out = (unsigned)x;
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
	l = strtod(v + 5, &end);
	if (end == v + 5 || *end || !(l >= 0 && l <= 255))
		return -EINVAL;
	if (level)
		*level = l;
	return 0;
}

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
	else if (!strcmp(key, "paths"))
		rc = parse_uint(v, 1, 20, (unsigned *)&c->paths);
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
		rc = parse_uint(v, 1, 3600, &u);
		c->watchdog_stale_s = u;
	} else if (!strcmp(key, "max_size")) {
		unsigned w, h;
		char tail;

		if (sscanf(v, "%ux%u%c", &w, &h, &tail) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192)
			rc = -EINVAL;
		else
			c->max_width = w, c->max_height = h;
	} else {
		snprintf(err, err_len, "unknown key '%s'", key_in);
		return -EINVAL;
	}
	if (rc)
		snprintf(err, err_len, "%s: bad value '%s'", key_in, v);
	return rc;
}

struct ini_ctx {
	struct mocapd_config *c;
	const char *path;
	int failed;
	char err[160];
};

static int on_key(void *user, const char *section, const char *name, const char *value)
{
	struct ini_ctx *x = user;

	if (*section && strcmp(section, "mocapd"))
		return 1;  /* other programs' sections are theirs */
	if (config_set(x->c, name, value, x->err, sizeof(x->err))) {
		x->failed = 1;
		return 0;  /* inih then returns this line's number */
	}
	return 1;
}

int config_load(struct mocapd_config *c, const char *path)
{
	struct ini_ctx x = { .c = c, .path = path };
	int rc = ini_parse(path, on_key, &x);

	if (rc == -1)
		return -ENOENT;
	if (rc) {
		if (!x.failed)
			log_error("%s:%d: not an INI line", path, rc);
		else
			log_error("%s:%d: %s; configuration not used", path, rc, x.err);
		return -EINVAL;
	}
	return 0;
}
