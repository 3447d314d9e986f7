/* SPDX-License-Identifier: MIT */
/* rnd_camera: scaled orthographic and perspective cameras, pixel rays, auto framing. */
#include "render/render.h"

#include <errno.h>
#include <math.h>
#include <string.h>

#include "motion/rot.h"
#include "render/rnd_private.h"

const char *rnd_projection_name(enum rnd_projection p)
{
	return p == RND_PERSP ? "perspective" : "scaled_orthographic";
}

int rnd_camera_look_at(struct rnd_camera *cam, const double eye[3], const double target[3],
		       const double up[3])
{
	double z[3], x[3], y[3], n;

	v3_sub(target, eye, z);
	n = sqrt(v3_dot(z, z));
	if (!(n > 0))
		return -EINVAL;
	for (int i = 0; i < 3; i++)
		z[i] /= n;
	/* Image y points down, so camera x = forward x up... as down = -up: x = y x z with
	 * y = -up projected; x = z x (-up) normalised keeps a right-handed frame. */
	{
		double mup[3] = {-up[0], -up[1], -up[2]};

		v3_cross(mup, z, x);
	}
	n = sqrt(v3_dot(x, x));
	if (!(n > 1e-12))
		return -EINVAL;
	for (int i = 0; i < 3; i++)
		x[i] /= n;
	v3_cross(z, x, y);
	for (int i = 0; i < 3; i++) {
		cam->r[i] = x[i];
		cam->r[3 + i] = y[i];
		cam->r[6 + i] = z[i];
		cam->pos[i] = eye[i];
	}
	return 0;
}

bool rnd_project(const struct rnd_camera *cam, const double x[3], double uv[2], double *depth)
{
	double d[3], c[3];

	v3_sub(x, cam->pos, d);
	c[0] = v3_dot(cam->r, d);
	c[1] = v3_dot(cam->r + 3, d);
	c[2] = v3_dot(cam->r + 6, d);
	if (depth)
		*depth = c[2];
	if (cam->proj == RND_PERSP) {
		if (!(c[2] > 1e-9))
			return false;
		uv[0] = cam->cx + cam->focal_px * c[0] / c[2];
		uv[1] = cam->cy + cam->focal_px * c[1] / c[2];
		return true;
	}
	uv[0] = cam->cx + cam->scale_px * c[0];
	uv[1] = cam->cy + cam->scale_px * c[1];
	return true;
}

void rnd_pixel_ray(const struct rnd_camera *cam, double u, double v, double o[3], double d[3])
{
	const double *rx = cam->r, *ry = cam->r + 3, *rz = cam->r + 6;

	if (cam->proj == RND_PERSP) {
		double a = (u - cam->cx) / cam->focal_px, b = (v - cam->cy) / cam->focal_px;
		double n = 1.0 / sqrt(a * a + b * b + 1.0);

		for (int i = 0; i < 3; i++) {
			o[i] = cam->pos[i];
			d[i] = (a * rx[i] + b * ry[i] + rz[i]) * n;
		}
		return;
	}
	{
		double a = (u - cam->cx) / cam->scale_px, b = (v - cam->cy) / cam->scale_px;

		for (int i = 0; i < 3; i++) {
			o[i] = cam->pos[i] + a * rx[i] + b * ry[i];
			d[i] = rz[i];
		}
	}
}

void rnd_camera_frame_box(struct rnd_camera *cam, double az_deg, double el_deg, const double lo[3],
			  const double hi[3], double margin)
{
	double az = az_deg * M_PI / 180.0, el = el_deg * M_PI / 180.0;
	/* Direction from the target towards the camera. */
	double back[3] = {sin(az) * cos(el), sin(el), cos(az) * cos(el)};
	double centre[3], radius = 0, eye[3];
	double up[3] = {0, 1, 0};
	double half_w = 0.5 * cam->width * (1.0 - 2.0 * margin);
	double half_h = 0.5 * cam->height * (1.0 - 2.0 * margin);

	for (int i = 0; i < 3; i++) {
		centre[i] = 0.5 * (lo[i] + hi[i]);
		radius += 0.25 * (hi[i] - lo[i]) * (hi[i] - lo[i]);
	}
	radius = sqrt(radius) + 1e-9;
	/* Looking straight down or up: any horizontal up keeps the frame defined. */
	if (fabs(el_deg) > 89.9) {
		up[0] = -sin(az);
		up[1] = 0;
		up[2] = -cos(az);
	}
	for (int i = 0; i < 3; i++)
		eye[i] = centre[i] + back[i] * 4.0 * radius;
	rnd_camera_look_at(cam, eye, centre, up);
	cam->cx = 0.5 * (cam->width - 1.0);
	cam->cy = 0.5 * (cam->height - 1.0);

	if (cam->proj == RND_ORTHO) {
		double ex = 0, ey = 0;

		for (int k = 0; k < 8; k++) {
			double p[3] = {k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1],
				       k & 4 ? hi[2] : lo[2]};
			double d[3];

			v3_sub(p, centre, d);
			ex = fmax(ex, fabs(v3_dot(cam->r, d)));
			ey = fmax(ey, fabs(v3_dot(cam->r + 3, d)));
		}
		cam->scale_px = fmin(half_w / fmax(ex, 1e-9), half_h / fmax(ey, 1e-9));
		return;
	}
	/* Perspective: the nearest distance along the axis at which every box corner
	 * projects inside the margins, and at least the box radius so nothing is behind. */
	{
		double dist = radius * 1.01;

		for (int k = 0; k < 8; k++) {
			double p[3] = {k & 1 ? hi[0] : lo[0], k & 2 ? hi[1] : lo[1],
				       k & 4 ? hi[2] : lo[2]};
			double d[3], x, y, z;

			v3_sub(p, centre, d);
			x = fabs(v3_dot(cam->r, d));
			y = fabs(v3_dot(cam->r + 3, d));
			z = v3_dot(cam->r + 6, d);
			dist = fmax(dist, x * cam->focal_px / half_w - z);
			dist = fmax(dist, y * cam->focal_px / half_h - z);
		}
		for (int i = 0; i < 3; i++)
			eye[i] = centre[i] + back[i] * dist;
		rnd_camera_look_at(cam, eye, centre, up);
	}
}

void rnd_camera_scaled_ortho(const struct rnd_camera *cam, const double x[3], double r[9], double t[3],
			     double *scale)
{
	double q[3];

	memcpy(r, cam->r, 9 * sizeof(double));
	mo_mat_vec(cam->r, cam->pos, t);
	for (int i = 0; i < 3; i++)
		t[i] = -t[i];
	if (cam->proj == RND_ORTHO) {
		*scale = cam->scale_px;
		return;
	}
	mo_mat_vec(cam->r, x, q);
	double z = q[2] + t[2];

	*scale = cam->focal_px / (z > 1e-9 ? z : 1e-9);
}

void rnd_camera_exact(const struct rnd_camera *cam, const double x[3], double r[9], double t[3], double *scale,
		      double *focal)
{
	/* The same r, t (and matched scale) as the scaled orthographic form; the focal length
	 * makes it exact for a perspective camera. */
	rnd_camera_scaled_ortho(cam, x, r, t, scale);
	*focal = cam->proj == RND_PERSP ? cam->focal_px : 0;
}
