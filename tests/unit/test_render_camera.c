/* SPDX-License-Identifier: MIT */
/* test_render_camera: projection of known points, pixel rays, look-at and framing. */
#include "render/render.h"

#include <math.h>
#include <string.h>

#include "tests/check.h"

static void test_ortho_known_points(void)
{
	/* Camera on +Z looking at the origin: x_cam = X, y_cam = -Y (image y is down),
	 * z_cam = 10 - Z. With s = 20 px/unit and the centre at (319.5, 239.5):
	 * (1, 2, 3) -> u = 319.5 + 20, v = 239.5 - 40, depth 7. */
	struct rnd_camera cam = {.proj = RND_ORTHO,
				 .width = 640,
				 .height = 480,
				 .scale_px = 20,
				 .cx = 319.5,
				 .cy = 239.5};
	double eye[3] = {0, 0, 10}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};
	double x[3] = {1, 2, 3}, uv[2], depth;

	CHECK(rnd_camera_look_at(&cam, eye, target, up) == 0);
	CHECK(rnd_project(&cam, x, uv, &depth));
	/* Exact arithmetic on small integers: only rounding of the rotation's zeros. */
	CHECK_NEAR(uv[0], 339.5, 1e-9);
	CHECK_NEAR(uv[1], 199.5, 1e-9);
	CHECK_NEAR(depth, 7.0, 1e-9);
	/* Orthographic: depth does not change the image position. */
	x[2] = -50;
	CHECK(rnd_project(&cam, x, uv, &depth));
	CHECK_NEAR(uv[0], 339.5, 1e-9);
	CHECK_NEAR(uv[1], 199.5, 1e-9);
}

static void test_persp_known_points(void)
{
	/* Camera at (10, 0, 0) looking at the origin (along -X): camera x = -Z... check by
	 * hand: z = (-1, 0, 0); x = (-up) x z = (0,-1,0) x (-1,0,0) = (0, 0, -1);
	 * y = z x x = (0, -1, 0). Point (2, 1, -3): d = (-8, 1, -3), x_cam = 3, y_cam = -1,
	 * z_cam = 8; f = 500: u = 100 + 500 * 3 / 8, v = 80 - 500 / 8. */
	struct rnd_camera cam = {
	    .proj = RND_PERSP, .width = 200, .height = 160, .focal_px = 500, .cx = 100, .cy = 80};
	double eye[3] = {10, 0, 0}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};
	double x[3] = {2, 1, -3}, behind[3] = {12, 0, 0}, uv[2], depth;

	CHECK(rnd_camera_look_at(&cam, eye, target, up) == 0);
	CHECK(rnd_project(&cam, x, uv, &depth));
	CHECK_NEAR(uv[0], 100 + 500.0 * 3 / 8, 1e-9);
	CHECK_NEAR(uv[1], 80 - 500.0 / 8, 1e-9);
	CHECK_NEAR(depth, 8, 1e-9);
	CHECK(!rnd_project(&cam, behind, uv, &depth));
}

/* A pixel's ray passes through every point that projects to that pixel. */
static void test_rays_invert_projection(enum rnd_projection proj)
{
	struct rnd_camera cam = {.proj = proj,
				 .width = 320,
				 .height = 240,
				 .scale_px = 7.5,
				 .focal_px = 300,
				 .cx = 160.25,
				 .cy = 118.5};
	double eye[3] = {3, 4, 25}, target[3] = {-1, 2, 0}, up[3] = {0, 1, 0};

	CHECK(rnd_camera_look_at(&cam, eye, target, up) == 0);
	/* The rotation is orthonormal and right-handed. */
	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++) {
			double d = 0;

			for (int k = 0; k < 3; k++)
				d += cam.r[3 * i + k] * cam.r[3 * j + k];
			CHECK_NEAR(d, i == j, 1e-12);
		}
	{
		const double *x = cam.r, *y = cam.r + 3, *z = cam.r + 6;
		double det = x[0] * (y[1] * z[2] - y[2] * z[1]) -
			     x[1] * (y[0] * z[2] - y[2] * z[0]) +
			     x[2] * (y[0] * z[1] - y[1] * z[0]);

		CHECK_NEAR(det, 1.0, 1e-12);
		/* World up projects to image up: camera y (down) has a negative Y. */
		CHECK(y[1] < 0);
	}
	for (int k = 0; k < 20; k++) {
		double u = 13.0 * k + 0.3, v = 11.0 * k + 1.7, o[3], d[3], uv[2], depth;

		rnd_pixel_ray(&cam, u, v, o, d);
		CHECK_NEAR(d[0] * d[0] + d[1] * d[1] + d[2] * d[2], 1.0, 1e-12);
		for (double t = 1; t < 40; t += 9.5) {
			double p[3] = {o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]};

			CHECK(rnd_project(&cam, p, uv, &depth));
			/* Round trip through doubles of size ~1e2. */
			CHECK_NEAR(uv[0], u, 1e-9);
			CHECK_NEAR(uv[1], v, 1e-9);
		}
	}
}

/* Framing puts every corner of the box inside the image with the margin, and the box
 * touches the margin on at least one side (it is as large as it can be). */
static void test_frame_box(enum rnd_projection proj, double az, double el)
{
	struct rnd_camera cam = {.proj = proj, .width = 320, .height = 240, .focal_px = 280};
	double lo[3] = {-3, 0, -1}, hi[3] = {5, 17, 2}, margin = 0.1;
	double umin = 1e9, umax = -1e9, vmin = 1e9, vmax = -1e9;

	rnd_camera_frame_box(&cam, az, el, lo, hi, margin);
	for (int k = 0; k < 8; k++) {
		double p[3] = {k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1], k & 4 ? hi[2] : lo[2]};
		double uv[2], depth;

		CHECK(rnd_project(&cam, p, uv, &depth));
		CHECK(depth > 0);
		umin = fmin(umin, uv[0]);
		umax = fmax(umax, uv[0]);
		vmin = fmin(vmin, uv[1]);
		vmax = fmax(vmax, uv[1]);
	}
	/* 1e-6 px: the framing solves for the margin exactly, up to rounding. */
	CHECK(umin >= 320 * margin - 0.5 - 1e-6 && umax <= 320 * (1 - margin) - 0.5 + 1e-6);
	CHECK(vmin >= 240 * margin - 0.5 - 1e-6 && vmax <= 240 * (1 - margin) - 0.5 + 1e-6);
	CHECK(umin < 320 * margin - 0.5 + 1e-6 || umax > 320 * (1 - margin) - 0.5 - 1e-6 ||
	      vmin < 240 * margin - 0.5 + 1e-6 || vmax > 240 * (1 - margin) - 0.5 - 1e-6);
}

int main(void)
{
	test_ortho_known_points();
	test_persp_known_points();
	test_rays_invert_projection(RND_ORTHO);
	test_rays_invert_projection(RND_PERSP);
	test_frame_box(RND_ORTHO, 0, 0);
	test_frame_box(RND_ORTHO, 35, 20);
	test_frame_box(RND_PERSP, 0, 0);
	test_frame_box(RND_PERSP, -60, 15);
	return 0;
}
