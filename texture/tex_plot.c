/* SPDX-License-Identifier: MIT */
/* tex_plot: the figures of chapter 5 for one run, as labelled line plots in SVG (text,
 * searchable) and PNG (cairo, for viewers and reports), drawn from one panel layout. */
#define LOG_TAG "texture"
#include "texture/tex_internal.h"

#include <cairo.h>
#include <errno.h>
#include <fontconfig/fontconfig.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/atomic_file.h"
#include "common/log.h"
#include "common/xalloc.h"

#define W 960.0
#define PANEL_H 210.0
#define LEFT 70.0
#define RIGHT 170.0    /* room for the legend */
#define TOP 40.0

struct series {
	const double *y;
	size_t n;
	double x0;             /* x of y[0] (frames) */
	const char *color;
	double width;
	const char *label;     /* NULL: not in the legend */
};

struct panel {
	const char *title, *ylabel;
	const struct series *s;
	int ns;
	const size_t *marks;   /* vertical lines at these x (fragment breaks) */
	size_t n_marks;
};

static void range(const struct panel *p, double *x0, double *x1, double *y0, double *y1)
{
	*x0 = INFINITY, *x1 = -INFINITY, *y0 = INFINITY, *y1 = -INFINITY;
	for (int i = 0; i < p->ns; i++) {
		const struct series *s = &p->s[i];

		*x0 = fmin(*x0, s->x0);
		*x1 = fmax(*x1, s->x0 + (double)s->n - 1);
		for (size_t k = 0; k < s->n; k++)
			*y0 = fmin(*y0, s->y[k]), *y1 = fmax(*y1, s->y[k]);
	}
	if (!(*y1 > *y0))
		*y0 -= 1, *y1 += 1;
	if (!(*x1 > *x0))
		*x1 = *x0 + 1;
}

static void draw_panel(FILE *fp, const struct panel *p, double top)
{
	double x0, x1, y0, y1, pw = W - LEFT - RIGHT, ph = PANEL_H - 45;
	double pad;

	range(p, &x0, &x1, &y0, &y1);
	pad = 0.05 * (y1 - y0);
	y0 -= pad, y1 += pad;
#define SX(x) (LEFT + ((x) - x0) / (x1 - x0) * pw)
#define SY(y) (top + ph - ((y) - y0) / (y1 - y0) * ph)
	fprintf(fp, "<text x='%g' y='%g' font-size='13' font-weight='bold'>%s</text>\n", LEFT,
		top - 8, p->title);
	fprintf(fp, "<rect x='%g' y='%g' width='%g' height='%g' fill='none' stroke='#888'/>\n",
		LEFT, top, pw, ph);
	for (int t = 0; t <= 4; t++) {   /* ticks and grid */
		double xv = x0 + (x1 - x0) * t / 4, yv = y0 + (y1 - y0) * t / 4;

		fprintf(fp, "<line x1='%.1f' y1='%.1f' x2='%.1f' y2='%.1f' stroke='#eee'/>\n",
			LEFT, SY(yv), LEFT + pw, SY(yv));
		fprintf(fp, "<text x='%.1f' y='%.1f' font-size='10' text-anchor='end'>%.3g</text>\n",
			LEFT - 4, SY(yv) + 3, yv);
		fprintf(fp, "<text x='%.1f' y='%.1f' font-size='10' text-anchor='middle'>%.0f</text>\n",
			SX(xv), top + ph + 13, xv);
	}
	fprintf(fp, "<text x='%.1f' y='%.1f' font-size='10' text-anchor='middle'>frame</text>\n",
		LEFT + pw / 2, top + ph + 26);
	fprintf(fp, "<text x='14' y='%.1f' font-size='10' transform='rotate(-90 14 %.1f)' "
		"text-anchor='middle'>%s</text>\n", top + ph / 2, top + ph / 2, p->ylabel);
	for (size_t i = 0; i < p->n_marks; i++)
		fprintf(fp, "<line x1='%.1f' y1='%.1f' x2='%.1f' y2='%.1f' stroke='#bbb' "
			"stroke-dasharray='3,3'/>\n", SX((double)p->marks[i]), top,
			SX((double)p->marks[i]), top + ph);
	for (int i = 0, legend = 0; i < p->ns; i++) {
		const struct series *s = &p->s[i];

		fprintf(fp, "<polyline fill='none' stroke='%s' stroke-width='%g' points='", s->color,
			s->width);
		for (size_t k = 0; k < s->n; k++)
			fprintf(fp, "%.1f,%.1f ", SX(s->x0 + (double)k), SY(s->y[k]));
		fputs("'/>\n", fp);
		if (s->label) {
			double ly = top + 12 + 15 * legend++;

			fprintf(fp, "<line x1='%.1f' y1='%.1f' x2='%.1f' y2='%.1f' stroke='%s' "
				"stroke-width='%g'/>\n", LEFT + pw + 10, ly, LEFT + pw + 30, ly,
				s->color, fmax(s->width, 1.5));
			fprintf(fp, "<text x='%.1f' y='%.1f' font-size='10'>%s</text>\n",
				LEFT + pw + 34, ly + 3, s->label);
		}
	}
#undef SX
#undef SY
}


/* "#rgb" or "#rrggbb" to cairo's 0..1 components. */
static void set_color(cairo_t *cr, const char *hex)
{
	unsigned v = (unsigned)strtoul(hex + 1, NULL, 16);
	double r, g, b;

	if (strlen(hex) == 4) {
		r = ((v >> 8) & 15) / 15.0, g = ((v >> 4) & 15) / 15.0, b = (v & 15) / 15.0;
	} else {
		r = ((v >> 16) & 255) / 255.0, g = ((v >> 8) & 255) / 255.0, b = (v & 255) / 255.0;
	}
	cairo_set_source_rgb(cr, r, g, b);
}

/* Text at (x, y) (baseline), anchored by align: 0 start, 0.5 middle, 1 end. */
static void text(cairo_t *cr, double x, double y, double size, bool bold, double align,
		 const char *s)
{
	cairo_text_extents_t te;

	cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL,
			       bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
	cairo_set_font_size(cr, size);
	cairo_text_extents(cr, s, &te);
	cairo_move_to(cr, x - align * te.x_advance, y);
	cairo_show_text(cr, s);
}

/* The same panel as draw_panel, through cairo. */
static void draw_panel_cairo(cairo_t *cr, const struct panel *p, double top)
{
	double x0, x1, y0, y1, pw = W - LEFT - RIGHT, ph = PANEL_H - 45;
	double pad, dash[1] = { 3 };
	char buf[32];

	range(p, &x0, &x1, &y0, &y1);
	pad = 0.05 * (y1 - y0);
	y0 -= pad, y1 += pad;
#define SX(x) (LEFT + ((x) - x0) / (x1 - x0) * pw)
#define SY(y) (top + ph - ((y) - y0) / (y1 - y0) * ph)
	set_color(cr, "#000");
	text(cr, LEFT, top - 8, 13, true, 0, p->title);
	cairo_set_line_width(cr, 1);
	for (int t = 0; t <= 4; t++) {
		double xv = x0 + (x1 - x0) * t / 4, yv = y0 + (y1 - y0) * t / 4;

		set_color(cr, "#eee");
		cairo_move_to(cr, LEFT, SY(yv));
		cairo_line_to(cr, LEFT + pw, SY(yv));
		cairo_stroke(cr);
		set_color(cr, "#000");
		snprintf(buf, sizeof(buf), "%.3g", yv);
		text(cr, LEFT - 4, SY(yv) + 3, 10, false, 1, buf);
		snprintf(buf, sizeof(buf), "%.0f", xv);
		text(cr, SX(xv), top + ph + 13, 10, false, 0.5, buf);
	}
	set_color(cr, "#888");
	cairo_rectangle(cr, LEFT, top, pw, ph);
	cairo_stroke(cr);
	set_color(cr, "#000");
	text(cr, LEFT + pw / 2, top + ph + 26, 10, false, 0.5, "frame");
	cairo_save(cr);
	cairo_translate(cr, 14, top + ph / 2);
	cairo_rotate(cr, -M_PI / 2);
	text(cr, 0, 0, 10, false, 0.5, p->ylabel);
	cairo_restore(cr);
	set_color(cr, "#bbb");
	cairo_set_dash(cr, dash, 1, 0);
	for (size_t i = 0; i < p->n_marks; i++) {
		cairo_move_to(cr, SX((double)p->marks[i]), top);
		cairo_line_to(cr, SX((double)p->marks[i]), top + ph);
	}
	cairo_stroke(cr);
	cairo_set_dash(cr, NULL, 0, 0);
	cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
	for (int i = 0, legend = 0; i < p->ns; i++) {
		const struct series *s = &p->s[i];

		set_color(cr, s->color);
		cairo_set_line_width(cr, s->width);
		for (size_t k = 0; k < s->n; k++)
			(k ? cairo_line_to : cairo_move_to)(cr, SX(s->x0 + (double)k), SY(s->y[k]));
		cairo_stroke(cr);
		if (s->label) {
			double ly = top + 12 + 15 * legend++;

			cairo_set_line_width(cr, fmax(s->width, 1.5));
			cairo_move_to(cr, LEFT + pw + 10, ly);
			cairo_line_to(cr, LEFT + pw + 30, ly);
			cairo_stroke(cr);
			set_color(cr, "#000");
			text(cr, LEFT + pw + 34, ly + 3, 10, false, 0, s->label);
		}
	}
#undef SX
#undef SY
}

static cairo_status_t png_sink(void *closure, const unsigned char *data, unsigned int len)
{
	return fwrite(data, 1, len, closure) == len ? CAIRO_STATUS_SUCCESS
						    : CAIRO_STATUS_WRITE_ERROR;
}

/* The figure as a PNG at path (the SVG's size in pixels, white background). */
static int write_png(const char *path, const char *title, const struct panel *panels, int n)
{
	int h = (int)(TOP + 10 + PANEL_H * n);
	cairo_surface_t *sf = cairo_image_surface_create(CAIRO_FORMAT_RGB24, (int)W, h);
	cairo_t *cr = cairo_create(sf);
	struct atomic_file af;
	cairo_status_t st;
	int err;

	cairo_set_source_rgb(cr, 1, 1, 1);
	cairo_paint(cr);
	cairo_set_source_rgb(cr, 0, 0, 0);
	text(cr, LEFT, 20, 15, false, 0, title);
	for (int i = 0; i < n; i++)
		draw_panel_cairo(cr, &panels[i], TOP + 20 + PANEL_H * i);
	st = cairo_status(cr);
	cairo_destroy(cr);
	if (st != CAIRO_STATUS_SUCCESS) {
		log_error("%s: drawing failed: %s", path, cairo_status_to_string(st));
		cairo_surface_destroy(sf);
		return -EIO;
	}
	err = atomic_file_open(&af, path);
	if (err) {
		cairo_surface_destroy(sf);
		return err;
	}
	st = cairo_surface_write_to_png_stream(sf, png_sink, af.fp);
	cairo_surface_destroy(sf);
	if (st != CAIRO_STATUS_SUCCESS || ferror(af.fp)) {
		log_error("%s: write failed: %s", path, cairo_status_to_string(st));
		atomic_file_abort(&af);
		return -EIO;
	}
	return atomic_file_commit(&af);
}

/* name is the file name without extension: NAME.svg and NAME.png. */
static int write_figure(const char *dir, const char *name, const char *title,
			const struct panel *panels, int n)
{
	struct atomic_file af;
	char path[4096];
	int err;

	snprintf(path, sizeof(path), "%s/%s.svg", dir, name);
	err = atomic_file_open(&af, path);
	if (err)
		return err;
	fprintf(af.fp, "<svg xmlns='http://www.w3.org/2000/svg' width='%g' height='%g' "
		"font-family='sans-serif'>\n<rect width='100%%' height='100%%' fill='white'/>\n",
		W, TOP + 10 + PANEL_H * n);
	fprintf(af.fp, "<text x='%g' y='20' font-size='15'>%s</text>\n", LEFT, title);
	for (int i = 0; i < n; i++)
		draw_panel(af.fp, &panels[i], TOP + 20 + PANEL_H * i);
	fputs("</svg>\n", af.fp);
	if (ferror(af.fp)) {
		log_error("%s: write failed", path);
		atomic_file_abort(&af);
		return -EIO;
	}
	err = atomic_file_commit(&af);
	if (err)
		return err;
	snprintf(path, sizeof(path), "%s/%s.png", dir, name);
	return write_png(path, title, panels, n);
}

static void label(const struct mo_motion *m, int ch, bool vec, char *buf, size_t len)
{
	int j = mo_channel_joint(m, ch);
	const char *c = mo_channel_name(m->joints[j].channels[ch - m->joints[j].first_channel]);

	if (vec)
		snprintf(buf, len, "%s rotation vector %c (deg)", m->joints[j].name, c[0]);
	else
		snprintf(buf, len, "%s.%s (deg)", m->joints[j].name, c);
}

/* Fig 5.5: bands 2..B of a curve, one panel each. */
static int fig_bands(const char *dir, const struct tex_result *r, const char *name,
		     const double *x, size_t n, int nb, const char *what)
{
	double *bands = xmalloc((size_t)nb * n * sizeof(double));
	double *scratch = xmalloc(2 * n * sizeof(double));
	struct panel p[TEX_MAX_BANDS];
	struct series s[TEX_MAX_BANDS];
	char titles[TEX_MAX_BANDS][96], fig[160];
	int np = 0, err;

	tex_pyramid(x, n, nb, bands, scratch);
	for (int b = 2; b <= nb; b++, np++) {
		bool chosen = b == r->o.match_band;

		s[np] = (struct series){ bands + (size_t)(b - 1) * n, n, 0, chosen ? "#d62728" : "#1f77b4",
					 chosen ? 1.8 : 1.0, chosen ? "match band" : NULL };
		snprintf(titles[np], sizeof(titles[np]), "band %d%s%s", b,
			 b == nb ? " (low-pass rest, the offset)" : "", chosen ? " - used for matching" : "");
		p[np] = (struct panel){ titles[np], "deg", &s[np], 1, NULL, 0 };
	}
	snprintf(fig, sizeof(fig), "Frequency bands (fig 5.5): %s, bands 2-%d (band 1 omitted)",
		 what, nb);
	err = write_figure(dir, name, fig, p, np);
	free(bands);
	free(scratch);
	return err;
}

static int plot_all(const struct tex_result *r, const struct tex_problem *pb, const char *dir)
{
	const struct mo_motion *s = pb->sketch;
	const struct curves *sk = &r->sk, *d0 = &r->data[0];
	int k = r->o.matches, synth = -1, tex = -1, err;
	char name[160], title[256];
	size_t m = r->m;

	if (!r->kept) {
		log_error("tex_plot: the run did not keep its analysis (keep_analysis)");
		return -EINVAL;
	}
	for (int ch = 0; ch < s->n_channels; ch++) {
		if (pb->role[ch] == TEX_SYNTHESIZED && synth < 0)
			synth = ch;
		if (pb->role[ch] == TEX_TEXTURED && tex < 0)
			tex = ch;
	}
	label(s, pb->match[0], false, name, sizeof(name));

	/* 5.5: bands of the first matching channel, sketch and data. */
	snprintf(title, sizeof(title), "sketch %s", name);
	err = fig_bands(dir, r, "bands-sketch", sk->match_raw, sk->n, sk->n_bands, title);
	if (!err) {
		snprintf(title, sizeof(title), "data take 1 %s", name);
		err = fig_bands(dir, r, "bands-data", d0->match_raw, d0->n, d0->n_bands, title);
	}
	if (err)
		return err;

	/* 5.6: the match band cut into fragments. */
	{
		struct series ss = { sk->match, sk->n, 0, "#1f77b4", 1.5, "sketch" };
		struct series ds = { d0->match, d0->n, 0, "#333", 1.0, "data take 1" };
		struct panel p[2] = {
			{ "sketch (keyframed)", "deg", &ss, 1, sk->b, sk->n_frags + 1 },
			{ "data (motion capture)", "deg", &ds, 1, d0->b, d0->n_frags + 1 },
		};

		snprintf(title, sizeof(title), "Fragments (fig 5.6): band %d of %s, cut where its "
			 "derivative changes sign", r->o.match_band, name);
		err = write_figure(dir, "fragments", title, p, 2);
		if (err)
			return err;
	}

	/* 5.8: one sketch fragment (the longest) against its K matches, resampled. */
	{
		size_t f = 0, len;
		struct series *ser = xcalloc((size_t)k + 1, sizeof(*ser));
		double *bufs;
		int ns = 0;

		for (size_t g = 1; g < m; g++)
			if (sk->b[g + 1] - sk->b[g] > sk->b[f + 1] - sk->b[f])
				f = g;
		len = sk->b[f + 1] - sk->b[f] + 1;
		bufs = xmalloc((size_t)k * len * sizeof(double));
		for (int rk = k - 1; rk >= 0; rk--) {
			const struct cand *c = &r->cands[f * k + rk];
			const struct curves *d;

			if (c->take < 0)
				continue;
			d = &r->data[c->take];
			tex_resample(d->match + d->b[c->frag], d->b[c->frag + 1] - d->b[c->frag] + 1,
				     bufs + (size_t)rk * len, len);
			ser[ns++] = (struct series){ bufs + (size_t)rk * len, len, (double)sk->b[f],
						     rk == 0 ? "#d62728" : "#999", rk == 0 ? 1.5 : 0.8,
						     rk == 0 ? "closest match" : rk == 1 ? "other matches" : NULL };
		}
		ser[ns++] = (struct series){ sk->match + sk->b[f], len, (double)sk->b[f], "#1f77b4",
					     2.5, "sketch fragment" };
		struct panel p = { "sketch fragment and its K matches, stretched to its length",
				   "deg", ser, ns, NULL, 0 };
		snprintf(title, sizeof(title), "Matching (fig 5.8): fragment %zu of %zu, band %d of %s, "
			 "K = %d", f + 1, m, r->o.match_band, name, k);
		err = write_figure(dir, "matches", title, &p, 1);
		free(ser);
		free(bufs);
		if (err)
			return err;
	}

	/* 5.9, 5.12-5.13: the first synthesized (else textured) channel's matches, path and
	 * joining. */
	int ch = synth >= 0 ? synth : tex;
	if (ch >= 0) {
		size_t n = sk->n, total = n + m;
		double *cand = xmalloc((size_t)k * total * sizeof(double));
		double *path = xmalloc(total * sizeof(double)), *joined = xmalloc(n * sizeof(double));
		bool *consec = xcalloc(m, sizeof(bool));
		struct series *ser = xcalloc((size_t)(k + 1) * m + 4, sizeof(*ser));
		int ns = 0;
		size_t off = 0;

		for (size_t f = 0; f < m; f++) {
			size_t len = sk->b[f + 1] - sk->b[f] + 1;

			for (int rk = 0; rk < k; rk++) {
				const struct cand *c = &r->cands[f * k + rk];
				const struct curves *d;

				if (c->take < 0)
					continue;
				d = &r->data[c->take];
				tex_resample(d->out[ch] + d->b[c->frag],
					     d->b[c->frag + 1] - d->b[c->frag] + 1,
					     cand + (size_t)rk * total + off, len);
				ser[ns++] = (struct series){ cand + (size_t)rk * total + off, len,
							     (double)sk->b[f], "#aaa", 0.7,
							     !f && !rk ? "K matches" : NULL };
				if (rk == r->paths[f])
					memcpy(path + off, cand + (size_t)rk * total + off,
					       len * sizeof(double));
			}
			if (f + 1 < m) {
				const struct cand *x = &r->cands[f * k + r->paths[f]];
				const struct cand *y = &r->cands[(f + 1) * k + r->paths[f + 1]];

				consec[f] = x->take == y->take && y->frag == x->frag + 1;
			}
			off += len;
		}
		off = 0;
		for (size_t f = 0; f < m; f++) {
			size_t len = sk->b[f + 1] - sk->b[f] + 1;

			ser[ns++] = (struct series){ path + off, len, (double)sk->b[f], "#d62728", 1.6,
						     !f ? "best path" : NULL };
			off += len;
		}
		label(s, ch, r->vec_joint[mo_channel_joint(s, ch)], name, sizeof(name));
		struct panel p = { "matched data fragments of this channel, and the path chosen",
				   name, ser, ns, sk->b, m + 1 };
		snprintf(title, sizeof(title), "Matches and path (fig 5.9): %s, %s", name,
			 pb->role[ch] == TEX_SYNTHESIZED ? "synthesized (bands 2..B)" : "texture bands");
		err = write_figure(dir, "path", title, &p, 1);

		tex_join(path, sk->b, m, consec, r->o.blend, joined);
		ns = 0;
		off = 0;
		for (size_t f = 0; f < m; f++) {
			size_t len = sk->b[f + 1] - sk->b[f] + 1;

			ser[ns++] = (struct series){ path + off, len, (double)sk->b[f],
						     consec[f > 0 ? f - 1 : 0] && f ? "#2ca02c" : "#d62728",
						     1.2, !f ? "fragments as matched" : NULL };
			off += len;
		}
		ser[ns++] = (struct series){ joined, n, 0, "#1f77b4", 1.6, "joined" };
		struct panel pj = { "before (red; green where consecutive in the data) and after joining",
				    name, ser, ns, sk->b, m + 1 };
		snprintf(title, sizeof(title), "Joining (fig 5.12-5.13): %s, blend N = %d", name,
			 r->o.blend);
		if (!err)
			err = write_figure(dir, "joining", title, &pj, 1);
		free(cand), free(path), free(joined), free(consec), free(ser);
		if (err)
			return err;
	}

	/* 5.10: texturing before and after, on the first textured channel. */
	if (tex >= 0) {
		size_t n = sk->n;
		int j = mo_channel_joint(s, tex);
		const double *before = sk->cols[j] + (size_t)(tex - s->joints[j].first_channel) * n;
		double *after = xmalloc(n * sizeof(double)), *bb = xmalloc(n * sizeof(double));
		double *ba = xmalloc(n * sizeof(double)), *scratch = xmalloc(2 * n * sizeof(double));
		double *frags = xmalloc((n + m) * sizeof(double));
		bool *consec = xcalloc(m, sizeof(bool));
		size_t off = 0;

		for (size_t f = 0; f < m; f++) {
			const struct cand *c = &r->cands[f * k + r->paths[f]];
			const struct curves *d = &r->data[c->take];
			size_t len = sk->b[f + 1] - sk->b[f] + 1;

			tex_resample(d->out[tex] + d->b[c->frag], d->b[c->frag + 1] - d->b[c->frag] + 1,
				     frags + off, len);
			off += len;
			if (f + 1 < m) {
				const struct cand *y = &r->cands[(f + 1) * k + r->paths[f + 1]];

				consec[f] = c->take == y->take && y->frag == c->frag + 1;
			}
		}
		tex_join(frags, sk->b, m, consec, r->o.blend, after);
		for (size_t i = 0; i < n; i++)
			after[i] += sk->out[tex][i];
		tex_band_range(before, n, sk->n_bands, r->o.texture_lo, r->o.texture_hi, bb, scratch);
		tex_band_range(after, n, sk->n_bands, r->o.texture_lo, r->o.texture_hi, ba, scratch);
		label(s, tex, r->vec_joint[j], name, sizeof(name));
		struct series s1[2] = { { before, n, 0, "#1f77b4", 1.6, "sketch" },
					{ after, n, 0, "#e377c2", 1.2, "textured" } };
		struct series s2[2] = { { bb, n, 0, "#1f77b4", 1.6, "sketch" },
					{ ba, n, 0, "#e377c2", 1.2, "textured" } };
		char t2[96];
		snprintf(t2, sizeof(t2), "bands %d-%d: the sketch's replaced by the data's",
			 r->o.texture_lo, r->o.texture_hi);
		struct panel p[2] = { { "the channel before and after texturing", name, s1, 2, NULL, 0 },
				      { t2, name, s2, 2, NULL, 0 } };
		snprintf(title, sizeof(title), "Texturing (fig 5.10): %s", name);
		err = write_figure(dir, "texturing", title, p, 2);
		free(after), free(bb), free(ba), free(scratch), free(frags), free(consec);
	}
	return err;
}

int tex_plot(const struct tex_result *r, const struct tex_problem *pb, const char *dir)
{
	int err = plot_all(r, pb, dir);

	/* cairo keeps its toy font faces and fontconfig its configuration in static data
	 * for the life of the process; every surface is gone by now and nothing else in the
	 * appliance uses either, so hand them back rather than leave them to LeakSanitizer
	 * (both initialize again if plotting comes again). */
	cairo_debug_reset_static_data();
	FcFini();
	return err;
}
