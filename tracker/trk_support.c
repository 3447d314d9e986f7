/* SPDX-License-Identifier: MIT */
/* trk_support: support maps, which pixel belongs to which segment, from the body's capsules.
 *
 * The tracker may not depend on render/ (DESIGN.md), so this is a small z-buffered ray caster
 * of its own, specialised to the scaled orthographic camera: every pixel's ray runs along the
 * camera's z axis, so entering a capsule is one quadratic for its cylinder and one square root
 * per end sphere, in image-scaled camera coordinates (q = scale (R X + t)). Under the
 * perspective camera each pixel's ray runs from the centre of projection through the pixel
 * centre, in camera coordinates (world units), and the depth kept is the camera z. */
#include "tracker/tracker.h"

#include <math.h>
#include <string.h>

#include "motion/rot.h"

/* World point -> image-scaled camera coordinates, the frame the rays are cast in. */
static void to_q(const struct trk_camera *cam, const double x[3], double q[3])
{
	mo_mat_vec(cam->r, x, q);
	for (int i = 0; i < 3; i++)
		q[i] = cam->scale * (q[i] + cam->t[i]);
}

/* Nearest z at which the ray (px, py, z), z increasing, enters capsule a-b (radius r), or
 * INFINITY. */
static double ray_capsule(double px, double py, const double a[3], const double b[3], double r)
{
	double best = INFINITY, ab[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] };
	double len = sqrt(ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]);
	const double *ends[2] = { a, b };

	for (int e = 0; e < 2; e++) {
		double dx = px - ends[e][0], dy = py - ends[e][1], d2 = dx * dx + dy * dy;

		if (d2 <= r * r)
			best = fmin(best, ends[e][2] - sqrt(r * r - d2));
	}
	if (len > 0) {
		double u[3] = { ab[0] / len, ab[1] / len, ab[2] / len };
		double m[3] = { px - a[0], py - a[1], -a[2] };
		double mu = m[0] * u[0] + m[1] * u[1] + m[2] * u[2];
		double qa = 1 - u[2] * u[2], qb = 2 * (m[2] - mu * u[2]);
		double qc = m[0] * m[0] + m[1] * m[1] + m[2] * m[2] - mu * mu - r * r;
		double disc = qb * qb - 4 * qa * qc;

		/* qa ~ 0: the bone points at the camera and its end spheres cover it. */
		if (qa > 1e-12 && disc >= 0) {
			double t = (-qb - sqrt(disc)) / (2 * qa), s = mu + t * u[2];

			if (s >= 0 && s <= len)
				best = fmin(best, t);
		}
	}
	return best;
}

/* Perspective: nearest ray parameter s > 0 (= camera depth Z, as d_z = 1) at which the ray
 * s d from the centre of projection enters capsule a-b (camera coordinates, world units), or
 * INFINITY. */
static double ray_capsule_persp(const double d[3], const double a[3], const double b[3], double r)
{
	double best = INFINITY, ab[3] = { b[0] - a[0], b[1] - a[1], b[2] - a[2] };
	double len = sqrt(ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]);
	double dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
	const double *ends[2] = { a, b };

	for (int e = 0; e < 2; e++) {
		const double *c = ends[e];
		double dc = d[0] * c[0] + d[1] * c[1] + d[2] * c[2], cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
		double disc = dc * dc - dd * (cc - r * r);

		if (disc >= 0) {
			double t = (dc - sqrt(disc)) / dd;

			if (t > 0)
				best = fmin(best, t);
		}
	}
	if (len > 0) {
		double u[3] = { ab[0] / len, ab[1] / len, ab[2] / len };
		/* The ray and the axis' start, both without their components along the axis. */
		double du = d[0] * u[0] + d[1] * u[1] + d[2] * u[2], au = a[0] * u[0] + a[1] * u[1] + a[2] * u[2];
		double dp[3], ap[3];

		for (int i = 0; i < 3; i++) {
			dp[i] = d[i] - du * u[i];
			ap[i] = a[i] - au * u[i];
		}
		double qa = dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2];
		double qb = -2 * (dp[0] * ap[0] + dp[1] * ap[1] + dp[2] * ap[2]);
		double qc = ap[0] * ap[0] + ap[1] * ap[1] + ap[2] * ap[2] - r * r;
		double disc = qb * qb - 4 * qa * qc;

		/* qa ~ 0: the ray runs along the bone and its end spheres cover it. */
		if (qa > 1e-12 * dd && disc >= 0) {
			double t = (-qb - sqrt(disc)) / (2 * qa), s = t * du - au;

			if (t > 0 && s >= 0 && s <= len)
				best = fmin(best, t);
		}
	}
	return best;
}

/* Image box (x0, x1, y0, y1) of a sphere at camera point c: the box of the sphere's bounding
 * box' corners, which holds its image. 0 if part of it is behind the camera. */
static int sphere_box(const struct trk_camera *cam, const double c[3], double r, double box[4])
{
	if (!(c[2] - r > 1e-9))
		return 0;
	for (int i = 0; i < 2; i++) {
		double lo = INFINITY, hi = -INFINITY;

		for (int sx = -1; sx <= 1; sx += 2)
			for (int sz = -1; sz <= 1; sz += 2) {
				double v = cam->focal * (c[i] + sx * r) / (c[2] + sz * r);

				lo = fmin(lo, v);
				hi = fmax(hi, v);
			}
		box[2 * i] = lo + (i ? cam->cy : cam->cx);
		box[2 * i + 1] = hi + (i ? cam->cy : cam->cx);
	}
	return 1;
}

static void support_persp(const struct trk_capsule *caps, int n_caps, const struct mo_xform *world,
			  const struct trk_camera *cam, unsigned width, unsigned height, uint8_t *labels,
			  float *depth)
{
	for (int c = 0; c < n_caps; c++) {
		const struct trk_capsule *cp = &caps[c];
		const struct mo_xform *w = &world[cp->joint];
		double wa[3], wb[3], a[3], b[3], r = cp->radius, ba[4], bb[4];
		uint8_t label = (uint8_t)(c + 1 < 255 ? c + 1 : 255);

		mo_mat_vec(w->r, cp->a, wa);
		mo_mat_vec(w->r, cp->b, wb);
		for (int i = 0; i < 3; i++) {
			wa[i] += w->t[i];
			wb[i] += w->t[i];
		}
		mo_mat_vec(cam->r, wa, a);
		mo_mat_vec(cam->r, wb, b);
		for (int i = 0; i < 3; i++) {
			a[i] += cam->t[i];
			b[i] += cam->t[i];
		}
		/* A capsule reaching behind the camera is cast over the whole image. */
		double x0 = 0, x1 = width - 1.0, y0 = 0, y1 = height - 1.0;

		if (sphere_box(cam, a, r, ba) && sphere_box(cam, b, r, bb)) {
			x0 = fmin(ba[0], bb[0]);
			x1 = fmax(ba[1], bb[1]);
			y0 = fmin(ba[2], bb[2]);
			y1 = fmax(ba[3], bb[3]);
		}
		long ux0 = (long)ceil(fmax(x0, 0)), ux1 = (long)floor(fmin(x1, width - 1.0));
		long uy0 = (long)ceil(fmax(y0, 0)), uy1 = (long)floor(fmin(y1, height - 1.0));

		for (long y = uy0; y <= uy1; y++)
			for (long x = ux0; x <= ux1; x++) {
				double d[3] = { (x - cam->cx) / cam->focal, (y - cam->cy) / cam->focal, 1 };
				double z = ray_capsule_persp(d, a, b, r);
				size_t k = (size_t)y * width + (size_t)x;

				if (z < depth[k]) {
					depth[k] = (float)z;
					labels[k] = label;
				}
			}
	}
}

void trk_support_render(const struct trk_capsule *caps, int n_caps, const struct mo_xform *world,
			const struct trk_camera *cam, unsigned width, unsigned height, uint8_t *labels,
			float *depth)
{
	memset(labels, 0, (size_t)width * height);
	for (size_t i = 0; i < (size_t)width * height; i++)
		depth[i] = INFINITY;
	if (cam->focal > 0) {
		support_persp(caps, n_caps, world, cam, width, height, labels, depth);
		return;
	}
	for (int c = 0; c < n_caps; c++) {
		const struct trk_capsule *cp = &caps[c];
		const struct mo_xform *w = &world[cp->joint];
		double wa[3], wb[3], a[3], b[3], r = cp->radius * cam->scale;
		uint8_t label = (uint8_t)(c + 1 < 255 ? c + 1 : 255);

		mo_mat_vec(w->r, cp->a, wa);
		mo_mat_vec(w->r, cp->b, wb);
		for (int i = 0; i < 3; i++) {
			wa[i] += w->t[i];
			wb[i] += w->t[i];
		}
		to_q(cam, wa, a);
		to_q(cam, wb, b);
		/* Screen box: the projected ends grown by the radius, clipped to the image. */
		double x0 = fmin(a[0], b[0]) - r + cam->cx, x1 = fmax(a[0], b[0]) + r + cam->cx;
		double y0 = fmin(a[1], b[1]) - r + cam->cy, y1 = fmax(a[1], b[1]) + r + cam->cy;
		long ux0 = (long)ceil(fmax(x0, 0)), ux1 = (long)floor(fmin(x1, width - 1.0));
		long uy0 = (long)ceil(fmax(y0, 0)), uy1 = (long)floor(fmin(y1, height - 1.0));

		for (long y = uy0; y <= uy1; y++)
			for (long x = ux0; x <= ux1; x++) {
				double z = ray_capsule(x - cam->cx, y - cam->cy, a, b, r);
				size_t k = (size_t)y * width + (size_t)x;

				if (z < depth[k]) {
					depth[k] = (float)z;
					labels[k] = label;
				}
			}
	}
}
