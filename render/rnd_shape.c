/* SPDX-License-Identifier: MIT */
/* rnd_shape: the shape file (capsule radius overrides, "GLOB RADIUS" lines) from a buffer. */
#define LOG_TAG "render"
#include "render/render.h"

#include <errno.h>
#include <fnmatch.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/log.h"
#include "common/xalloc.h"

/* Longest glob kept; a longer word is an error, not a silently shortened pattern. */
#define MAX_GLOB 255
#define MAX_RADIUS 1e6 /* BVH units */

static bool is_blank(char c)
{
	return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/* Splits a line (no '\n', comment already cut) into at most 3 words; returns how many
 * there were (3 means "3 or more"). */
static int split_words(const char *s, const char *end, const char *w[3], size_t wl[3])
{
	int n = 0;

	while (s < end && n < 3) {
		while (s < end && is_blank(*s))
			s++;
		if (s == end)
			break;
		w[n] = s;
		while (s < end && !is_blank(*s))
			s++;
		wl[n] = (size_t)(s - w[n]);
		n++;
	}
	return n;
}

/* A whole decimal number >= 0 in w[0..len); strtod needs the word NUL-terminated. */
static bool parse_radius(const char *w, size_t len, double *out)
{
	char buf[64], *end;

	if (len >= sizeof(buf))
		return false;
	memcpy(buf, w, len);
	buf[len] = 0;
	*out = strtod(buf, &end);
	/* bounded so its square stays finite in the ray cast (a 1e300 radius silently dropped
	 * the segment from the render) */
	return end == buf + len && isfinite(*out) && *out >= 0 && *out <= MAX_RADIUS;
}

int rnd_shape_parse(const uint8_t *data, size_t len, const char *path, struct rnd_shape **out)
{
	struct rnd_shape *shape = xcalloc(1, sizeof(*shape));
	const char *p = (const char *)data, *text_end = p + len;
	int lineno = 0;

	*out = NULL;
	while (p < text_end) {
		const char *eol = memchr(p, '\n', (size_t)(text_end - p));
		const char *end = eol ? eol : text_end, *hash, *w[3];
		size_t wl[3];
		double radius;
		int n;

		lineno++;
		/* A NUL would have ended the line early in the old reader and hidden the rest
		 * of it: say so instead of guessing. */
		if (memchr(p, 0, (size_t)(end - p))) {
			log_error("%s:%d: a NUL byte (not a text file?)", path, lineno);
			goto fail;
		}
		hash = memchr(p, '#', (size_t)(end - p));
		n = split_words(p, hash ? hash : end, w, wl);
		p = eol ? eol + 1 : text_end;
		if (n == 0)
			continue;
		if (n != 2 || !parse_radius(w[1], wl[1], &radius)) {
			log_error("%s:%d: expected 'GLOB RADIUS' with 0 <= RADIUS <= %g", path, lineno, MAX_RADIUS);
			goto fail;
		}
		if (wl[0] > MAX_GLOB) {
			log_error("%s:%d: the glob is longer than %d characters", path, lineno, MAX_GLOB);
			goto fail;
		}
		shape->rule = xreallocarray(shape->rule, (size_t)shape->n_rules + 1,
					    sizeof(*shape->rule));
		shape->rule[shape->n_rules++] = (struct rnd_shape_rule){
			.glob = xstrndup(w[0], wl[0]), .radius = radius, .line = lineno,
		};
	}
	*out = shape;
	return 0;
fail:
	rnd_shape_destroy(shape);
	return -EINVAL;
}

void rnd_shape_destroy(struct rnd_shape *shape)
{
	if (!shape)
		return;
	for (int i = 0; i < shape->n_rules; i++)
		free(shape->rule[i].glob);
	free(shape->rule);
	free(shape);
}

const struct rnd_shape_rule *rnd_shape_match(const struct rnd_shape *shape, const char *owner,
					     const char *child)
{
	char both[512];

	if (!shape)
		return NULL;
	snprintf(both, sizeof(both), "%s/%s", owner, child);
	for (int i = 0; i < shape->n_rules; i++)
		if (fnmatch(shape->rule[i].glob, strchr(shape->rule[i].glob, '/') ? both : owner,
			    0) == 0)
			return &shape->rule[i];
	return NULL;
}
