/* SPDX-License-Identifier: MIT */
/* tex_plot on a real run: every figure is written as SVG and as a PNG that cairo reads
 * back at the SVG's size, with the plotted series' colours in it (not blank). */
#include "texture/texture.h"

#include <cairo.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "tests/lib/texlib.h"

/* Pixels of colour rgb (within 24 per component: anti-aliased lines blend into the
 * white background at their edges, their centres keep the colour). */
static long count_colour(cairo_surface_t *sf, unsigned rgb)
{
	int w = cairo_image_surface_get_width(sf), h = cairo_image_surface_get_height(sf);
	int stride = cairo_image_surface_get_stride(sf);
	const unsigned char *px = cairo_image_surface_get_data(sf);
	long n = 0;

	for (int y = 0; y < h; y++)
		for (int x = 0; x < w; x++) {
			uint32_t v = *(const uint32_t *)(px + (size_t)y * stride + 4 * (size_t)x);
			int dr = (int)((v >> 16) & 255) - (int)((rgb >> 16) & 255);
			int dg = (int)((v >> 8) & 255) - (int)((rgb >> 8) & 255);
			int db = (int)(v & 255) - (int)(rgb & 255);

			n += abs(dr) <= 24 && abs(dg) <= 24 && abs(db) <= 24;
		}
	return n;
}

static void check_figure(const char *dir, const char *name, int panels, unsigned colour)
{
	char path[4096];
	cairo_surface_t *sf;
	FILE *fp;
	long total, white, coloured;
	int w, h;

	snprintf(path, sizeof(path), "%s/%s.svg", dir, name);
	fp = fopen(path, "r");
	CHECK(fp != NULL);
	fclose(fp);
	snprintf(path, sizeof(path), "%s/%s.png", dir, name);
	sf = cairo_image_surface_create_from_png(path);
	CHECK(cairo_surface_status(sf) == CAIRO_STATUS_SUCCESS);   /* a valid PNG */
	w = cairo_image_surface_get_width(sf);
	h = cairo_image_surface_get_height(sf);
	printf("%s: %dx%d\n", path, w, h);
	CHECK(w == 960);
	CHECK(h == 50 + 210 * panels);   /* the SVG's layout: title strip + panels */
	total = (long)w * h;
	white = count_colour(sf, 0xffffff);
	coloured = count_colour(sf, colour);
	printf("  %.1f%% not white, %ld px of #%06x\n", 100.0 * (total - white) / total, coloured,
	       colour);
	/* Lines, labels and frames cover a few percent of a figure; a blank or
	 * text-only image has next to none of the series colour. */
	CHECK(total - white > total / 100);
	CHECK(coloured > 200);
	cairo_surface_destroy(sf);
}

int main(void)
{
	struct mo_motion *data, *sketch;
	struct test_tex_case tc;
	struct tex_options o;
	struct tex_result *res;
	char dir[4096];

	CHECK(mo_bvh_read(test_data_path("bvh/bandai1_walk_normal_001.bvh"), NULL, &data) == 0);
	CHECK(mo_bvh_read(test_data_path("bvh/bandai1_walk_happy_001.bvh"), NULL, &sketch) == 0);
	test_tex_case_init(&tc, sketch, data, "UpperLeg_L.Yrotation,LowerLeg_L.Yrotation",
			   "UpperArm_?.?rotation,LowerArm_?.?rotation",
			   "UpperLeg_?.?rotation,LowerLeg_?.?rotation");
	tex_options_default(&o);
	o.keep_analysis = true;
	CHECK(tex_run(&tc.pb, &o, &res) == 0);
	snprintf(dir, sizeof(dir), "%s", test_tmpdir());
	CHECK(tex_plot(res, &tc.pb, dir) == 0);

	/* One panel per band 2..B. */
	int nb = tex_band_count(sketch->n_frames, 8);
	check_figure(dir, "bands-sketch", nb - 1, 0xd62728);   /* the match band in red */
	check_figure(dir, "bands-data", tex_band_count(data->n_frames, 8) - 1, 0xd62728);
	check_figure(dir, "fragments", 2, 0x1f77b4);
	check_figure(dir, "matches", 1, 0xd62728);
	check_figure(dir, "path", 1, 0xd62728);
	check_figure(dir, "joining", 1, 0x1f77b4);
	check_figure(dir, "texturing", 2, 0xe377c2);

	tex_result_destroy(res);
	mo_motion_destroy(data);
	mo_motion_destroy(sketch);
	test_tex_case_free(&tc);
	return 0;
}
