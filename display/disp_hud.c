/* SPDX-License-Identifier: MIT */
/* disp_hud: the 2D layer: figure names, legend, timeline and help over the 3D view, and the
 * live view's camera panel, tracker overlay and status line. Sizes follow the window
 * height so text stays readable from a few metres on a kiosk and the layout survives any
 * resize. */
#include "display/disp_private.h"

#include <stdio.h>
#include <string.h>

static const float white[4] = { 0.96f, 0.97f, 1.0f, 1 };
static const float dim[4] = { 0.70f, 0.73f, 0.80f, 1 };
static const float panel[4] = { 0.04f, 0.045f, 0.06f, 0.72f };
static const float shadow[4] = { 0, 0, 0, 0.75f };

float hud_unit(const struct disp_view *v)
{
	float u = fminf((float)v->h / 720.0f, (float)v->w / 1100.0f);
	return u < 0.75f ? 0.75f : u;
}

static float text_sh(struct batch2d *b, float x, float y, float size, const float rgba[4],
		     const char *s)
{
	float o = fmaxf(1.0f, size / 14.0f);

	batch_text(b, x + o, y + o, size, shadow, s);
	return batch_text(b, x, y, size, rgba, s);
}

static void lighten(const float rgb[3], float k, float out[4])
{
	for (int i = 0; i < 3; i++)
		out[i] = rgb[i] + (1 - rgb[i]) * k;
	out[3] = 1;
}

void hud_timeline_rect(const struct disp_view *v, float r[4])
{
	float u = hud_unit(v);

	r[0] = 70 * u;                       /* x0 */
	r[1] = (float)v->h - 38 * u;         /* y centre */
	r[2] = (float)v->w - 300 * u;        /* x1 */
	r[3] = 30 * u;                       /* hit height */
	if (r[2] < r[0] + 40)
		r[2] = r[0] + 40;
}

/* Names over the figures' heads, pushed down below the legend and off each other. */
static void draw_labels(struct disp_view *v, float u, const float legend[4])
{
	struct batch2d *b = v->batch;
	float size = 25 * u, rects[17][4];
	int n_rects = 1;

	memcpy(rects[0], legend, sizeof(rects[0]));
	for (int i = 0; i < v->n_fig && n_rects < 17; i++) {
		const struct figure *f = &v->fig[i];
		float top = -1e9f, px[2], d, c[4];
		struct vec3 at = v3(0, 0, 0);
		if (!f->valid)
			continue;
		for (int j = 0; j < f->m->n_joints; j++)
			if (f->joint_r[j] > 0 && f->pos[j].y > top)
				top = f->pos[j].y, at = f->pos[j];
		at.y = top + 0.32f;
		if (view_project(v, at, px, &d) < 0)
			continue;
		float w = batch_text_width(b, size, f->name), pad = 10 * u;
		float x = px[0] - w / 2, y = px[1];
		if (x < pad)
			x = pad;
		if (x + w + pad > (float)v->w)
			x = (float)v->w - w - pad;
		if (y - size < 6 * u)
			y = size + 6 * u;   /* a tall jump must not lift the name off the screen */
		/* Box is [x - pad, y - size] .. [x + w + pad, y + 0.35 size]. */
		for (int moved = 1, guard = 0; moved && guard < 32; guard++) {
			moved = 0;
			for (int k = 0; k < n_rects; k++)
				if (x - pad < rects[k][2] && x + w + pad > rects[k][0] &&
				    y - size < rects[k][3] && y + size * 0.35f > rects[k][1]) {
					y = rects[k][3] + size + 4 * u;
					moved = 1;
				}
		}
		rects[n_rects][0] = x - pad, rects[n_rects][1] = y - size;
		rects[n_rects][2] = x + w + pad, rects[n_rects][3] = y + size * 0.35f;
		n_rects++;
		lighten(f->rgb, 0.35f, c);
		batch_rect(b, x - pad, y - size, w + 2 * pad, size * 1.35f, panel);
		batch_rect(b, x - pad, y + size * 0.35f - 3 * u, w + 2 * pad, 3 * u, c);
		batch_text(b, x, y, size, c, f->name);
	}
}

static void draw_legend(struct disp_view *v, float u, float rect[4])
{
	struct batch2d *b = v->batch;
	float size = 22 * u, line = 34 * u, x = 18 * u, y = 16 * u;
	char buf[128];
	float wmax = 0;

	for (int i = 0; i < v->n_fig; i++) {
		const struct figure *f = &v->fig[i];
		snprintf(buf, sizeof(buf), "%s   %zu/%zu", f->name, f->frame,
			 f->m->n_frames ? f->m->n_frames - 1 : 0);
		float w = batch_text_width(b, size, buf);
		if (w > wmax)
			wmax = w;
	}
	rect[0] = rect[1] = rect[2] = rect[3] = 0;
	if (!v->n_fig)
		return;
	rect[0] = x - 8 * u, rect[1] = y - 6 * u;
	rect[2] = rect[0] + wmax + 54 * u, rect[3] = rect[1] + line * (float)v->n_fig + 12 * u;
	batch_rect(b, rect[0], rect[1], rect[2] - rect[0], rect[3] - rect[1], panel);
	for (int i = 0; i < v->n_fig; i++) {
		const struct figure *f = &v->fig[i];
		float c[4], by = y + line * (float)i + line * 0.5f;
		lighten(f->rgb, 0.1f, c);
		batch_disc(b, x + 10 * u, by, 8 * u, c);
		float tx = x + 28 * u;
		tx += batch_text(b, tx, by + size * 0.36f, size, white, f->name);
		snprintf(buf, sizeof(buf), "   %zu/%zu", f->frame,
			 f->m->n_frames ? f->m->n_frames - 1 : 0);
		batch_text(b, tx, by + size * 0.36f, size, dim, buf);
	}
}

static void draw_timeline(struct disp_view *v, float u)
{
	struct batch2d *b = v->batch;
	float r[4], size = 24 * u;
	char buf[96];

	hud_timeline_rect(v, r);
	float panel_h = 76 * u, py = (float)v->h - panel_h;
	batch_rect(b, 0, py, (float)v->w, panel_h, panel);

	/* Play/pause symbol. */
	float cx = 34 * u, cy = r[1], s = 12 * u;
	if (v->playing) {
		batch_rect(b, cx - s, cy - s, s * 0.7f, 2 * s, white);
		batch_rect(b, cx + s * 0.3f, cy - s, s * 0.7f, 2 * s, white);
	} else {
		batch_line(b, cx - s * 0.7f, cy - s, cx - s * 0.7f, cy + s, 2, white);
		for (int k = 0; k < 8; k++) {  /* a filled triangle from thin strips */
			float t = (float)k / 8, t1 = (float)(k + 1) / 8;
			batch_rect(b, cx - s * 0.7f + t * 1.9f * s, cy - s * (1 - t),
				   (t1 - t) * 1.9f * s + 0.5f, 2 * s * (1 - t), white);
		}
	}

	/* Track, one tick per second, progress in the first figure's colour. */
	float x0 = r[0], x1 = r[2], th = 6 * u;
	float frac = v->duration > 0 ? (float)(v->time / v->duration) : 0;
	if (frac > 1)
		frac = 1;
	float c[4];
	lighten(v->n_fig ? v->fig[0].rgb : white, 0.1f, c);
	batch_rect(b, x0, cy - th / 2, x1 - x0, th, (const float[4]){ 0.3f, 0.32f, 0.38f, 1 });
	for (int k = 1; v->duration > 0 && k < (int)v->duration + 1 && k < 600; k++) {
		float tx = x0 + (x1 - x0) * (float)(k / v->duration);
		batch_rect(b, tx - 1, cy + th, 2, 5 * u, (const float[4]){ 0.45f, 0.47f, 0.55f, 1 });
	}
	batch_rect(b, x0, cy - th / 2, (x1 - x0) * frac, th, c);
	batch_disc(b, x0 + (x1 - x0) * frac, cy, 11 * u, white);
	batch_disc(b, x0 + (x1 - x0) * frac, cy, 7 * u, c);

	size_t n = view_frame_count(v);
	size_t fr = v->n_fig ? v->fig[0].frame : 0;
	snprintf(buf, sizeof(buf), "frame %zu / %zu", n ? fr : 0, n ? n - 1 : 0);
	batch_text(b, x1 + 24 * u, cy + size * 0.15f, size, white, buf);
	snprintf(buf, sizeof(buf), "%.2f / %.2f s   %gx%s", v->time, v->duration, v->speed,
		 v->loop ? "   loop" : "");
	batch_text(b, x1 + 24 * u, cy + size * 1.05f, 17 * u, dim, buf);
}

static void draw_help(struct disp_view *v, float u)
{
	static const char *const lines[] = {
		"Space   play / pause",        "Left/Right   step a frame",
		"Up/Down   speed x2 / x0.5",   "Home/End   first / last frame",
		"L   loop on / off",           "O   overlay / side by side",
		"drag   orbit      scroll   zoom", "R   reset camera",
		"F   full screen",             "click timeline   seek",
		"Q / Esc   quit",
	};
	struct batch2d *b = v->batch;
	int n = (int)(sizeof(lines) / sizeof(lines[0]));
	float size = 24 * u, line = 36 * u, w = 520 * u, h = line * (float)n + 70 * u;
	float x = ((float)v->w - w) / 2, y = ((float)v->h - h) / 2;

	batch_rect(b, x, y, w, h, (const float[4]){ 0.03f, 0.035f, 0.05f, 0.88f });
	text_sh(b, x + 30 * u, y + 44 * u, 28 * u, white, "Keys");
	for (int i = 0; i < n; i++)
		batch_text(b, x + 30 * u, y + 84 * u + line * (float)i, size, dim, lines[i]);
}

void hud_draw_3d(struct disp_view *v)
{
	float u = hud_unit(v);
	struct batch2d *b = v->batch;

	batch_begin(b, v->w, v->h);
	/* The legend's width decides where labels must keep clear of it. */
	float legend[4];
	draw_legend(v, u, legend);
	draw_labels(v, u, legend);
	draw_timeline(v, u);
	if (v->help)
		draw_help(v, u);
	else
		text_sh(b, (float)v->w - 110 * u, 36 * u, 19 * u, dim, "H  help");
	batch_flush(b);
}

/* ---- live view ------------------------------------------------------------------------- */

/* Red (lost) through yellow to green (well tracked). */
static void quality_color(float q, float out[4])
{
	q = q < 0 ? 0 : q > 1 ? 1 : q;
	if (q < 0.5f) {
		out[0] = 0.95f, out[1] = 0.25f + 1.3f * q, out[2] = 0.2f;
	} else {
		out[0] = 0.95f - 1.5f * (q - 0.5f), out[1] = 0.9f, out[2] = 0.25f;
	}
	out[3] = 1;
}

static void state_color(enum disp_state s, float out[4])
{
	static const float c[][3] = {
		{ 0.45f, 0.48f, 0.55f }, { 0.95f, 0.65f, 0.15f }, { 0.92f, 0.18f, 0.20f },
		{ 0.25f, 0.55f, 0.95f }, { 0.65f, 0.35f, 0.92f },
	};
	int i = (int)s >= 0 && (int)s < 5 ? (int)s : 0;
	memcpy(out, c[i], sizeof(c[i]));
	out[3] = 1;
}

static void draw_status(struct disp_view *v, const struct disp_status *st, float u)
{
	struct batch2d *b = v->batch;
	struct disp_live_stats stats;
	float size = 22 * u, bar_h = 62 * u, x = 16 * u, cy = bar_h / 2 + size * 0.36f;
	float c[4];
	char buf[160];

	disp_live_get_stats(v->cfg.live, &stats);
	batch_rect(b, 0, 0, (float)v->w, bar_h, panel);
	state_color(st->state, c);
	const char *name = disp_state_name(st->state);
	float pw = batch_text_width(b, size, name) + 40 * u;
	batch_rect(b, x, 10 * u, pw + (st->state == DISP_RECORDING ? 22 * u : 0), bar_h - 20 * u, c);
	float tx = x + 20 * u;
	if (st->state == DISP_RECORDING) {
		batch_disc(b, tx + 6 * u, bar_h / 2, 8 * u, white);
		tx += 22 * u;
	}
	batch_text(b, tx, cy, size, white, name);
	x += pw + (st->state == DISP_RECORDING ? 22 * u : 0) + 24 * u;

	int mins = (int)(st->take_s / 60);
	snprintf(buf, sizeof(buf), "%s  %d:%04.1f", st->take[0] ? st->take : "no take", mins,
		 st->take_s - 60.0 * mins);
	x += text_sh(b, x, cy, size, white, buf) + 26 * u;
	snprintf(buf, sizeof(buf), "%.1f fps  dropped %llu", stats.fps,
		 (unsigned long long)stats.dropped);
	x += text_sh(b, x, cy, size, dim, buf) + 26 * u;
	if (st->quality >= 0) {
		float q[4];
		quality_color((float)st->quality, q);
		x += batch_text(b, x, cy, size, dim, "track ") + 4 * u;
		batch_rect(b, x, bar_h / 2 - 8 * u, 80 * u, 16 * u,
			   (const float[4]){ 0.25f, 0.26f, 0.3f, 1 });
		batch_rect(b, x, bar_h / 2 - 8 * u, 80 * u * (float)fmin(st->quality, 1.0), 16 * u, q);
		x += 90 * u;
		snprintf(buf, sizeof(buf), "%d%%", (int)lround(st->quality * 100));
		x += batch_text(b, x, cy, size, q, buf) + 26 * u;
	}
	if (st->n_results > 0) {
		snprintf(buf, sizeof(buf), "result %d/%d", st->result + 1, st->n_results);
		batch_text(b, x, cy, size, white, buf);
	}
	/* Key hints and the message line at the bottom. */
	float by = (float)v->h - 18 * u;
	batch_rect(b, 0, (float)v->h - 50 * u, (float)v->w, 50 * u, panel);
	float hx = 16 * u + text_sh(b, 16 * u, by, 20 * u, dim,
				    "Enter  start/stop take     Tab  next result     Q  quit");
	if (st->message[0])
		text_sh(b, hx + 40 * u, by, 20 * u, white, st->message);
}

void hud_draw_live(struct disp_view *v, const struct disp_live_frame *lf,
		   const struct disp_live_pose *lp, const struct disp_status *st, float rect[4])
{
	float u = hud_unit(v), top = 62 * u, bottom = 50 * u, m = 12 * u;
	float aw = (float)v->vp_x - 2 * m, ah = (float)v->h - top - bottom - 2 * m;
	struct batch2d *b = v->batch;

	/* The camera image, aspect kept, centred in its panel. */
	float fw = lf ? (float)lf->frame.width : 4, fh = lf ? (float)lf->frame.height : 3;
	float s = fminf(aw / fw, ah / fh);
	rect[2] = fw * s, rect[3] = fh * s;
	rect[0] = m + (aw - rect[2]) / 2, rect[1] = top + m + (ah - rect[3]) / 2;
	batch_begin(b, v->w, v->h);
	batch_rect(b, 0, 0, (float)v->vp_x, (float)v->h, (const float[4]){ 0.05f, 0.055f, 0.07f, 1 });
	batch_flush(b);
	if (lf)
		image_draw(v->image, &lf->frame, rect[0], rect[1], rect[2], rect[3], v->w, v->h);

	batch_begin(b, v->w, v->h);
	if (!lf)
		text_sh(b, rect[0] + rect[2] / 2 - batch_text_width(b, 28 * u, "waiting for camera") / 2,
			rect[1] + rect[3] / 2, 28 * u, dim, "waiting for camera");
	if (lf && lp) {
		const struct disp_overlay *ov = &lp->overlay;
		for (int i = 0; i < ov->n_segments; i++) {
			const struct disp_segment *sg = &ov->segments[i];
			float c[4], w = (sg->width_px > 0 ? sg->width_px : 3) * s;
			quality_color(sg->quality, c);
			batch_line(b, rect[0] + sg->a[0] * s, rect[1] + sg->a[1] * s,
				   rect[0] + sg->b[0] * s, rect[1] + sg->b[1] * s, w + 2 * u, shadow);
			batch_line(b, rect[0] + sg->a[0] * s, rect[1] + sg->a[1] * s,
				   rect[0] + sg->b[0] * s, rect[1] + sg->b[1] * s, w, c);
		}
		for (int i = 0; i < ov->n_points; i++) {
			const struct disp_point *pt = &ov->points[i];
			float c[4], r = (pt->radius_px > 0 ? pt->radius_px : 5) * s;
			quality_color(pt->quality, c);
			batch_disc(b, rect[0] + pt->p[0] * s, rect[1] + pt->p[1] * s, r + 1.5f * u, shadow);
			batch_disc(b, rect[0] + pt->p[0] * s, rect[1] + pt->p[1] * s, r, c);
		}
	}
	if (!lp)
		text_sh(b, (float)v->vp_x + 20 * u, top + 40 * u, 22 * u, dim, "no pose yet");
	draw_status(v, st, u);
	batch_flush(b);
}
