/* SPDX-License-Identifier: MIT */
/* mo_keys: the sketch keys file (sparse keyframes per channel, mocap sketch) from a buffer. */
#include "motion/motion.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"

#define MAX_KEY_TIME 1e6  /* seconds: 11 days of sketch */
#define MAX_KEY_VALUE 1e9 /* degrees or BVH units */
#define MAX_KEYS 1024

static int fail(struct mo_error *err, int line, const char *fmt, ...)
	__attribute__((format(printf, 3, 4)));
static int fail(struct mo_error *err, int line, const char *fmt, ...)
{
	va_list ap;

	err->line = line;
	va_start(ap, fmt);
	vsnprintf(err->msg, sizeof(err->msg), fmt, ap);
	va_end(ap);
	return -EINVAL;
}

static char *trim(char *s)
{
	char *e;

	while (isspace((unsigned char)*s))
		s++;
	e = s + strlen(s);
	while (e > s && isspace((unsigned char)e[-1]))
		*--e = 0;
	return s;
}

/* Parses "T:V T:V ..." into c (which owns growing t, v arrays). */
static int parse_curve(char *s, struct mo_key_curve *c, struct mo_error *err)
{
	char *tok, *save = NULL;
	int cap = 0;

	for (tok = strtok_r(s, " \t", &save); tok; tok = strtok_r(NULL, " \t", &save)) {
		char *end, *vs;
		double t, v;

		t = strtod(tok, &end);
		if (end == tok || *end != ':')
			return fail(err, c->line, "key '%s' is not TIME:VALUE", tok);
		vs = end + 1;
		v = strtod(vs, &end);
		/* bounded so the spline through the keys stays finite (values near 1e308
		 * overflowed it, and the BVH writer refused the result without naming the line) */
		if (end == vs || *end || !isfinite(t) || !isfinite(v) || t < 0 || t > MAX_KEY_TIME ||
		    fabs(v) > MAX_KEY_VALUE)
			return fail(err, c->line, "key '%s' is not TIME:VALUE (0 <= time <= %g s, |value| <= %g)",
				    tok, MAX_KEY_TIME, MAX_KEY_VALUE);
		if (c->n && t <= c->t[c->n - 1])
			return fail(err, c->line, "key times must increase ('%s' after %g)", tok,
				    c->t[c->n - 1]);
		if (c->n == MAX_KEYS)
			return fail(err, c->line, "more than %d keys", MAX_KEYS);
		if (c->n == cap) {
			/* Grown as keys come: a file of many one-key lines stays as small as
			 * its text (a fixed MAX_KEYS array per line took 16 KB each). */
			cap = cap ? 2 * cap : 4;
			c->t = xreallocarray(c->t, (size_t)cap, sizeof(*c->t));
			c->v = xreallocarray(c->v, (size_t)cap, sizeof(*c->v));
		}
		c->t[c->n] = t;
		c->v[c->n++] = v;
	}
	if (!c->n)
		return fail(err, c->line, "no keys");
	return 0;
}

/* Sets k->skeleton to file, relative to the keys file's folder unless absolute. */
static void set_skeleton(struct mo_keys *k, const char *path, const char *file)
{
	const char *slash = path ? strrchr(path, '/') : NULL;
	size_t len;

	free(k->skeleton);
	if (*file == '/' || !slash) {
		k->skeleton = xstrdup(file);
		return;
	}
	len = (size_t)(slash - path) + 1 + strlen(file) + 1;
	k->skeleton = xmalloc(len);
	snprintf(k->skeleton, len, "%.*s/%s", (int)(slash - path), path, file);
}

/* One line (NUL-terminated, comment cut). */
static int parse_line(char *line, int lineno, const char *path, struct mo_keys *k, int *cap,
		      struct mo_error *err)
{
	char *p = trim(line), *sp;

	if (!*p)
		return 0;
	sp = p + strcspn(p, " \t");
	if (*sp)
		*sp++ = 0;
	sp = trim(sp);
	if (!strcmp(p, "skeleton")) {
		if (!*sp)
			return fail(err, lineno, "skeleton needs a file");
		set_skeleton(k, path, sp);
	} else if (!strcmp(p, "fps") || !strcmp(p, "duration")) {
		char *end;
		double x = strtod(sp, &end);

		if (end == sp || *end || !isfinite(x) || x <= 0 || x > 1e6)
			return fail(err, lineno, "%s needs a positive number", p);
		if (*p == 'f')
			k->fps = x;
		else
			k->duration = x;
	} else if (strchr(p, '.')) {
		struct mo_key_curve *c;

		if (k->n_curves == *cap) {
			*cap = *cap ? 2 * *cap : 8;
			k->curve = xreallocarray(k->curve, (size_t)*cap, sizeof(*k->curve));
		}
		c = &k->curve[k->n_curves++];
		*c = (struct mo_key_curve){ .channel = xstrdup(p), .line = lineno };
		return parse_curve(sp, c, err);
	} else {
		return fail(err, lineno, "unknown setting '%s' (want skeleton, fps, duration "
			    "or JOINT.CHANNEL keys)", p);
	}
	return 0;
}

int mo_keys_parse(const uint8_t *data, size_t len, const char *path, struct mo_keys **out,
		  struct mo_error *err)
{
	struct mo_keys *k = xcalloc(1, sizeof(*k));
	const char *p = (const char *)data, *text_end = p + len;
	char *line = NULL;
	size_t line_cap = 0;
	int lineno = 0, cap = 0, rc = 0;

	*out = NULL;
	err->line = 0;
	err->msg[0] = 0;
	while (p < text_end) {
		const char *eol = memchr(p, '\n', (size_t)(text_end - p));
		size_t n = (size_t)((eol ? eol : text_end) - p);
		char *hash;

		lineno++;
		/* The old reader stopped at a NUL and silently dropped the rest of the file. */
		if (memchr(p, 0, n)) {
			rc = fail(err, lineno, "a NUL byte (not a text file?)");
			break;
		}
		if (n + 1 > line_cap) {
			line_cap = n + 1;
			line = xreallocarray(line, line_cap, 1);
		}
		memcpy(line, p, n);
		line[n] = 0;
		p = eol ? eol + 1 : text_end;
		if ((hash = strchr(line, '#')))
			*hash = 0;
		rc = parse_line(line, lineno, path, k, &cap, err);
		if (rc)
			break;
	}
	free(line);
	if (rc) {
		mo_keys_destroy(k);
		return rc;
	}
	*out = k;
	return 0;
}

void mo_keys_destroy(struct mo_keys *k)
{
	if (!k)
		return;
	for (int i = 0; i < k->n_curves; i++) {
		free(k->curve[i].channel);
		free(k->curve[i].t);
		free(k->curve[i].v);
	}
	free(k->curve);
	free(k->skeleton);
	free(k);
}
