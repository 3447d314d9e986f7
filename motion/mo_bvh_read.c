/* SPDX-License-Identifier: MIT */
/* mo_bvh_read: the BVH reader, for what real files contain.
 *
 * One pass over a byte buffer (not NUL-terminated, so it can be fuzzed): the hierarchy
 * is read with an explicit stack (no recursion, so a deep file cannot overflow ours),
 * then one frame per line. Accepted: several ROOTs, 0..6 channels in any order on any
 * joint, End Sites, CRLF/LF/CR and mixed line endings, tabs, trailing spaces, names with
 * spaces, keywords in any case, "Frames:10" glued. Refused with the line number: bad or
 * missing tokens, a frame line with the wrong number of values, a Frames: count that
 * disagrees with the lines that follow (a short MOTION section is refused unless
 * allow_truncated), unknown channel names, NaN, inf, numbers out of range.
 * Numbers are parsed here, not by strtod, so the result does not depend on the locale;
 * the rare number outside the exact fast path goes to strtod_l in the C locale. */
#define _GNU_SOURCE /* strtod_l, newlocale */
#include "motion/motion.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "common/file.h"
#include "common/xalloc.h"

#define LOG_TAG "bvh"
#include "common/log.h"

#define MAX_DEPTH 1024
#define MAX_JOINTS 8192 /* real rigs have at most a few hundred; names are checked O(n^2) */
#define MAX_NAME 256

struct parser {
	const char *p, *end;
	int line;
	struct mo_error *err;
	locale_t c_locale;     /* created on first use by the slow number path */
	struct mo_motion *m;
};

static int fail(struct parser *ps, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int fail(struct parser *ps, const char *fmt, ...)
{
	va_list ap;

	if (ps->err) {
		ps->err->line = ps->line;
		va_start(ap, fmt);
		vsnprintf(ps->err->msg, sizeof(ps->err->msg), fmt, ap);
		va_end(ap);
	}
	return -EINVAL;
}

static inline bool is_space(char c)
{
	return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v';
}

/* Consumes one line break at p (LF, CRLF or a lone CR) if there is one. */
static inline bool eat_newline(struct parser *ps)
{
	if (ps->p < ps->end && *ps->p == '\n') {
		ps->p++;
		ps->line++;
		return true;
	}
	if (ps->p < ps->end && *ps->p == '\r') {
		ps->p++;
		if (ps->p < ps->end && *ps->p == '\n')
			ps->p++;
		ps->line++;
		return true;
	}
	return false;
}

static void skip_space(struct parser *ps)
{
	while (ps->p < ps->end && is_space(*ps->p))
		if (!eat_newline(ps))
			ps->p++;
}

/* Skips spaces and tabs but not line breaks. */
static inline void skip_blank(struct parser *ps)
{
	while (ps->p < ps->end && (*ps->p == ' ' || *ps->p == '\t' || *ps->p == '\f' || *ps->p == '\v'))
		ps->p++;
}

/* Next whitespace-delimited token (may span no line break). */
static bool next_token(struct parser *ps, const char **tok, size_t *len)
{
	skip_space(ps);
	if (ps->p >= ps->end)
		return false;
	*tok = ps->p;
	while (ps->p < ps->end && !is_space(*ps->p))
		ps->p++;
	*len = (size_t)(ps->p - *tok);
	return true;
}

static bool token_is(const char *tok, size_t len, const char *word)
{
	return strlen(word) == len && !strncasecmp(tok, word, len);
}

/* A token quoted for an error message: at most 32 printable bytes. */
static const char *quote(const char *tok, size_t len, char buf[48])
{
	size_t n = len < 32 ? len : 32;
	size_t i;

	for (i = 0; i < n; i++)
		buf[i] = (tok[i] >= 0x20 && tok[i] < 0x7f) ? tok[i] : '?';
	if (len > 32) {
		memcpy(buf + n, "...", 3);
		n += 3;
	}
	buf[n] = '\0';
	return buf;
}

static const double pow10_exact[23] = {
	1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11,
	1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

/* Parses a decimal number [+-]digits[.digits][(e|E)[+-]digits] occupying the whole
 * token. Returns 0, or -EINVAL for anything else (nan, inf, hex, overflow). */
static int parse_number(struct parser *ps, const char *s, size_t len, double *out)
{
	const char *p = s, *e = s + len;
	bool neg = false;
	uint64_t mant = 0;
	int digits = 0;          /* significant digits taken into mant */
	int drop = 0;            /* integer digits beyond 19 (scale up) */
	int frac = 0;            /* fraction digits taken into mant */
	bool any = false;
	long exp10 = 0;

	if (p < e && (*p == '+' || *p == '-'))
		neg = *p++ == '-';
	for (; p < e && *p >= '0' && *p <= '9'; p++) {
		any = true;
		if (digits < 19) {
			if (mant || *p != '0') {
				mant = mant * 10 + (uint64_t)(*p - '0');
				digits++;
			}
		} else {
			drop++;
		}
	}
	if (p < e && *p == '.') {
		for (p++; p < e && *p >= '0' && *p <= '9'; p++) {
			any = true;
			if (digits < 19) {
				if (mant || *p != '0')
					digits++;
				mant = mant * 10 + (uint64_t)(*p - '0');
				frac++;
			}
		}
	}
	if (!any)
		return -EINVAL;
	if (p < e && (*p == 'e' || *p == 'E')) {
		bool eneg = false;
		bool edig = false;

		p++;
		if (p < e && (*p == '+' || *p == '-'))
			eneg = *p++ == '-';
		for (; p < e && *p >= '0' && *p <= '9'; p++) {
			edig = true;
			if (exp10 < 100000)
				exp10 = exp10 * 10 + (*p - '0');
		}
		if (!edig)
			return -EINVAL;
		if (eneg)
			exp10 = -exp10;
	}
	if (p != e)
		return -EINVAL;
	exp10 += drop - frac;
	/* Clinger's fast path: both factors exact in a double, one correctly rounded op. */
	if (mant == 0) {
		*out = neg ? -0.0 : 0.0;
		return 0;
	}
	if (digits <= 15 && drop == 0 && exp10 >= -22 && exp10 <= 22) {
		double v = (double)mant;

		v = exp10 < 0 ? v / pow10_exact[-exp10] : v * pow10_exact[exp10];
		*out = neg ? -v : v;
		return 0;
	}
	{
		char buf[128];
		double v;

		if (len >= sizeof(buf))
			return -EINVAL;
		if (!ps->c_locale) {
			ps->c_locale = newlocale(LC_ALL_MASK, "C", (locale_t)0);
			if (!ps->c_locale)
				return -ENOMEM;
		}
		memcpy(buf, s, len);
		buf[len] = '\0';
		v = strtod_l(buf, NULL, ps->c_locale);
		if (!isfinite(v))
			return -EINVAL;
		*out = v;
		return 0;
	}
}

static int expect_number(struct parser *ps, const char *what, double *out)
{
	const char *tok;
	size_t len;
	char q[48];

	if (!next_token(ps, &tok, &len))
		return fail(ps, "unexpected end of file, expected %s", what);
	if (parse_number(ps, tok, len, out) < 0)
		return fail(ps, "expected %s, found '%s'", what, quote(tok, len, q));
	return 0;
}

/* The rest of the line, trimmed, as a joint name; a trailing '{' is left in place
 * for the caller (returned via *brace). */
static int read_name(struct parser *ps, const char *what, char name[MAX_NAME], bool *brace)
{
	const char *s, *e;
	size_t len;

	skip_blank(ps);
	s = ps->p;
	while (ps->p < ps->end && *ps->p != '\n' && *ps->p != '\r')
		ps->p++;
	e = ps->p;
	while (e > s && is_space(e[-1]))
		e--;
	*brace = false;
	if (e > s && e[-1] == '{') {
		*brace = true;
		e--;
		while (e > s && is_space(e[-1]))
			e--;
	}
	len = (size_t)(e - s);
	if (len == 0)
		return fail(ps, "%s has no name", what);
	if (len >= MAX_NAME)
		return fail(ps, "%s name longer than %d bytes", what, MAX_NAME - 1);
	for (size_t i = 0; i < len; i++)
		if (s[i] == '\0')
			return fail(ps, "%s name contains a NUL byte", what);
	memcpy(name, s, len);
	name[len] = '\0';
	return 0;
}

/* Makes name unique among the joints so far by appending _2, _3, ... */
static void unique_name(const struct mo_motion *m, char name[MAX_NAME])
{
	char base[MAX_NAME];
	char tmp[MAX_NAME + 16];

	if (mo_find_joint(m, name) < 0)
		return;
	/* base + "_" + at most 10 digits fits in MAX_NAME. */
	snprintf(base, sizeof(base), "%.*s", MAX_NAME - 12, name);
	for (int k = 2;; k++) {
		snprintf(tmp, sizeof(tmp), "%s_%d", base, k);
		if (mo_find_joint(m, tmp) < 0) {
			memcpy(name, tmp, strlen(tmp) + 1);
			return;
		}
	}
}

static int expect_word(struct parser *ps, const char *word, const char *context)
{
	const char *tok;
	size_t len;
	char q[48];

	if (!next_token(ps, &tok, &len))
		return fail(ps, "unexpected end of file, expected '%s' %s", word, context);
	if (!token_is(tok, len, word))
		return fail(ps, "expected '%s' %s, found '%s'", word, context, quote(tok, len, q));
	return 0;
}

static int read_offset(struct parser *ps, const char *joint, double offset[3])
{
	char ctx[MAX_NAME + 16];
	int err;

	snprintf(ctx, sizeof(ctx), "in %s", joint);
	err = expect_word(ps, "OFFSET", ctx);
	for (int k = 0; k < 3 && !err; k++)
		err = expect_number(ps, "an OFFSET value", &offset[k]);
	return err;
}

static int read_channels(struct parser *ps, const char *joint, uint8_t channels[6], int *n)
{
	const char *tok;
	size_t len;
	double count;
	unsigned seen = 0;
	char q[48];
	char ctx[MAX_NAME + 16];
	int err;

	snprintf(ctx, sizeof(ctx), "in %s", joint);
	err = expect_word(ps, "CHANNELS", ctx);
	if (err)
		return err;
	if (!next_token(ps, &tok, &len))
		return fail(ps, "unexpected end of file, expected the channel count of %s", joint);
	if (parse_number(ps, tok, len, &count) < 0 || count != floor(count) || count < 0 ||
	    count > MO_MAX_CHANNELS_PER_JOINT)
		return fail(ps, "expected a channel count 0..6 for %s, found '%s'", joint,
			    quote(tok, len, q));
	*n = (int)count;
	for (int i = 0; i < *n; i++) {
		int c;

		if (!next_token(ps, &tok, &len))
			return fail(ps, "unexpected end of file in the CHANNELS of %s", joint);
		c = mo_channel_parse(tok, len);
		if (c < 0)
			return fail(ps, "unknown channel '%s' in %s (expected Xposition..Zrotation)",
				    quote(tok, len, q), joint);
		if (seen & (1u << c))
			return fail(ps, "channel %s listed twice in %s", mo_channel_name(c), joint);
		seen |= 1u << c;
		channels[i] = (uint8_t)c;
	}
	return 0;
}

/* HIERARCHY up to (not including) MOTION. */
static int read_hierarchy(struct parser *ps)
{
	int stack[MAX_DEPTH];
	int depth = 0;
	const char *tok;
	size_t len;
	char name[MAX_NAME];
	char q[48];
	int err;

	err = expect_word(ps, "HIERARCHY", "at the start of the file");
	if (err)
		return err;
	for (;;) {
		bool is_root, is_joint, is_end, brace;
		double offset[3];
		uint8_t channels[6];
		int n_channels = 0;
		int parent = depth ? stack[depth - 1] : -1;
		int idx;

		if (!next_token(ps, &tok, &len)) {
			if (depth)
				return fail(ps, "unexpected end of file: %d joint(s) not closed with '}'", depth);
			return fail(ps, "unexpected end of file, expected MOTION");
		}
		if (token_is(tok, len, "}")) {
			if (!depth)
				return fail(ps, "'}' without a matching joint");
			depth--;
			continue;
		}
		if (token_is(tok, len, "MOTION")) {
			if (depth)
				return fail(ps, "MOTION inside joint %s (missing '}')",
					    ps->m->joints[stack[depth - 1]].name);
			if (ps->m->n_joints == 0)
				return fail(ps, "MOTION before any ROOT");
			return 0;
		}
		is_root = token_is(tok, len, "ROOT");
		is_joint = token_is(tok, len, "JOINT");
		is_end = token_is(tok, len, "End");
		if (!is_root && !is_joint && !is_end)
			return fail(ps, "expected ROOT, JOINT, End Site, '}' or MOTION, found '%s'",
				    quote(tok, len, q));
		if (is_root && depth)
			return fail(ps, "ROOT inside another joint (missing '}')");
		if ((is_joint || is_end) && !depth)
			return fail(ps, "%s outside any ROOT", is_joint ? "JOINT" : "End Site");
		if (depth && ps->m->joints[parent].end_site)
			return fail(ps, "an End Site cannot have children");
		if (ps->m->n_joints >= MAX_JOINTS)
			return fail(ps, "more than %d joints", MAX_JOINTS);
		if (is_end) {
			err = expect_word(ps, "Site", "after End");
			if (err)
				return err;
			snprintf(name, sizeof(name), "%.*s_End", MAX_NAME - 16, ps->m->joints[parent].name);
			brace = false;
		} else {
			err = read_name(ps, is_root ? "ROOT" : "JOINT", name, &brace);
			if (err)
				return err;
		}
		if (!brace) {
			err = expect_word(ps, "{", is_end ? "after End Site" : "after the joint name");
			if (err)
				return err;
		}
		err = read_offset(ps, is_end ? "End Site" : name, offset);
		if (err)
			return err;
		if (!is_end) {
			err = read_channels(ps, name, channels, &n_channels);
			if (err)
				return err;
		}
		if (depth >= MAX_DEPTH)
			return fail(ps, "joints nested deeper than %d", MAX_DEPTH);
		unique_name(ps->m, name);
		idx = mo_motion_add_joint(ps->m, name, parent, offset, channels, n_channels, is_end);
		stack[depth++] = idx;
	}
}

/* "Frames: N" and "Frame Time: T". */
static int read_motion_header(struct parser *ps, size_t *n_frames, double *frame_time)
{
	const char *tok;
	size_t len;
	double v;
	char q[48];

	if (!next_token(ps, &tok, &len))
		return fail(ps, "unexpected end of file, expected 'Frames:'");
	if (len > 7 && !strncasecmp(tok, "Frames:", 7)) {
		/* "Frames:10" */
		if (parse_number(ps, tok + 7, len - 7, &v) < 0)
			return fail(ps, "expected a frame count after 'Frames:', found '%s'", quote(tok, len, q));
	} else {
		if (!token_is(tok, len, "Frames:") && !token_is(tok, len, "Frames"))
			return fail(ps, "expected 'Frames:' after MOTION, found '%s'", quote(tok, len, q));
		if (token_is(tok, len, "Frames")) {
			if (expect_word(ps, ":", "after Frames"))
				return -EINVAL;
		}
		if (expect_number(ps, "a frame count", &v))
			return -EINVAL;
	}
	if (v < 0 || v != floor(v) || v > 1e9)
		return fail(ps, "frame count must be a whole number 0..1e9, found %g", v);
	*n_frames = (size_t)v;
	if (expect_word(ps, "Frame", "(Frame Time:)"))
		return -EINVAL;
	if (!next_token(ps, &tok, &len))
		return fail(ps, "unexpected end of file, expected 'Time:'");
	if (len > 5 && !strncasecmp(tok, "Time:", 5)) {
		if (parse_number(ps, tok + 5, len - 5, &v) < 0)
			return fail(ps, "expected a frame time after 'Time:', found '%s'", quote(tok, len, q));
	} else {
		if (!token_is(tok, len, "Time:"))
			return fail(ps, "expected 'Frame Time:', found 'Frame %s'", quote(tok, len, q));
		if (expect_number(ps, "a frame time in seconds", &v))
			return -EINVAL;
	}
	if (!(v > 0) || v > 3600)
		return fail(ps, "frame time must be a positive number of seconds, found %g", v);
	*frame_time = v;
	/* The frame lines start on the next line. */
	skip_blank(ps);
	if (ps->p < ps->end && !eat_newline(ps))
		return fail(ps, "unexpected text after the frame time");
	return 0;
}

/* Reads one frame line into vals (n values). Returns 1 for a frame, 0 for a blank line,
 * or -EINVAL. */
static int read_frame_line(struct parser *ps, double *vals, int n, size_t frame)
{
	int count = 0;
	const char *tok;
	size_t len;
	char q[48];

	for (;;) {
		skip_blank(ps);
		if (ps->p >= ps->end || *ps->p == '\n' || *ps->p == '\r')
			break;
		tok = ps->p;
		while (ps->p < ps->end && !is_space(*ps->p))
			ps->p++;
		len = (size_t)(ps->p - tok);
		if (count >= n) {
			/* count the rest of the line for the message */
			while (ps->p < ps->end && *ps->p != '\n' && *ps->p != '\r') {
				skip_blank(ps);
				if (ps->p < ps->end && *ps->p != '\n' && *ps->p != '\r') {
					count++;
					while (ps->p < ps->end && !is_space(*ps->p))
						ps->p++;
				}
			}
			return fail(ps, "frame %zu has %d values, expected %d (one per channel)",
				    frame, count + 1, n);
		}
		if (parse_number(ps, tok, len, &vals[count]) < 0)
			return fail(ps, "frame %zu, value %d: expected a finite number, found '%s'",
				    frame, count + 1, quote(tok, len, q));
		count++;
	}
	eat_newline(ps);
	if (count == 0)
		return 0;
	if (count != n) {
		ps->line--; /* report the frame's own line */
		return fail(ps, "frame %zu has %d values, expected %d (one per channel)", frame, count, n);
	}
	return 1;
}

static int read_frames(struct parser *ps, size_t n_frames, bool allow_truncated)
{
	struct mo_motion *m = ps->m;
	int n = m->n_channels;
	size_t cap = 0;
	size_t got = 0;
	int err;

	/* Channel-less skeletons have nothing on their frame lines. */
	if (n == 0) {
		mo_motion_set_frames(m, n_frames);
		return 0;
	}
	/* Trust the Frames: count only as far as the bytes left could hold it. */
	cap = (size_t)(ps->end - ps->p) / (2 * (size_t)n) + 1;
	if (cap > n_frames)
		cap = n_frames;
	m->values = xreallocarray(m->values, cap ? cap : 1, (size_t)n * sizeof(double));
	for (;;) {
		if (got == n_frames) {
			skip_space(ps);
			if (ps->p < ps->end)
				return fail(ps, "more frame lines than 'Frames: %zu' says", n_frames);
			break;
		}
		if (ps->p >= ps->end)
			break;
		if (got == cap) {
			cap = cap * 2 < n_frames ? cap * 2 : n_frames;
			m->values = xreallocarray(m->values, cap, (size_t)n * sizeof(double));
		}
		err = read_frame_line(ps, m->values + got * (size_t)n, n, got);
		if (err < 0)
			return err;
		if (err == 1)
			got++;
	}
	if (got < n_frames) {
		if (!allow_truncated)
			return fail(ps, "'Frames: %zu' but only %zu frame lines follow (truncated file?)",
				    n_frames, got);
		n_frames = got;
	}
	m->n_frames = n_frames;
	return 0;
}

/* With MO_POS_ADD, the file's position values are offsets plus channel; fold the
 * offset in so the in-memory meaning (replace) is the same for both readings. */
static void fold_offsets(struct mo_motion *m)
{
	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];

		for (int c = 0; c < j->n_channels; c++) {
			int axis = j->channels[c];

			if (axis > MO_ZPOS)
				continue;
			for (size_t f = 0; f < m->n_frames; f++)
				mo_frame(m, f)[j->first_channel + c] += j->offset[axis];
		}
	}
}

int mo_bvh_parse(const uint8_t *data, size_t len, const struct mo_bvh_options *opt,
		 struct mo_motion **out, struct mo_error *err)
{
	static const struct mo_bvh_options defaults = { MO_POS_REPLACE, false };
	struct parser ps = {
		.p = (const char *)data, .end = (const char *)data + len, .line = 1, .err = err,
	};
	size_t n_frames = 0;
	double frame_time = 0;
	int rc;

	if (!opt)
		opt = &defaults;
	if (err) {
		err->line = 0;
		err->msg[0] = '\0';
	}
	/* A UTF-8 byte order mark from some Windows exporters. */
	if (len >= 3 && !memcmp(data, "\xEF\xBB\xBF", 3))
		ps.p += 3;
	ps.m = mo_motion_create();
	rc = read_hierarchy(&ps);
	if (!rc)
		rc = read_motion_header(&ps, &n_frames, &frame_time);
	if (!rc) {
		ps.m->frame_time = frame_time;
		rc = read_frames(&ps, n_frames, opt->allow_truncated);
	}
	if (ps.c_locale)
		freelocale(ps.c_locale);
	if (rc) {
		mo_motion_destroy(ps.m);
		return rc;
	}
	if (opt->pos_mode == MO_POS_ADD)
		fold_offsets(ps.m);
	*out = ps.m;
	return 0;
}

int mo_bvh_read(const char *path, const struct mo_bvh_options *opt, struct mo_motion **out)
{
	struct mo_error e;
	uint8_t *data;
	size_t len;
	int err = file_read_all(path, &data, &len);

	if (err)
		return err;
	err = mo_bvh_parse(data, len, opt, out, &e);
	free(data);
	if (err) {
		if (e.line > 0)
			log_error("%s:%d: %s", path, e.line, e.msg);
		else
			log_error("%s: %s", path, e.msg);
	}
	return err;
}
