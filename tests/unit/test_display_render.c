/* SPDX-License-Identifier: MIT */
/* display: offscreen renders of real BVH takes read back and checked against forward
 * kinematics: every joint's projected pixel shows its figure's colour, nothing of that
 * colour lies beside the figure, two figures keep their distinct colours, an empty scene
 * has no figure at all, later frames differ, renders are deterministic, PNG round-trips. */
#include "display/display.h"

#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

#define W 640
#define H 360

/* Which figure colour a pixel shows: the hue nearest to it, or -1 for background, floor,
 * shadow and the grey HUD. Lighting and specular highlights change brightness and add
 * white, not hue, so what is compared is the colour less its grey part (rgb - min),
 * normalised, after requiring real saturation. */
static void hue(const float c[3], float out[3])
{
	float mn = fminf(c[0], fminf(c[1], c[2])), s = 0;

	for (int i = 0; i < 3; i++)
		out[i] = c[i] - mn, s += out[i];
	for (int i = 0; i < 3; i++)
		out[i] = s > 0 ? out[i] / s : 0;
}

static int classify(const uint8_t *p, float pal[][3], int n)
{
	float c[3] = { p[0], p[1], p[2] }, h[3];
	float mx = fmaxf(c[0], fmaxf(c[1], c[2])), mn = fminf(c[0], fminf(c[1], c[2]));

	/* Saturation threshold 45 of 255: the floor and sky are within 15 of grey, the
	 * figures' darkest lit parts well above 45. */
	if (mx - mn < 45)
		return -1;
	hue(c, h);
	int best = -1;
	float bd = 1e9f;
	for (int i = 0; i < n; i++) {
		float ph[3], d = 0;
		hue(pal[i], ph);
		for (int k = 0; k < 3; k++)
			d += (h[k] - ph[k]) * (h[k] - ph[k]);
		if (d < bd)
			bd = d, best = i;
	}
	return best;
}

static const uint8_t *px(const uint8_t *img, double x, double y)
{
	int ix = (int)x, iy = (int)y;

	if (ix < 0 || iy < 0 || ix >= W || iy >= H)
		return NULL;
	return img + 3 * ((size_t)iy * W + (size_t)ix);
}

/* Checks every non-End-Site joint of figure f projects onto its colour; returns the
 * pixel bounding box of the joints. */
static void check_joints(struct disp_view *v, const struct mo_motion *m, int f,
			 const uint8_t *img, float pal[][3], int n_pal, double box[4])
{
	int checked = 0;

	box[0] = box[1] = 1e9, box[2] = box[3] = -1e9;
	for (int j = 0; j < m->n_joints; j++) {
		double p[2], depth;
		if (m->joints[j].end_site)
			continue;
		CHECK(disp_project_joint(v, f, j, p, &depth) == 0);
		CHECK(depth > 0.5 && depth < 50);
		const uint8_t *c = px(img, p[0], p[1]);
		CHECK(c != NULL);   /* the framing keeps the whole figure in view */
		int k = classify(c, pal, n_pal);
		if (k != f)
			fprintf(stderr, "figure %d joint %s at (%.1f, %.1f): rgb %d %d %d class %d\n",
				f, m->joints[j].name, p[0], p[1], c[0], c[1], c[2], k);
		CHECK(k == f);
		checked++;
		if (p[0] < box[0]) box[0] = p[0];
		if (p[1] < box[1]) box[1] = p[1];
		if (p[0] > box[2]) box[2] = p[0];
		if (p[1] > box[3]) box[3] = p[1];
	}
	CHECK(checked > 10);
}

static struct mo_motion *load(const char *rel)
{
	struct mo_motion *m = NULL;

	CHECK(mo_bvh_read(test_data_path(rel), NULL, &m) == 0);
	return m;
}

int main(void)
{
	struct disp_config cfg = { .mode = DISP_OFFSCREEN, .width = W, .height = H };
	struct disp_view *v = NULL;
	uint8_t *img = malloc(W * H * 3), *img2 = malloc(W * H * 3);
	float pal[2][3];
	double box[4];

	struct mo_motion *walk = load("bvh/cmu_07_01_walk.bvh");
	struct mo_motion *walk2 = load("bvh/cmu_08_01_walk.bvh");
	if (disp_open(&cfg, &v) < 0)
		SKIP("no offscreen OpenGL 3.3 (EGL surfaceless or X) on this machine");

	/* Empty scene: sky, floor and HUD only, none of it saturated like a figure. */
	CHECK(disp_render_rgb(v, img) == 0);
	float grey[1][3] = { { 1, 1, 1 } };
	long lum = 0;
	for (size_t i = 0; i < (size_t)W * H; i++) {
		CHECK(classify(img + 3 * i, grey, 1) < 0);
		lum += img[3 * i] + img[3 * i + 1] + img[3 * i + 2];
	}
	CHECK(lum / (W * H) > 3 * 20);   /* but not black: the floor and sky are drawn */

	/* One figure: joints where FK projects them; beside it, no figure colour. */
	CHECK(disp_add_figure(v, walk, "walk", NULL) == 0);
	disp_figure_color(v, 0, pal[0]);
	disp_seek(v, 150 * walk->frame_time);
	CHECK(disp_figure_frame(v, 0) == 150);
	CHECK(disp_render_rgb(v, img) == 0);
	check_joints(v, walk, 0, img, pal, 1, box);
	/* Rows the body spans, well left and right of its joints (40 px: the limb radius is
	 * under 15 px here), hold no figure pixel. The legend sits above row 80. */
	int stray = 0;
	for (int y = (int)fmax(box[1], 80); y <= (int)box[3]; y++)
		for (int x = 0; x < W; x++) {
			if (x > box[0] - 40 && x < box[2] + 40)
				continue;
			stray += classify(px(img, x, y), pal, 1) == 0;
		}
	CHECK(stray == 0);

	/* Deterministic: the same frame again gives the same bytes. */
	CHECK(disp_render_rgb(v, img2) == 0);
	CHECK(memcmp(img, img2, W * H * 3) == 0);

	/* A later frame of the walk is another picture, and still matches FK. */
	disp_seek(v, 250 * walk->frame_time);
	CHECK(disp_render_rgb(v, img2) == 0);
	size_t differ = 0;
	for (size_t i = 0; i < (size_t)W * H * 3; i++)
		differ += img[i] != img2[i];
	CHECK(differ > (size_t)W * H * 3 / 50);
	check_joints(v, walk, 0, img2, pal, 1, box);

	/* PNG round trip. */
	char path[4096];
	uint8_t *back = NULL;
	unsigned bw, bh;
	snprintf(path, sizeof(path), "%s/walk.png", test_tmpdir());
	CHECK(disp_write_png(path, img2, W, H) == 0);
	CHECK(disp_read_png(path, &back, &bw, &bh) == 0);
	CHECK(bw == W && bh == H && memcmp(back, img2, W * H * 3) == 0);
	free(back);

	/* Two figures: sketch blue and enhanced purple, each joint in its own colour. */
	CHECK(disp_add_figure(v, walk2, "walk 2", NULL) == 1);
	disp_figure_color(v, 0, pal[0]);
	disp_figure_color(v, 1, pal[1]);
	CHECK(pal[0][2] > pal[0][0] && pal[1][0] > pal[0][0]);   /* blue, then purple */
	for (int t = 60; t <= 240; t += 90) {
		disp_seek(v, t * walk->frame_time);
		CHECK(disp_render_rgb(v, img) == 0);
		check_joints(v, walk, 0, img, pal, 2, box);
		check_joints(v, walk2, 1, img, pal, 2, box);
	}
	disp_close(v);
	mo_motion_destroy(walk);
	mo_motion_destroy(walk2);
	free(img);
	free(img2);
	return 0;
}
