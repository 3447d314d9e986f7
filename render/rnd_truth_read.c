/* SPDX-License-Identifier: MIT */
/* rnd_truth_read: reads a ground-truth JSON back (for the tracker's and solver's tests).
 *
 * A small JSON parser builds a tree (objects keep their keys in order), then the fields
 * the measurements need are pulled out of it. Depth and size are bounded, so it can be
 * fuzzed; numbers are read with strtod in the C locale the files are written in. */
#define LOG_TAG "render"
#include "render/render.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/file.h"
#include "common/log.h"
#include "common/xalloc.h"

enum jtype { J_NULL, J_BOOL, J_NUM, J_STR, J_ARR, J_OBJ };

struct jval {
	enum jtype type;
	double num; /* J_NUM, J_BOOL (0/1) */
	char *str;  /* J_STR */
	int n;	    /* J_ARR, J_OBJ: children */
	struct jval *kids;
	char **keys; /* J_OBJ */
};

struct parser {
	const char *p, *end;
	char *err;
	size_t err_len;
	const char *start;
	int depth;
};

static int fail(struct parser *ps, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

static int fail(struct parser *ps, const char *fmt, ...)
{
	va_list ap;
	int n = snprintf(ps->err, ps->err_len, "byte %zu: ", (size_t)(ps->p - ps->start));

	va_start(ap, fmt);
	if (n >= 0 && (size_t)n < ps->err_len)
		vsnprintf(ps->err + n, ps->err_len - (size_t)n, fmt, ap);
	va_end(ap);
	return -EINVAL;
}

static void skip_ws(struct parser *ps)
{
	while (ps->p < ps->end &&
	       (*ps->p == ' ' || *ps->p == '\n' || *ps->p == '\r' || *ps->p == '\t'))
		ps->p++;
}

static void jfree(struct jval *v)
{
	if (v->type == J_STR)
		free(v->str);
	for (int i = 0; i < v->n; i++) {
		jfree(&v->kids[i]);
		if (v->keys)
			free(v->keys[i]);
	}
	free(v->kids);
	free(v->keys);
	memset(v, 0, sizeof(*v));
}

static int parse_string(struct parser *ps, char **out)
{
	size_t cap = 16, n = 0;
	char *s;

	if (ps->p >= ps->end || *ps->p != '"')
		return fail(ps, "expected a string");
	ps->p++;
	s = xmalloc(cap);
	while (ps->p < ps->end && *ps->p != '"') {
		char c = *ps->p++;

		if ((unsigned char)c < 0x20) {
			free(s);
			return fail(ps, "control character in a string");
		}
		if (c == '\\') {
			if (ps->p >= ps->end)
				break;
			c = *ps->p++;
			switch (c) {
			case 'n':
				c = '\n';
				break;
			case 't':
				c = '\t';
				break;
			case 'r':
				c = '\r';
				break;
			case 'b':
				c = '\b';
				break;
			case 'f':
				c = '\f';
				break;
			case 'u': {
				/* Only what the writer emits: \u00XX control characters. */
				unsigned v = 0;

				for (int i = 0; i < 4; i++) {
					char h = ps->p < ps->end ? *ps->p++ : 0;

					v = v * 16 +
					    (unsigned)(h >= '0' && h <= '9'   ? h - '0'
						       : h >= 'a' && h <= 'f' ? h - 'a' + 10
						       : h >= 'A' && h <= 'F' ? h - 'A' + 10
									      : 99);
				}
				if (v > 0x7f) {
					free(s);
					return fail(ps, "\\u escape beyond ASCII");
				}
				c = (char)v;
				break;
			}
			case '"':
			case '\\':
			case '/':
				break;
			default:
				free(s);
				return fail(ps, "bad escape '\\%c'", c);
			}
		}
		if (n + 2 > cap)
			s = xreallocarray(s, cap *= 2, 1);
		s[n++] = c;
	}
	if (ps->p >= ps->end) {
		free(s);
		return fail(ps, "unterminated string");
	}
	ps->p++;
	s[n] = 0;
	*out = s;
	return 0;
}

static int parse_value(struct parser *ps, struct jval *v);

static int parse_container(struct parser *ps, struct jval *v, bool obj)
{
	int cap = 0, err;

	v->type = obj ? J_OBJ : J_ARR;
	ps->p++;
	skip_ws(ps);
	if (ps->p < ps->end && *ps->p == (obj ? '}' : ']')) {
		ps->p++;
		return 0;
	}
	for (;;) {
		char *key = NULL;

		skip_ws(ps);
		if (obj) {
			err = parse_string(ps, &key);
			if (err < 0)
				return err;
			skip_ws(ps);
			if (ps->p >= ps->end || *ps->p != ':') {
				free(key);
				return fail(ps, "expected ':'");
			}
			ps->p++;
		}
		if (v->n == cap) {
			cap = cap ? 2 * cap : 4;
			v->kids = xreallocarray(v->kids, (size_t)cap, sizeof(*v->kids));
			if (obj)
				v->keys = xreallocarray(v->keys, (size_t)cap, sizeof(*v->keys));
		}
		memset(&v->kids[v->n], 0, sizeof(v->kids[0]));
		if (obj)
			v->keys[v->n] = key;
		v->n++;
		err = parse_value(ps, &v->kids[v->n - 1]);
		if (err < 0)
			return err;
		skip_ws(ps);
		if (ps->p < ps->end && *ps->p == ',') {
			ps->p++;
			continue;
		}
		if (ps->p < ps->end && *ps->p == (obj ? '}' : ']')) {
			ps->p++;
			return 0;
		}
		return fail(ps, "expected ',' or '%c'", obj ? '}' : ']');
	}
}

static int parse_value(struct parser *ps, struct jval *v)
{
	int err;

	skip_ws(ps);
	if (ps->p >= ps->end)
		return fail(ps, "unexpected end");
	if (++ps->depth > 32)
		return fail(ps, "nested too deeply");
	switch (*ps->p) {
	case '{':
	case '[':
		err = parse_container(ps, v, *ps->p == '{');
		break;
	case '"':
		v->type = J_STR;
		err = parse_string(ps, &v->str);
		break;
	default: {
		static const struct {
			const char *word;
			enum jtype type;
			double num;
		} words[] = {{"null", J_NULL, 0}, {"true", J_BOOL, 1}, {"false", J_BOOL, 0}};
		char buf[64], *endp;
		size_t n = 0;

		for (size_t i = 0; i < 3; i++) {
			size_t wl = strlen(words[i].word);

			if ((size_t)(ps->end - ps->p) >= wl && !memcmp(ps->p, words[i].word, wl)) {
				v->type = words[i].type;
				v->num = words[i].num;
				ps->p += wl;
				ps->depth--;
				return 0;
			}
		}
		while (ps->p + n < ps->end && n + 1 < sizeof(buf) && ps->p[n] &&
		       strchr("+-.0123456789eE", ps->p[n]))
			n++;
		memcpy(buf, ps->p, n);
		buf[n] = 0;
		v->num = strtod(buf, &endp);
		if (n == 0 || *endp)
			return fail(ps, "expected a value");
		v->type = J_NUM;
		ps->p += n;
		err = 0;
	}
	}
	ps->depth--;
	return err;
}

static const struct jval *get(const struct jval *obj, const char *key)
{
	if (!obj || obj->type != J_OBJ)
		return NULL;
	for (int i = 0; i < obj->n; i++)
		if (!strcmp(obj->keys[i], key))
			return &obj->kids[i];
	return NULL;
}

static bool num_of(const struct jval *v, double *out)
{
	if (!v || v->type != J_NUM)
		return false;
	*out = v->num;
	return true;
}

/* An array of exactly n numbers (null entries become NaN if allow_null). */
static bool nums_of(const struct jval *v, int n, double *out, bool allow_null)
{
	if (!v || v->type != J_ARR || v->n != n)
		return false;
	for (int i = 0; i < n; i++) {
		if (v->kids[i].type == J_NUM)
			out[i] = v->kids[i].num;
		else if (allow_null && v->kids[i].type == J_NULL)
			out[i] = NAN;
		else
			return false;
	}
	return true;
}

static int extract(const struct jval *root, struct rnd_truth *t, char *err, size_t err_len)
{
	const struct jval *cam = get(root, "camera"), *joints = get(root, "joints");
	const struct jval *frames = get(root, "frames"), *video = get(root, "video"), *model;
	double v;
	size_t nj;

#define BAD(...)                                                                                   \
	do {                                                                                       \
		snprintf(err, err_len, __VA_ARGS__);                                               \
		return -EINVAL;                                                                    \
	} while (0)

	if (!get(root, "format") || get(root, "format")->type != J_STR ||
	    strcmp(get(root, "format")->str, "mocap-render-truth"))
		BAD("not a mocap-render-truth file");
	if (!num_of(get(root, "version"), &v) || v != 1)
		BAD("unsupported version");
	model = get(cam, "model");
	if (!model || model->type != J_STR)
		BAD("camera: no model");
	if (!strcmp(model->str, "scaled_orthographic"))
		t->camera.proj = RND_ORTHO;
	else if (!strcmp(model->str, "perspective"))
		t->camera.proj = RND_PERSP;
	else
		BAD("camera: unknown model '%s'", model->str);
	{
		double wh[2], pp[2];

		if (!num_of(get(cam, "width"), &wh[0]) || !num_of(get(cam, "height"), &wh[1]) ||
		    !(wh[0] >= 1 && wh[0] <= 16384 && wh[1] >= 1 && wh[1] <= 16384))
			BAD("camera: bad width/height");
		t->camera.width = (unsigned)wh[0];
		t->camera.height = (unsigned)wh[1];
		if (!nums_of(get(cam, "R"), 9, t->camera.r, false) ||
		    !nums_of(get(cam, "position"), 3, t->camera.pos, false) ||
		    !nums_of(get(cam, "principal_px"), 2, pp, false))
			BAD("camera: R, position or principal_px missing");
		t->camera.cx = pp[0];
		t->camera.cy = pp[1];
		if (t->camera.proj == RND_PERSP
			? !num_of(get(cam, "focal_px"), &t->camera.focal_px)
			: !num_of(get(cam, "scale_px"), &t->camera.scale_px))
			BAD("camera: no focal_px/scale_px");
	}
	if (!num_of(get(video, "frame_time"), &t->frame_time))
		BAD("video: no frame_time");
	if (!joints || joints->type != J_ARR || joints->n < 1)
		BAD("no joints");
	if (!frames || frames->type != J_ARR)
		BAD("no frames");
	nj = (size_t)joints->n;
	t->n_joints = joints->n;
	t->names = xcalloc(nj, sizeof(char *));
	t->parent = xcalloc(nj, sizeof(int));
	for (int j = 0; j < joints->n; j++) {
		const struct jval *name = get(&joints->kids[j], "name");
		double p;

		if (!name || name->type != J_STR || !num_of(get(&joints->kids[j], "parent"), &p) ||
		    !(p >= -1 && p < j))
			BAD("joint %d: bad name or parent", j);
		t->names[j] = xstrdup(name->str);
		t->parent[j] = (int)p;
	}
	t->n_frames = (size_t)frames->n;
	t->n_channels = -1;
	t->source_frame = xcalloc(t->n_frames + 1, sizeof(size_t));
	t->time = xcalloc(t->n_frames + 1, sizeof(double));
	t->uv = xcalloc(t->n_frames * nj * 2 + 1, sizeof(double));
	t->xyz = xcalloc(t->n_frames * nj * 3 + 1, sizeof(double));
	t->visible = xcalloc(t->n_frames * nj + 1, 1);
	for (size_t f = 0; f < t->n_frames; f++) {
		const struct jval *fr = &frames->kids[f], *uv = get(fr, "uv"),
				  *xyz = get(fr, "xyz");
		const struct jval *vis = get(fr, "visible"), *ch = get(fr, "channels");
		double sf;

		if (!num_of(get(fr, "source_frame"), &sf) || !(sf >= 0) ||
		    !num_of(get(fr, "time"), &t->time[f]))
			BAD("frame %zu: no source_frame/time", f);
		t->source_frame[f] = (size_t)sf;
		if (!uv || uv->type != J_ARR || uv->n != (int)nj || !xyz || xyz->type != J_ARR ||
		    xyz->n != (int)nj || !vis || vis->type != J_ARR || vis->n != (int)nj || !ch ||
		    ch->type != J_ARR)
			BAD("frame %zu: uv, xyz, visible or channels missing or not one per joint",
			    f);
		for (size_t j = 0; j < nj; j++) {
			double *u = t->uv + (f * nj + j) * 2;

			if (uv->kids[j].type == J_NULL)
				u[0] = u[1] = NAN;
			else if (!nums_of(&uv->kids[j], 2, u, false))
				BAD("frame %zu joint %zu: bad uv", f, j);
			if (!nums_of(&xyz->kids[j], 3, t->xyz + (f * nj + j) * 3, true))
				BAD("frame %zu joint %zu: bad xyz", f, j);
			if (vis->kids[j].type != J_NUM)
				BAD("frame %zu joint %zu: bad visible", f, j);
			t->visible[f * nj + j] = vis->kids[j].num != 0;
		}
		if (t->n_channels < 0) {
			t->n_channels = ch->n;
			t->channels = xcalloc(t->n_frames * (size_t)ch->n + 1, sizeof(double));
		}
		if (!nums_of(ch, t->n_channels, t->channels + f * (size_t)t->n_channels, true))
			BAD("frame %zu: channels not %d numbers", f, t->n_channels);
	}
	if (t->n_channels < 0)
		t->n_channels = 0;
	return 0;
#undef BAD
}

int rnd_truth_parse(const uint8_t *data, size_t len, struct rnd_truth **out, char *err,
		    size_t err_len)
{
	struct parser ps = {
	    (const char *)data, (const char *)data + len, err, err_len, (const char *)data, 0};
	struct jval root = {0};
	struct rnd_truth *t;
	int rc;

	*out = NULL;
	rc = parse_value(&ps, &root);
	if (rc == 0) {
		skip_ws(&ps);
		if (ps.p != ps.end)
			rc = fail(&ps, "trailing data");
	}
	if (rc < 0) {
		jfree(&root);
		return rc;
	}
	t = xcalloc(1, sizeof(*t));
	rc = extract(&root, t, err, err_len);
	jfree(&root);
	if (rc < 0) {
		rnd_truth_destroy(t);
		return rc;
	}
	*out = t;
	return 0;
}

int rnd_truth_read(const char *path, struct rnd_truth **out)
{
	uint8_t *data;
	size_t len;
	char err[200];
	int rc = file_read_all(path, &data, &len);

	*out = NULL;
	if (rc < 0)
		return rc;
	rc = rnd_truth_parse(data, len, out, err, sizeof(err));
	if (rc < 0)
		log_error("%s: %s", path, err);
	free(data);
	return rc;
}

void rnd_truth_destroy(struct rnd_truth *t)
{
	if (!t)
		return;
	for (int j = 0; t->names && j < t->n_joints; j++)
		free(t->names[j]);
	free(t->names);
	free(t->parent);
	free(t->source_frame);
	free(t->time);
	free(t->uv);
	free(t->xyz);
	free(t->visible);
	free(t->channels);
	free(t);
}
