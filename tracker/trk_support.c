/* SPDX-License-Identifier: MIT */
/* trk_support: support maps, which pixel belongs to which segment, from the body's capsules.
 *
 * The tracker may not depend on render/ (DESIGN.md), so this is a small z-buffered ray caster
 * of its own, specialised to the scaled orthographic camera: every pixel's ray runs along the
 * camera's z axis, so entering a capsule is one quadratic for its cylinder and one square root
 * per end sphere, in image-scaled camera coordinates (q = scale (R X + t)). */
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

void trk_support_render(const struct trk_capsule *caps, int n_caps, const struct mo_xform *world,
			const struct trk_camera *cam, unsigned width, unsigned height, uint8_t *labels,
			float *depth)
{
	memset(labels, 0, (size_t)width * height);
	for (size_t i = 0; i < (size_t)width * height; i++)
		depth[i] = INFINITY;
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
