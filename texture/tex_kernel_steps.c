/* SPDX-License-Identifier: MIT */
/* Footsteps for kernel synthesis from a small JSON document: just enough JSON (objects,
 * arrays, strings, numbers) to read {"steps": [{"foot", "pos", "start", "duration"}]}. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "texture/synth.h"

struct js {
	const char *p, *end;
	int line;
	char *err;
	size_t err_len;
};

static int fail(struct js *j, const char *msg)
{
	snprintf(j->err, j->err_len, "line %d: %s", j->line, msg);
	return -EINVAL;
}

static void ws(struct js *j)
{
	while (j->p < j->end && (*j->p == ' ' || *j->p == '\t' || *j->p == '\n' || *j->p == '\r')) {
		if (*j->p == '\n')
			j->line++;
		j->p++;
	}
}

static int expect(struct js *j, char c)
{
	ws(j);
	if (j->p >= j->end || *j->p != c) {
		char msg[40];
		snprintf(msg, sizeof(msg), "expected '%c'", c);
		return fail(j, msg);
	}
	j->p++;
	return 0;
}

static bool peek(struct js *j, char c)
{
	ws(j);
	return j->p < j->end && *j->p == c;
}

/* A string without escapes (keys and "left"/"right" need none). */
static int string(struct js *j, char *out, size_t cap)
{
	if (expect(j, '"'))
		return -EINVAL;
	size_t n = 0;
	while (j->p < j->end && *j->p != '"') {
		if (*j->p == '\\' || *j->p == '\n')
			return fail(j, "escapes and line breaks in strings are not supported");
		if (n + 1 < cap)
			out[n++] = *j->p;
		j->p++;
	}
	out[n] = 0;
	return expect(j, '"');
}

static int number(struct js *j, double *v)
{
	ws(j);
	char buf[64];
	size_t n = 0;
	while (j->p + n < j->end && n < sizeof(buf) - 1 && strchr("+-0123456789.eE", j->p[n]))
		n++;
	memcpy(buf, j->p, n);
	buf[n] = 0;
	char *e;
	*v = strtod(buf, &e);
	if (n == 0 || *e || !isfinite(*v))
		return fail(j, "expected a number");
	j->p += n;
	return 0;
}

static int step(struct js *j, double ft, struct syn_step *st)
{
	char key[32], val[16];
	double start = NAN, dur = NAN;
	bool have_pos = false;
	st->foot = -1;
	if (expect(j, '{'))
		return -EINVAL;
	while (!peek(j, '}')) {
		if (string(j, key, sizeof(key)) || expect(j, ':'))
			return -EINVAL;
		if (!strcmp(key, "foot")) {
			if (string(j, val, sizeof(val)))
				return -EINVAL;
			if (strcmp(val, "left") && strcmp(val, "right"))
				return fail(j, "foot must be \"left\" or \"right\"");
			st->foot = !strcmp(val, "right");
		} else if (!strcmp(key, "pos")) {
			if (expect(j, '['))
				return -EINVAL;
			for (int c = 0; c < 3; c++)
				if ((c && expect(j, ',')) || number(j, &st->pos[c]))
					return -EINVAL;
			if (expect(j, ']'))
				return -EINVAL;
			have_pos = true;
		} else if (!strcmp(key, "start")) {
			if (number(j, &start))
				return -EINVAL;
		} else if (!strcmp(key, "duration")) {
			if (number(j, &dur))
				return -EINVAL;
		} else {
			return fail(j, "unknown key (foot, pos, start, duration)");
		}
		if (!peek(j, ','))
			break;
		j->p++;
	}
	if (expect(j, '}'))
		return -EINVAL;
	if (st->foot < 0 || !have_pos || !(start >= 0) || !(dur > 0))
		return fail(j, "a step needs foot, pos [x, y, z], start >= 0 and duration > 0");
	/* A time past the frame counter's range once turned into a garbage frame number and
	 * the synthesis then asked for exabytes; a million seconds is past any real take. */
	if (!(start + dur <= SYN_MAX_STEP_SECONDS) || !((start + dur) / ft < 1e15))
		return fail(j, "a step must end within 1e6 s");
	st->start = (size_t)llround(start / ft);
	st->end = st->start + (size_t)fmax(1, llround(dur / ft));
	return 0;
}

int syn_parse_steps(const char *text, size_t len, double frame_time, struct syn_step *steps,
		    int max, char *err, size_t err_len)
{
	struct js j = { .p = text, .end = text + len, .line = 1, .err = err, .err_len = err_len };
	char key[32];
	int n = 0;
	if (!(frame_time > 0))
		return fail(&j, "frame time must be positive");
	if (expect(&j, '{') || string(&j, key, sizeof(key)) || expect(&j, ':'))
		return -EINVAL;
	if (strcmp(key, "steps"))
		return fail(&j, "expected the key \"steps\"");
	if (expect(&j, '['))
		return -EINVAL;
	while (!peek(&j, ']')) {
		struct syn_step st;
		int line = j.line;
		if (step(&j, frame_time, &st))
			return -EINVAL;
		if (n > 0 && n <= max && st.start < steps[n - 1].start) {
			j.line = line;
			return fail(&j, "steps must be in time order");
		}
		if (n < max)
			steps[n] = st;
		n++;
		if (!peek(&j, ','))
			break;
		j.p++;
	}
	if (expect(&j, ']') || expect(&j, '}'))
		return -EINVAL;
	ws(&j);
	if (j.p != j.end)
		return fail(&j, "text after the document");
	return n;
}
