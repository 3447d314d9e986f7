/* SPDX-License-Identifier: MIT */
/* mo_bvh_write: the BVH writer, in the safe form Blender and three.js read identically.
 *
 * The safe form: one ROOT (several roots are put under a channel-less "Root"); every
 * rotating joint has exactly three rotation channels (one or two are padded with zero
 * angles about the missing axes, which changes nothing); position channels come first;
 * a joint with a position channel has OFFSET 0 on that axis, so "replace" and "add"
 * readers agree; every leaf has an End Site; names are unique printable ASCII with no
 * spaces; each keyword on its own line; "Frames: N" and "Frame Time: X" spelled so.
 * Values are printed with 6 decimals (half a micro-unit at most off, within the 1e-6
 * round-trip contract), offsets and the frame time with 10, by our own formatter: it is
 * locale-independent and much faster than printf. */
#include "motion/motion.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/atomic_file.h"
#include "common/xalloc.h"

#define LOG_TAG "bvh"
#include "common/log.h"

/* One joint as written. */
struct out_joint {
	char *name;
	int src;                 /* joint index in the motion, -1 for synthetic ones */
	int parent;              /* index into the out_joint array */
	bool end_site;
	double offset[3];
	int n_channels;
	uint8_t channels[6];
	int src_channel[6];      /* channel index in a frame of the motion, -1 = write 0 */
};

struct plan {
	struct out_joint *j;
	int n;
	int n_channels;          /* per written frame */
	int *children_start;     /* children as a CSR list, in order */
	int *children;
};

/* Printable ASCII without spaces or braces, non-empty. */
static char *safe_name(const char *name, int index)
{
	size_t len = strlen(name);
	char *s;

	if (len == 0) {
		s = xmalloc(24);
		snprintf(s, 24, "joint%d", index);
		return s;
	}
	s = xstrdup(name);
	for (size_t i = 0; i < len; i++)
		if ((unsigned char)s[i] <= ' ' || (unsigned char)s[i] >= 0x7f || s[i] == '{' || s[i] == '}')
			s[i] = '_';
	return s;
}

static bool name_taken(const struct plan *p, const char *name)
{
	for (int i = 0; i < p->n; i++)
		if (!strcmp(p->j[i].name, name))
			return true;
	return false;
}

static void unique(struct plan *p, struct out_joint *oj)
{
	size_t len;
	char *s;

	if (!name_taken(p, oj->name))
		return;
	len = strlen(oj->name) + 16;
	s = xmalloc(len);
	for (int k = 2;; k++) {
		snprintf(s, len, "%s_%d", oj->name, k);
		if (!name_taken(p, s))
			break;
	}
	free(oj->name);
	oj->name = s;
}

/* The next free entry; make_plan sizes the array for the worst case. */
static struct out_joint *push(struct plan *p, int cap)
{
	assert(p->n < cap);
	memset(&p->j[p->n], 0, sizeof(p->j[p->n]));
	return &p->j[p->n];
}

static void make_plan(const struct mo_motion *m, struct plan *p)
{
	int n_roots = 0;
	int cap;
	int *map;
	bool *has_child;
	int *count;

	for (int i = 0; i < m->n_joints; i++)
		n_roots += m->joints[i].parent < 0;
	/* a synthetic root + every joint + an End Site per leaf */
	cap = 1 + 2 * m->n_joints;
	p->j = xcalloc((size_t)cap, sizeof(*p->j));
	p->n = 0;
	p->n_channels = 0;
	map = xcalloc((size_t)m->n_joints + 1, sizeof(*map));
	has_child = xcalloc((size_t)m->n_joints + 1, sizeof(*has_child));
	for (int i = 0; i < m->n_joints; i++)
		if (m->joints[i].parent >= 0)
			has_child[m->joints[i].parent] = true;
	if (n_roots > 1) {
		struct out_joint *r = push(p, cap);

		r->name = xstrdup("Root");
		r->src = -1;
		r->parent = -1;
		p->n++;
	}
	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *sj = &m->joints[i];
		struct out_joint *oj = push(p, cap);
		int rot_axes[3];
		int n_rot = 0;
		bool has_rot[3] = { false, false, false };

		oj->name = safe_name(sj->name, i);
		oj->src = i;
		oj->parent = sj->parent >= 0 ? map[sj->parent] : (n_roots > 1 ? 0 : -1);
		oj->end_site = sj->end_site && !has_child[i];
		memcpy(oj->offset, sj->offset, sizeof(oj->offset));
		/* positions first, offset zeroed on their axes */
		for (int c = 0; c < sj->n_channels; c++) {
			int ch = sj->channels[c];

			if (ch <= MO_ZPOS) {
				oj->offset[ch] = 0;
				oj->channels[oj->n_channels] = (uint8_t)ch;
				oj->src_channel[oj->n_channels++] = sj->first_channel + c;
			} else {
				rot_axes[n_rot++] = c;
				has_rot[ch - MO_XROT] = true;
			}
		}
		for (int r = 0; r < n_rot; r++) {
			oj->channels[oj->n_channels] = sj->channels[rot_axes[r]];
			oj->src_channel[oj->n_channels++] = sj->first_channel + rot_axes[r];
		}
		/* Pad one or two rotations to three: zero angles about the missing axes,
		 * appended last (any position in the order is the same rotation at 0). */
		if (n_rot > 0 && n_rot < 3) {
			for (int a = 0; a < 3; a++) {
				if (has_rot[a])
					continue;
				oj->channels[oj->n_channels] = (uint8_t)(MO_XROT + a);
				oj->src_channel[oj->n_channels++] = -1;
			}
		}
		if (sj->end_site && has_child[i])
			log_warn("End Site %s has children; written as a joint", sj->name);
		unique(p, oj);
		map[i] = p->n++;
		p->n_channels += oj->n_channels;
	}
	/* An End Site under every leaf joint that lacks one. */
	{
		int n_before = p->n;
		bool *leaf = xcalloc((size_t)n_before + 1, sizeof(*leaf));

		for (int i = 0; i < n_before; i++)
			leaf[i] = !p->j[i].end_site;
		for (int i = 0; i < n_before; i++)
			if (p->j[i].parent >= 0)
				leaf[p->j[i].parent] = false;
		for (int i = 0; i < n_before; i++) {
			struct out_joint *e;
			size_t len;

			if (!leaf[i])
				continue;
			e = push(p, cap);
			len = strlen(p->j[i].name) + 8;
			e->name = xmalloc(len);
			snprintf(e->name, len, "%s_End", p->j[i].name);
			e->src = -1;
			e->parent = i;
			e->end_site = true;
			p->n++;
		}
		free(leaf);
	}
	/* children lists, in index order (file order of the source) */
	count = xcalloc((size_t)p->n + 1, sizeof(*count));
	p->children_start = xcalloc((size_t)p->n + 2, sizeof(int));
	p->children = xcalloc((size_t)p->n + 1, sizeof(int));
	for (int i = 0; i < p->n; i++)
		if (p->j[i].parent >= 0)
			count[p->j[i].parent]++;
	for (int i = 0; i < p->n; i++)
		p->children_start[i + 1] = p->children_start[i] + count[i];
	memset(count, 0, sizeof(int) * ((size_t)p->n + 1));
	for (int i = 0; i < p->n; i++) {
		int par = p->j[i].parent;

		if (par >= 0)
			p->children[p->children_start[par] + count[par]++] = i;
	}
	free(count);
	free(map);
	free(has_child);
}

static void free_plan(struct plan *p)
{
	for (int i = 0; i < p->n; i++)
		free(p->j[i].name);
	free(p->j);
	free(p->children_start);
	free(p->children);
}

/* Writes |v| < 1e15 with `decimals` digits after the point (trailing zeros trimmed,
 * no "-0"); larger values in exponent form. Returns the length. buf >= 48 bytes. */
static int format_fixed(char *buf, double v, int decimals)
{
	static const double scale[] = { 1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10 };
	static const uint64_t iscale[] = { 1, 10, 100, 1000, 10000, 100000, 1000000, 10000000,
					   100000000, 1000000000, 10000000000ULL };
	char tmp[32];
	char *p = buf;
	bool neg = v < 0;
	double a = fabs(v);
	uint64_t x, ip, fp;
	int n = 0;

	if (!(a * scale[decimals] < 9e15)) {
		/* rare: huge values; %.17e keeps them exact and is locale-proof for exponents
		 * only if the decimal point is '.', so print the mantissa digits ourselves */
		int e = (int)floor(log10(a));
		double mant = a / pow(10, e);

		if (mant >= 10) {
			mant /= 10;
			e++;
		}
		n = format_fixed(buf, neg ? -mant : mant, 10);
		n += snprintf(buf + n, 16, "e%d", e);
		return n;
	}
	x = (uint64_t)llround(a * scale[decimals]);
	ip = x / iscale[decimals];
	fp = x % iscale[decimals];
	if (neg && x != 0)
		*p++ = '-';
	do {
		tmp[n++] = (char)('0' + ip % 10);
		ip /= 10;
	} while (ip);
	while (n)
		*p++ = tmp[--n];
	if (fp) {
		int d = decimals;

		while (fp % 10 == 0) {
			fp /= 10;
			d--;
		}
		*p++ = '.';
		for (int k = d - 1; k >= 0; k--) {
			p[k] = (char)('0' + fp % 10);
			fp /= 10;
		}
		p += d;
	}
	*p = '\0';
	return (int)(p - buf);
}

struct out {
	char *buf;
	size_t len, cap;
};

static void out_reserve(struct out *o, size_t more)
{
	if (o->len + more <= o->cap)
		return;
	while (o->len + more > o->cap)
		o->cap = o->cap ? o->cap * 2 : 1 << 16;
	o->buf = xreallocarray(o->buf, o->cap, 1);
}

static void out_str(struct out *o, const char *s)
{
	size_t n = strlen(s);

	out_reserve(o, n);
	memcpy(o->buf + o->len, s, n);
	o->len += n;
}

static void out_tabs(struct out *o, int n)
{
	out_reserve(o, (size_t)n);
	memset(o->buf + o->len, '\t', (size_t)n);
	o->len += (size_t)n;
}

static void out_num(struct out *o, double v, int decimals)
{
	out_reserve(o, 64);
	o->len += (size_t)format_fixed(o->buf + o->len, v, decimals);
}

static void write_joint(struct out *o, const struct plan *p, int i, int depth)
{
	const struct out_joint *j = &p->j[i];

	out_tabs(o, depth);
	if (j->end_site)
		out_str(o, "End Site\n");
	else {
		out_str(o, j->parent < 0 ? "ROOT " : "JOINT ");
		out_str(o, j->name);
		out_str(o, "\n");
	}
	out_tabs(o, depth);
	out_str(o, "{\n");
	out_tabs(o, depth + 1);
	out_str(o, "OFFSET");
	for (int k = 0; k < 3; k++) {
		out_str(o, " ");
		out_num(o, j->offset[k], 10);
	}
	out_str(o, "\n");
	if (!j->end_site) {
		char n[8];

		out_tabs(o, depth + 1);
		snprintf(n, sizeof(n), "%d", j->n_channels);
		out_str(o, "CHANNELS ");
		out_str(o, n);
		for (int c = 0; c < j->n_channels; c++) {
			out_str(o, " ");
			out_str(o, mo_channel_name(j->channels[c]));
		}
		out_str(o, "\n");
	}
	/* Children are written by the caller's explicit stack, so deep rigs cannot
	 * overflow ours; this function only writes the joint's own lines. */
}

/* The hierarchy, depth first, with an explicit stack. */
static void write_hierarchy(struct out *o, const struct plan *p)
{
	int *stack = xcalloc((size_t)p->n + 1, sizeof(int));
	int *next_child = xcalloc((size_t)p->n + 1, sizeof(int));
	int depth = 0;

	out_str(o, "HIERARCHY\n");
	for (int r = 0; r < p->n; r++) {
		if (p->j[r].parent >= 0)
			continue;
		write_joint(o, p, r, 0);
		stack[depth++] = r;
		while (depth) {
			int top = stack[depth - 1];
			int k = p->children_start[top] + next_child[top];

			if (k < p->children_start[top + 1]) {
				int c = p->children[k];

				next_child[top]++;
				write_joint(o, p, c, depth);
				stack[depth++] = c;
			} else {
				depth--;
				out_tabs(o, depth);
				out_str(o, "}\n");
			}
		}
	}
	free(stack);
	free(next_child);
}

static int format_all(const struct mo_motion *m, struct out *o)
{
	struct plan p;
	char n[32];
	size_t values = m->n_frames * (size_t)m->n_channels;

	for (size_t i = 0; i < values; i++) {
		if (!isfinite(m->values[i])) {
			log_error("frame %zu, channel %zu is not a finite number; nothing written",
				  i / (size_t)m->n_channels, i % (size_t)m->n_channels);
			return -EINVAL;
		}
	}
	if (m->n_joints == 0) {
		log_error("a motion with no joints cannot be written as BVH");
		return -EINVAL;
	}
	make_plan(m, &p);
	write_hierarchy(o, &p);
	out_str(o, "MOTION\nFrames: ");
	snprintf(n, sizeof(n), "%zu", m->n_frames);
	out_str(o, n);
	out_str(o, "\nFrame Time: ");
	out_num(o, m->frame_time, 10);
	out_str(o, "\n");
	for (size_t f = 0; f < m->n_frames; f++) {
		const double *src = mo_frame(m, f);
		bool first = true;

		/* at most 24 bytes a value, plus separators */
		out_reserve(o, (size_t)p.n_channels * 26 + 2);
		for (int i = 0; i < p.n; i++) {
			const struct out_joint *j = &p.j[i];

			for (int c = 0; c < j->n_channels; c++) {
				double v = j->src_channel[c] >= 0 ? src[j->src_channel[c]] : 0.0;

				if (!first)
					o->buf[o->len++] = ' ';
				first = false;
				if (fabs(v) < 1e9)
					o->len += (size_t)format_fixed(o->buf + o->len, v, 6);
				else
					out_num(o, v, 6);
			}
		}
		o->buf[o->len++] = '\n';
	}
	free_plan(&p);
	return 0;
}

char *mo_bvh_format(const struct mo_motion *m, size_t *len)
{
	struct out o = { 0 };

	if (format_all(m, &o) < 0) {
		free(o.buf);
		return NULL;
	}
	out_reserve(&o, 1);
	o.buf[o.len] = '\0';
	if (len)
		*len = o.len;
	return o.buf;
}

int mo_bvh_write_stream(const struct mo_motion *m, void *file)
{
	size_t len;
	char *text = mo_bvh_format(m, &len);
	int err = 0;

	if (!text)
		return -EINVAL;
	if (fwrite(text, 1, len, (FILE *)file) != len)
		err = -EIO;
	free(text);
	return err;
}

int mo_bvh_write(const struct mo_motion *m, const char *path)
{
	struct atomic_file af;
	int err;

	err = atomic_file_open(&af, path);
	if (err)
		return err;
	err = mo_bvh_write_stream(m, af.fp);
	if (err) {
		if (err == -EIO)
			log_error("%s: write failed", path);
		atomic_file_abort(&af);
		return err;
	}
	return atomic_file_commit(&af);
}
