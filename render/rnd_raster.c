/* SPDX-License-Identifier: MIT */
/* rnd_raster: the software renderer: capsules ray cast inside their screen boxes.
 *
 * Per sample: (1) every segment's world axis and screen box; (2) visibility: for each
 * pixel of a box, the ray-capsule hit, kept if nearer than the z-buffer; (3) shading of
 * each pixel once: Lambert with one light, albedo from a solid texture evaluated in the
 * owner joint's frame (so it sticks to the limb), or the background. Samples are summed
 * in a float buffer; gain, noise and rounding happen once per frame. All buffers are
 * allocated at create; rendering does not allocate. */
#include "render/render.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "render/rnd_private.h"

struct seg_look {
	double albedo;	  /* 0..1 base reflectance */
	double freq;	  /* texture cycles per world unit */
	double offset[3]; /* texture-space shift, so segments differ */
	double dir[3];	  /* stripe direction (unit) */
	double phase;
	uint8_t cb, cr; /* 4:2:0 tint */
};

struct seg_frame { /* one segment in the current sample */
	double a[3], b[3], ba[3], baba, radius;
	const struct mo_xform *owner;
	int x0, y0, x1, y1; /* pixel box, inclusive; x0 > x1 when off screen */
};

struct rnd_renderer {
	const struct rnd_body *body;
	const struct rnd_look *look;
	unsigned w, h;
	float *depth;
	int16_t *seg;
	float *accum;
	uint8_t *bg_texture; /* RND_BG_TEXTURE: the static background */
	struct seg_look *sl;
	struct seg_frame *sf;
	uint32_t noise_seed;
};

void rnd_look_default(struct rnd_look *look)
{
	/* Light from the camera's upper left, somewhat in front: camera x right, y down,
	 * z forward, so "towards the light" is (-x, -y, -z). */
	double l[3] = {-0.45, -0.6, -0.66};
	double n = sqrt(v3_dot(l, l));

	memset(look, 0, sizeof(*look));
	look->texture = RND_TEX_NOISE;
	look->contrast = 0.5;
	look->background = RND_BG_FLAT;
	look->bg_level = 90;
	look->bg_contrast = 0.3;
	for (int i = 0; i < 3; i++)
		look->light[i] = l[i] / n;
	look->ambient = 0.3;
	look->seed = 1;
}

static const char *const texture_names[] = {"plain", "noise", "stripes", "checks"};

int rnd_texture_parse(const char *s)
{
	for (int i = 0; i < 4; i++)
		if (!strcmp(s, texture_names[i]))
			return i;
	return -1;
}

const char *rnd_texture_name(enum rnd_texture t)
{
	return (unsigned)t < 4 ? texture_names[t] : "?";
}

/* --- value noise -------------------------------------------------------------------- */

static inline uint32_t hash_lattice(uint32_t seed, int x, int y, int z)
{
	uint32_t h = seed ^ ((uint32_t)x * 0x8da6b343u) ^ ((uint32_t)y * 0xd8163841u) ^
		     ((uint32_t)z * 0xcb1ab31fu);

	h ^= h >> 16;
	h *= 0x7feb352du;
	h ^= h >> 15;
	h *= 0x846ca68bu;
	h ^= h >> 16;
	return h;
}

static inline double lattice(uint32_t seed, int x, int y, int z)
{
	return (double)hash_lattice(seed, x, y, z) * (2.0 / 4294967295.0) - 1.0;
}

static inline double smooth(double t)
{
	return t * t * (3.0 - 2.0 * t);
}

/* Trilinear value noise in [-1, 1] with a smooth (C1) interpolant. */
static double value_noise3(uint32_t seed, double x, double y, double z)
{
	double fx = floor(x), fy = floor(y), fz = floor(z);
	int ix = (int)fx, iy = (int)fy, iz = (int)fz;
	double tx = smooth(x - fx), ty = smooth(y - fy), tz = smooth(z - fz);
	double c[2][2];

	for (int dz = 0; dz < 2; dz++)
		for (int dy = 0; dy < 2; dy++) {
			double v0 = lattice(seed, ix, iy + dy, iz + dz);
			double v1 = lattice(seed, ix + 1, iy + dy, iz + dz);

			c[dz][dy] = v0 + (v1 - v0) * tx;
		}
	{
		double e0 = c[0][0] + (c[0][1] - c[0][0]) * ty;
		double e1 = c[1][0] + (c[1][1] - c[1][0]) * ty;

		return e0 + (e1 - e0) * tz;
	}
}

/* Texture value in about [-1, 1] at a point of a segment's local frame. */
static double texture_at(const struct rnd_renderer *r, const struct seg_look *sl, const double p[3])
{
	double x = (p[0] + sl->offset[0]) * sl->freq;
	double y = (p[1] + sl->offset[1]) * sl->freq;
	double z = (p[2] + sl->offset[2]) * sl->freq;
	uint32_t seed = r->noise_seed;

	switch (r->look->texture) {
	case RND_TEX_NOISE: {
		/* Interpolated value noise has a standard deviation near 0.35: scaled by 1.6
		 * the sum of two octaves spans about [-1, 1] like the other patterns. */
		double v =
		    1.6 * (0.7 * value_noise3(seed, x, y, z) +
			   0.45 * value_noise3(seed + 1, 2.03 * x + 17.1, 2.03 * y, 2.03 * z));

		return fmax(-1.0, fmin(1.0, v));
	}
	case RND_TEX_STRIPES: {
		double s = (sl->dir[0] * x + sl->dir[1] * y + sl->dir[2] * z) * 2.0 * M_PI;

		return 0.8 * sin(s + sl->phase) + 0.25 * value_noise3(seed, x, y, z);
	}
	case RND_TEX_CHECKS: {
		double c = sin(M_PI * x) * sin(M_PI * y) * sin(M_PI * z) * 4.0;

		return fmax(-1.0, fmin(1.0, c));
	}
	case RND_TEX_PLAIN:
		break;
	}
	return 0;
}

/* --- set up ------------------------------------------------------------------------- */

static void make_background_texture(struct rnd_renderer *r)
{
	const struct rnd_look *lk = r->look;
	uint32_t seed = (uint32_t)hash3(lk->seed, 0x6267, 0);

	for (unsigned y = 0; y < r->h; y++)
		for (unsigned x = 0; x < r->w; x++) {
			double n = 0.65 * value_noise3(seed, x / 23.0, y / 23.0, 0.5) +
				   0.35 * value_noise3(seed + 7, x / 7.3, y / 7.3, 0.5);
			double v = lk->bg_level * (1.0 + lk->bg_contrast * n);

			r->bg_texture[(size_t)y * r->w + x] = (uint8_t)lrint(fmin(255, fmax(0, v)));
		}
}

int rnd_renderer_create(const struct rnd_body *body, const struct rnd_look *look, unsigned width,
			unsigned height, struct rnd_renderer **out)
{
	struct rnd_renderer *r;
	size_t n = (size_t)width * height;

	*out = NULL;
	if (width == 0 || height == 0 || width > 16384 || height > 16384)
		return -EINVAL;
	r = xcalloc(1, sizeof(*r));
	r->body = body;
	r->look = look;
	r->w = width;
	r->h = height;
	r->depth = xcalloc(n, sizeof(float));
	r->seg = xcalloc(n, sizeof(int16_t));
	r->accum = xcalloc(n, sizeof(float));
	r->sl = xcalloc((size_t)body->n_segments + 1, sizeof(*r->sl));
	r->sf = xcalloc((size_t)body->n_segments + 1, sizeof(*r->sf));
	r->noise_seed = (uint32_t)hash3(look->seed, 0x74657874, 0);
	for (int s = 0; s < body->n_segments; s++) {
		struct seg_look *sl = &r->sl[s];
		uint64_t k = hash3(look->seed, 0x7365676d, (uint64_t)s);
		double u[6], n2;

		for (int i = 0; i < 6; i++) {
			k = mix64(k);
			u[i] = unit_double(k);
		}
		sl->albedo = 0.38 + 0.4 * u[0];
		/* A base period of 3-5% of stature by default: about three features across
		 * a thigh (0.116 stature wide), and the second octave doubles that; the
		 * tracker's gradients need several per limb. The caller may make it coarser
		 * so the finest octave stays above the pixel grid (no aliasing). */
		sl->freq = (0.8 + 0.45 * u[1]) /
			   (look->texture_period > 0 ? look->texture_period : 0.04 * body->stature);
		for (int i = 0; i < 3; i++)
			sl->offset[i] = (u[2 + i] - 0.5) * 97.0 * body->stature;
		sl->dir[0] = u[2] - 0.5;
		sl->dir[1] = u[3] - 0.5;
		sl->dir[2] = u[4] - 0.5;
		n2 = sqrt(v3_dot(sl->dir, sl->dir));
		for (int i = 0; i < 3; i++)
			sl->dir[i] = n2 > 1e-6 ? sl->dir[i] / n2 : (i == 0);
		sl->phase = 2.0 * M_PI * u[5];
		sl->cb = (uint8_t)(128 + lrint(40.0 * (u[3] - 0.5)));
		sl->cr = (uint8_t)(128 + lrint(40.0 * (u[4] - 0.5)));
	}
	if (look->background == RND_BG_TEXTURE) {
		r->bg_texture = xmalloc(n);
		make_background_texture(r);
	}
	*out = r;
	return 0;
}

void rnd_renderer_destroy(struct rnd_renderer *r)
{
	if (!r)
		return;
	free(r->depth);
	free(r->seg);
	free(r->accum);
	free(r->bg_texture);
	free(r->sl);
	free(r->sf);
	free(r);
}

/* --- visibility --------------------------------------------------------------------- */

/* Screen box of each segment for this sample; pixel (x, y) samples (x + du, y + dv). */
static void prepare_segments(struct rnd_renderer *r, const struct rnd_camera *cam,
			     const struct mo_xform *world, double du, double dv)
{
	for (int s = 0; s < r->body->n_segments; s++) {
		const struct rnd_segment *sg = &r->body->seg[s];
		struct seg_frame *f = &r->sf[s];
		double ua[2], ub[2], za, zb, rad_px, lo_u, hi_u, lo_v, hi_v;
		bool ok_a, ok_b;

		rnd_segment_world(sg, world, f->a, f->b);
		v3_sub(f->b, f->a, f->ba);
		f->baba = v3_dot(f->ba, f->ba);
		f->radius = sg->radius;
		f->owner = &world[sg->joint];
		ok_a = rnd_project(cam, f->a, ua, &za);
		ok_b = rnd_project(cam, f->b, ub, &zb);
		if (cam->proj == RND_PERSP) {
			double zmin = fmin(za, zb) - sg->radius;

			if (fmax(za, zb) + sg->radius <= 0) {
				f->x0 = 1;
				f->x1 = 0;
				continue;
			}
			if (!ok_a || !ok_b || zmin <= 1e-6 * sg->radius + 1e-12) {
				/* Crosses the camera plane: search the whole image. */
				f->x0 = 0;
				f->y0 = 0;
				f->x1 = (int)r->w - 1;
				f->y1 = (int)r->h - 1;
				continue;
			}
			/* A ball of radius r whose centre is seen at angle th off the axis, depth
			 * Z and distance D, images to an ellipse reaching f r / (Z cos(th + a))
			 * px from the centre's image, a = asin(r / D) (radially; less across).
			 * Z >= zmin and D >= zmin bound it, and along the axis the worst case is
			 * an end: the distance from the principal point is convex on a line. */
			{
				double alpha = asin(fmin(1.0, sg->radius / zmin)), th = 0;

				for (int e = 0; e < 2; e++) {
					const double *uv = e ? ub : ua;

					th = fmax(th, atan(hypot(uv[0] - cam->cx, uv[1] - cam->cy) /
							   cam->focal_px));
				}
				if (th + alpha > 1.4) {
					/* Near 90 degrees the bound blows up: search everything. */
					f->x0 = 0;
					f->y0 = 0;
					f->x1 = (int)r->w - 1;
					f->y1 = (int)r->h - 1;
					continue;
				}
				rad_px =
				    sg->radius * cam->focal_px / (zmin * cos(th + alpha)) + 1.0;
			}
		} else {
			rad_px = sg->radius * cam->scale_px;
		}
		lo_u = fmin(ua[0], ub[0]) - rad_px - du;
		hi_u = fmax(ua[0], ub[0]) + rad_px - du;
		lo_v = fmin(ua[1], ub[1]) - rad_px - dv;
		hi_v = fmax(ua[1], ub[1]) + rad_px - dv;
		f->x0 = (int)fmax(0, ceil(lo_u));
		f->x1 = (int)fmin((double)r->w - 1, floor(hi_u));
		f->y0 = (int)fmax(0, ceil(lo_v));
		f->y1 = (int)fmin((double)r->h - 1, floor(hi_v));
		if (hi_u < 0 || hi_v < 0 || lo_u > r->w || lo_v > r->h) {
			f->x0 = 1;
			f->x1 = 0;
		}
	}
}

/* z-buffer pass: r->depth and r->seg for this sample. */
static void visibility(struct rnd_renderer *r, const struct rnd_camera *cam, double du, double dv)
{
	size_t n = (size_t)r->w * r->h;

	for (size_t i = 0; i < n; i++) {
		r->depth[i] = INFINITY;
		r->seg[i] = -1;
	}
	for (int s = 0; s < r->body->n_segments; s++) {
		const struct seg_frame *f = &r->sf[s];

		for (int y = f->y0; y <= f->y1 && f->x0 <= f->x1; y++)
			for (int x = f->x0; x <= f->x1; x++) {
				double o[3], d[3], t;
				size_t i = (size_t)y * r->w + (size_t)x;

				rnd_pixel_ray(cam, x + du, y + dv, o, d);
				t = rnd_ray_capsule(o, d, f->a, f->b, f->radius);
				if (t > 0 && t < r->depth[i]) {
					r->depth[i] = (float)t;
					r->seg[i] = (int16_t)s;
				}
			}
	}
}

/* --- shading ------------------------------------------------------------------------ */

static double shade(const struct rnd_renderer *r, const struct rnd_camera *cam, int s,
		    const double o[3], const double d[3], double t, const double light[3])
{
	const struct seg_frame *f = &r->sf[s];
	const struct seg_look *sl = &r->sl[s];
	const struct rnd_look *lk = r->look;
	double p[3], q[3], nrm[3], pl[3], h, len, lambert, albedo;

	for (int i = 0; i < 3; i++)
		p[i] = o[i] + t * d[i];
	/* Normal: from the nearest axis point, the capsule's defining property. */
	h = f->baba > 0 ? fmax(0.0, fmin(1.0, (v3_dot(p, f->ba) - v3_dot(f->a, f->ba)) / f->baba))
			: 0.0;
	for (int i = 0; i < 3; i++) {
		q[i] = f->a[i] + h * f->ba[i];
		nrm[i] = p[i] - q[i];
	}
	len = sqrt(v3_dot(nrm, nrm));
	lambert = len > 0 ? fmax(0.0, v3_dot(nrm, light) / len) : 0.0;
	/* The texture lives in the owner's frame: p_local = R^T (p - t). */
	{
		double w[3];

		v3_sub(p, f->owner->t, w);
		for (int i = 0; i < 3; i++)
			pl[i] = f->owner->r[i] * w[0] + f->owner->r[3 + i] * w[1] +
				f->owner->r[6 + i] * w[2];
	}
	albedo = sl->albedo * (1.0 + lk->contrast * texture_at(r, sl, pl));
	albedo = fmax(0.0, fmin(1.0, albedo));
	(void)cam;
	return 255.0 * albedo * (lk->ambient + (1.0 - lk->ambient) * lambert);
}

static void shade_pass(struct rnd_renderer *r, const struct rnd_camera *cam, double du, double dv,
		       const uint8_t *bg_image, bool first)
{
	const struct rnd_look *lk = r->look;
	double light[3];

	/* The light is given in the camera frame: world = R^T l. */
	for (int i = 0; i < 3; i++)
		light[i] = cam->r[i] * lk->light[0] + cam->r[3 + i] * lk->light[1] +
			   cam->r[6 + i] * lk->light[2];
	for (unsigned y = 0; y < r->h; y++)
		for (unsigned x = 0; x < r->w; x++) {
			size_t i = (size_t)y * r->w + x;
			double v;

			if (r->seg[i] >= 0) {
				double o[3], d[3];

				rnd_pixel_ray(cam, x + du, y + dv, o, d);
				v = shade(r, cam, r->seg[i], o, d, r->depth[i], light);
			} else if (lk->background == RND_BG_IMAGE && bg_image) {
				v = bg_image[i];
			} else if (lk->background == RND_BG_TEXTURE) {
				v = r->bg_texture[i];
			} else {
				v = lk->bg_level;
			}
			r->accum[i] = first ? (float)v : r->accum[i] + (float)v;
		}
}

void rnd_render_image(struct rnd_renderer *r, const struct rnd_camera *cam,
		      const struct rnd_sample *samples, int n, const struct rnd_exposure *ex,
		      uint8_t *luma)
{
	size_t np = (size_t)r->w * r->h;
	double scale = ex->gain / (n > 0 ? n : 1);
	struct rng g;

	for (int k = 0; k < n; k++) {
		prepare_segments(r, cam, samples[k].world, samples[k].du, samples[k].dv);
		visibility(r, cam, samples[k].du, samples[k].dv);
		shade_pass(r, cam, samples[k].du, samples[k].dv, ex->background, k == 0);
	}
	rng_seed(&g, hash3(r->look->seed, 0x6e6f697365ull, ex->frame_key));
	for (size_t i = 0; i < np; i++) {
		double v = n > 0 ? r->accum[i] * scale : 0;

		if (ex->noise_sigma > 0) {
			/* Sum of four uniforms (Irwin-Hall): unit variance after scaling, within
			 * 0.01 of Gaussian in its CDF, and one generator call per pixel. */
			uint64_t b = rng_next(&g);
			double s = (double)(b & 0xffff) + (double)((b >> 16) & 0xffff) +
				   (double)((b >> 32) & 0xffff) + (double)(b >> 48);

			v += ex->noise_sigma * (s / 65535.0 - 2.0) * 1.7320508075688772;
		}
		luma[i] = (uint8_t)(v <= 0 ? 0 : v >= 255 ? 255 : lrint(v));
	}
}

void rnd_render_labels(struct rnd_renderer *r, const struct rnd_camera *cam,
		       const struct mo_xform *world, uint8_t *labels, float *depth)
{
	size_t np = (size_t)r->w * r->h;

	prepare_segments(r, cam, world, 0, 0);
	visibility(r, cam, 0, 0);
	for (size_t i = 0; i < np; i++) {
		int s = r->seg[i];

		labels[i] = (uint8_t)(s < 0 ? 0 : s >= 254 ? 255 : s + 1);
		if (depth)
			depth[i] = r->depth[i];
	}
}

void rnd_render_chroma(const struct rnd_renderer *r, const uint8_t *labels, const uint8_t *bg_cb,
		       const uint8_t *bg_cr, uint8_t *cb, uint8_t *cr)
{
	unsigned cw = (r->w + 1) / 2, ch = (r->h + 1) / 2;

	for (unsigned y = 0; y < ch; y++)
		for (unsigned x = 0; x < cw; x++) {
			size_t ci = (size_t)y * cw + x;
			int sb = 0, sr = 0, cnt = 0;
			int bb = bg_cb ? bg_cb[ci] : 128, br = bg_cr ? bg_cr[ci] : 128;

			for (unsigned dy = 0; dy < 2; dy++)
				for (unsigned dx = 0; dx < 2; dx++) {
					unsigned px = 2 * x + dx, py = 2 * y + dy;
					int l;

					if (px >= r->w || py >= r->h)
						continue;
					l = labels[(size_t)py * r->w + px];
					sb += l ? r->sl[l - 1].cb : bb;
					sr += l ? r->sl[l - 1].cr : br;
					cnt++;
				}
			cb[ci] = (uint8_t)((sb + cnt / 2) / cnt);
			cr[ci] = (uint8_t)((sr + cnt / 2) / cnt);
		}
}
