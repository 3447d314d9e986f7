/* SPDX-License-Identifier: MIT */
/* test_render_capsule: silhouettes against analytic areas, occlusion, visibility flags. */
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

static const uint8_t six[6] = {MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_XROT, MO_YROT};

/* A free bar: a root with six channels and a bone of length len along its local X. */
static int add_bar(struct mo_motion *m, const char *name, double len)
{
	double zero[3] = {0, 0, 0}, end[3] = {len, 0, 0};
	char end_name[64];
	int root = mo_motion_add_joint(m, name, -1, zero, six, 6, false);

	snprintf(end_name, sizeof(end_name), "%s_End", name);
	mo_motion_add_joint(m, end_name, root, end, NULL, 0, true);
	return root;
}

static void set_root(struct mo_motion *m, size_t f, int joint, double x, double y, double z,
		     double zrot, double xrot, double yrot)
{
	double *v = mo_frame(m, f) + m->joints[joint].first_channel;

	v[0] = x;
	v[1] = y;
	v[2] = z;
	v[3] = zrot;
	v[4] = xrot;
	v[5] = yrot;
}

static const char *write_shape(const char *text)
{
	static char path[512];
	FILE *fp;

	snprintf(path, sizeof(path), "%s/shape.txt", test_tmpdir());
	fp = fopen(path, "w");
	CHECK(fp);
	fputs(text, fp);
	CHECK(fclose(fp) == 0);
	return path;
}

static void ortho_front(struct rnd_camera *cam, unsigned w, unsigned h, double scale)
{
	double eye[3] = {0, 0, 50}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};

	memset(cam, 0, sizeof(*cam));
	cam->proj = RND_ORTHO;
	cam->width = w;
	cam->height = h;
	cam->scale_px = scale;
	cam->cx = 0.5 * (w - 1);
	cam->cy = 0.5 * (h - 1);
	CHECK(rnd_camera_look_at(cam, eye, target, up) == 0);
}

static void test_ray_capsule_analytic(void)
{
	double a[3] = {0, 0, 0}, b[3] = {4, 0, 0}, d[3] = {0, 0, -1};

	/* Over the cylinder: the surface at z = sqrt(r^2 - y^2). */
	{
		double o[3] = {1.5, 0.3, 10};

		CHECK_NEAR(rnd_ray_capsule(o, d, a, b, 0.5), 10 - sqrt(0.25 - 0.09), 1e-12);
	}
	/* Beyond the end: the cap sphere about b. */
	{
		double o[3] = {4.2, 0.1, 10};

		CHECK_NEAR(rnd_ray_capsule(o, d, a, b, 0.5), 10 - sqrt(0.25 - 0.04 - 0.01), 1e-12);
	}
	/* Misses, and a ray along the axis meets the near cap. */
	{
		double o[3] = {4.6, 0, 10}, o2[3] = {10, 0, 0}, d2[3] = {-1, 0, 0};

		CHECK(rnd_ray_capsule(o, d, a, b, 0.5) < 0);
		CHECK_NEAR(rnd_ray_capsule(o2, d2, a, b, 0.5), 5.5, 1e-12);
	}
}

/* One capsule, orthographic, axis in the image plane: the silhouette is a stadium of
 * area s^2 (2 r L + pi r^2) centred on the projected axis midpoint. */
static void test_ortho_silhouette(void)
{
	struct mo_motion *m = mo_motion_create();
	int bar = add_bar(m, "Bar", 4.0);
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_camera cam;
	struct rnd_look look;
	struct mo_xform world[2];
	unsigned w = 160, h = 120;
	uint8_t *labels = malloc((size_t)w * h), *luma = malloc((size_t)w * h);
	double s = 20, rad = 0.5, L = 4.0, area = s * s * (2 * rad * L + M_PI * rad * rad);
	double count = 0, su = 0, sv = 0, sum = 0, peak = 0, mid[3], uv[2];

	mo_motion_set_frames(m, 1);
	m->frame_time = 1.0 / 30;
	/* Off the pixel lattice and turned 30 degrees in the image plane. */
	set_root(m, 0, bar, -1.713, 0.291, 0, 30, 0, 0);
	CHECK(rnd_body_create(m, 0, write_shape("Bar 0.5  # radius in world units\n"), &body) == 0);
	CHECK(body->n_segments == 1);
	CHECK_NEAR(body->seg[0].radius, rad, 0);
	rnd_look_default(&look);
	look.texture = RND_TEX_PLAIN;
	look.bg_level = 0;
	look.ambient = 1.0; /* flat shading: every body pixel has the same value */
	CHECK(rnd_renderer_create(body, &look, w, h, &r) == 0);
	ortho_front(&cam, w, h, s);
	mo_fk(m, mo_frame(m, 0), world);

	rnd_render_labels(r, &cam, world, labels, NULL);
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++)
			if (labels[y * w + x]) {
				CHECK(labels[y * w + x] == 1);
				count++;
				su += x;
				sv += y;
			}
	/* Pixel centres inside a convex shape: the error is a fraction of the perimeter
	 * (2 s L + 2 pi s r = 223 px); 1% of the area is 19 px. */
	CHECK_NEAR(count, area, 0.01 * area);
	for (int i = 0; i < 3; i++)
		mid[i] = 0.5 * (world[0].t[i] + world[1].t[i]);
	CHECK(rnd_project(&cam, mid, uv, NULL));
	/* The centroid of a symmetric shape's lattice points: well inside 0.1 px. */
	CHECK_NEAR(su / count, uv[0], 0.1);
	CHECK_NEAR(sv / count, uv[1], 0.1);

	/* With 4x4 sub-pixel samples the image integrates coverage: the summed intensity
	 * over the flat value gives the area to rounding of the edge pixels. */
	{
		struct rnd_sample smp[16];
		struct rnd_exposure ex = {.gain = 1};

		for (int k = 0; k < 16; k++) {
			smp[k].world = world;
			smp[k].du = (k % 4 + 0.5) / 4 - 0.5;
			smp[k].dv = (k / 4 + 0.5) / 4 - 0.5;
		}
		rnd_render_image(r, &cam, smp, 16, &ex, luma);
		for (size_t i = 0; i < (size_t)w * h; i++) {
			sum += luma[i];
			peak = fmax(peak, luma[i]);
		}
		CHECK(peak > 50);
		/* 16 samples per pixel: 1/32 of a pixel of error per edge pixel on average
		 * and rounding to 1/peak of a pixel; 0.3% of the area (6 px) covers both. */
		CHECK_NEAR(sum / peak, area, 0.003 * area);
	}
	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
	free(labels);
	free(luma);
}

/* A capsule seen end-on through a perspective camera: the silhouette is the near cap's
 * disc, radius f r / sqrt(d^2 - r^2) for a sphere of radius r at distance d. */
static void test_persp_silhouette(void)
{
	struct mo_motion *m = mo_motion_create();
	int bar = add_bar(m, "Bar", 4.0);
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_camera cam = {.proj = RND_PERSP,
				 .width = 200,
				 .height = 200,
				 .focal_px = 200,
				 .cx = 99.5,
				 .cy = 99.5};
	struct rnd_look look;
	struct mo_xform world[2];
	double eye[3] = {0, 0, 10}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};
	uint8_t *labels = malloc(200 * 200);
	double rimg = 200.0 * 1.0 / sqrt(64.0 - 1.0), area = M_PI * rimg * rimg, count = 0;

	mo_motion_set_frames(m, 1);
	m->frame_time = 1.0 / 30;
	/* Yrotation 90 turns local X to world -Z: the bar runs from z = 2 to z = -2. */
	set_root(m, 0, bar, 0, 0, 2, 0, 0, 90);
	CHECK(rnd_body_create(m, 0, write_shape("B* 1\n"), &body) == 0);
	rnd_look_default(&look);
	CHECK(rnd_renderer_create(body, &look, 200, 200, &r) == 0);
	CHECK(rnd_camera_look_at(&cam, eye, target, up) == 0);
	mo_fk(m, mo_frame(m, 0), world);
	CHECK_NEAR(world[1].t[2], -2, 1e-12);
	rnd_render_labels(r, &cam, world, labels, NULL);
	for (int i = 0; i < 200 * 200; i++)
		count += labels[i] != 0;
	/* Perimeter 2 pi 25.2 = 158 px; 1% of the area is 20 px. */
	CHECK_NEAR(count, area, 0.01 * area);
	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
	free(labels);
}

/* Perspective with a wide lens: a capsule near the image corner projects to a stretched
 * shape; the label map must still equal a brute-force nearest hit at every pixel (the
 * screen box may not clip it). */
static void test_persp_corner(void)
{
	struct mo_motion *m = mo_motion_create();
	int bar = add_bar(m, "Bar", 0.5);
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_camera cam = {
	    .proj = RND_PERSP, .width = 160, .height = 120, .focal_px = 40, .cx = 79.5, .cy = 59.5};
	struct rnd_look look;
	struct mo_xform world[2];
	double eye[3] = {0, 0, 10}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};
	uint8_t *labels = malloc(160 * 120);
	int count = 0;

	mo_motion_set_frames(m, 1);
	/* 4.8 units left of the axis at depth 4: 50 degrees off axis, where the image of a
	 * ball is stretched by 1 / cos^2 radially. */
	set_root(m, 0, bar, -4.8, 0.3, 6, 20, 0, 30);
	CHECK(rnd_body_create(m, 0, write_shape("Bar 1.0\n"), &body) == 0);
	rnd_look_default(&look);
	CHECK(rnd_renderer_create(body, &look, 160, 120, &r) == 0);
	CHECK(rnd_camera_look_at(&cam, eye, target, up) == 0);
	mo_fk(m, mo_frame(m, 0), world);
	rnd_render_labels(r, &cam, world, labels, NULL);
	for (unsigned y = 0; y < 120; y++)
		for (unsigned x = 0; x < 160; x++) {
			double o[3], d[3], a[3], b[3];
			int hit;

			rnd_pixel_ray(&cam, x, y, o, d);
			rnd_segment_world(&body->seg[0], world, a, b);
			hit = rnd_ray_capsule(o, d, a, b, body->seg[0].radius) > 0;
			CHECK(labels[y * 160 + x] == hit);
			count += hit;
		}
	CHECK(count > 200);
	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
	free(labels);
}

/* A bar in front of a bent bar behind it: the label map shows the front one where they
 * cross, agrees with a brute-force nearest hit at every pixel, and the joint of the
 * rear bar that lies under the crossing is flagged invisible. */
static void test_occlusion(void)
{
	struct mo_motion *m = mo_motion_create();
	double zero[3] = {0, 0, 0}, two[3] = {2, 0, 0};
	int front = add_bar(m, "Front", 4.0);
	int back = mo_motion_add_joint(m, "Back", -1, zero, six, 6, false);
	int mid = mo_motion_add_joint(m, "BackMid", back, two, NULL, 0, false);
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_camera cam;
	struct rnd_look look;
	struct mo_xform world[5];
	unsigned w = 160, h = 120;
	uint8_t *labels = malloc((size_t)w * h);
	float *depth = malloc((size_t)w * h * sizeof(float));
	int seg_front = -1, seg_back = -1;
	double uv[2];

	mo_motion_add_joint(m, "BackMid_End", mid, two, NULL, 0, true);
	mo_motion_set_frames(m, 1);
	m->frame_time = 1.0 / 30;
	set_root(m, 0, front, -2, 0, 1, 0, 0, 0);  /* x -2..2 at z = +1 (near) */
	set_root(m, 0, back, 0, -2, -1, 90, 0, 0); /* y -2..2 at z = -1 (far) */
	CHECK(rnd_body_create(m, 0, write_shape("Front 0.5\nBack* 0.4\n"), &body) == 0);
	CHECK(body->n_segments == 3);
	for (int s = 0; s < 3; s++) {
		if (body->seg[s].joint == front)
			seg_front = s;
		if (body->seg[s].joint == back)
			seg_back = s;
	}
	CHECK(seg_front >= 0 && seg_back >= 0);
	rnd_look_default(&look);
	CHECK(rnd_renderer_create(body, &look, w, h, &r) == 0);
	ortho_front(&cam, w, h, 20);
	mo_fk(m, mo_frame(m, 0), world);
	CHECK_NEAR(world[mid].t[1], 0, 1e-12);
	CHECK_NEAR(world[mid].t[2], -1, 1e-12);
	rnd_render_labels(r, &cam, world, labels, depth);

	/* At the crossing (the image centre) the front bar is seen. */
	CHECK(rnd_project(&cam, world[mid].t, uv, NULL));
	CHECK(labels[(size_t)lrint(uv[1]) * w + (size_t)lrint(uv[0])] == seg_front + 1);
	/* Below it (world y < 0) only the rear bar's first segment is there. */
	CHECK(labels[(size_t)lrint(uv[1] + 25) * w + (size_t)lrint(uv[0])] == seg_back + 1);
	/* Every pixel: the label is the nearest capsule on the pixel's ray. */
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			double o[3], d[3], best = INFINITY;
			int who = -1;

			rnd_pixel_ray(&cam, x, y, o, d);
			for (int s = 0; s < body->n_segments; s++) {
				double a[3], b[3], t;

				rnd_segment_world(&body->seg[s], world, a, b);
				t = rnd_ray_capsule(o, d, a, b, body->seg[s].radius);
				if (t > 0 && t < best) {
					best = t;
					who = s;
				}
			}
			CHECK(labels[y * w + x] == who + 1);
			if (who >= 0)
				CHECK_NEAR(depth[y * w + x], best,
					   1e-4 * best); /* stored as float */
		}
	/* The rear bar's middle joint lies under the front bar; its ends do not. */
	CHECK(!rnd_joint_visible(body, &cam, world, mid));
	CHECK(rnd_joint_visible(body, &cam, world, back));
	CHECK(rnd_joint_visible(body, &cam, world, back + 2));
	CHECK(rnd_joint_visible(body, &cam, world, front));
	CHECK(rnd_joint_visible(body, &cam, world, front + 1));
	/* Seen from behind the order flips: the front bar's middle is hidden then... it has
	 * no joint there, but the rear bar's middle becomes visible. */
	{
		double eye[3] = {0, 0, -50}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};

		CHECK(rnd_camera_look_at(&cam, eye, target, up) == 0);
		CHECK(rnd_joint_visible(body, &cam, world, mid));
	}
	/* Off the image: not visible. */
	set_root(m, 0, front, 40, 0, 1, 0, 0, 0);
	mo_fk(m, mo_frame(m, 0), world);
	CHECK(!rnd_joint_visible(body, &cam, world, front));

	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
	free(labels);
	free(depth);
}

/* Shape files: "Owner/Child" and "Owner" globs, first match wins; a bad line is
 * refused with its line number (logged). */
static void test_shape_file(void)
{
	struct mo_motion *m = mo_motion_create();
	struct rnd_body *body = NULL;

	add_bar(m, "Bar", 1.0);
	mo_motion_set_frames(m, 1);
	CHECK(rnd_body_create(m, 0, write_shape("Bar/Bar_End 0.7\nBar 0.2\n"), &body) == 0);
	CHECK_NEAR(body->seg[0].radius, 0.7, 0);
	rnd_body_destroy(body);
	CHECK(rnd_body_create(m, 0, write_shape("B?r/Other 0.9  # no such child\nB* 0.2\n"),
			      &body) == 0);
	CHECK_NEAR(body->seg[0].radius, 0.2, 0);
	rnd_body_destroy(body);
	/* No rule: the default for an unknown part is 0.15 x bone length. */
	CHECK(rnd_body_create(m, 0, NULL, &body) == 0);
	CHECK_NEAR(body->seg[0].radius, 0.15, 1e-12);
	CHECK(!strcmp(body->seg[0].part, "other"));
	rnd_body_destroy(body);
	body = NULL;
	CHECK(rnd_body_create(m, 0, write_shape("# ok\n\nBar\n"), &body) < 0 && !body);
	CHECK(rnd_body_create(m, 0, write_shape("Bar -1\n"), &body) < 0 && !body);
	CHECK(rnd_body_create(m, 0, write_shape("Bar 0\n"), &body) < 0 && !body); /* nothing left */
	CHECK(rnd_body_create(m, 0, "/nonexistent/shape.txt", &body) < 0 && !body);
	mo_motion_destroy(m);
}

int main(void)
{
	test_ray_capsule_analytic();
	test_ortho_silhouette();
	test_persp_silhouette();
	test_persp_corner();
	test_occlusion();
	test_shape_file();
	return 0;
}
