/* SPDX-License-Identifier: MIT */
/* trk_image: float images with aligned rows, binomial smoothing, pyramid steps, gradients, warping.
 *
 * Loops run over whole rows with unit stride and no calls, so the compiler vectorizes them
 * (tracker/module.mk builds this module with -O3 and reassociation allowed). Edges are
 * handled outside the inner loops: rows by clamped row pointers, columns by a padded copy. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "tracker/trk_private.h"

#define ALIGN_FLOATS (TRK_ALIGN / sizeof(float))
#define MAX_SIDE 32768u

void *trk_alloc_aligned(size_t bytes)
{
	void *p = NULL;

	if (posix_memalign(&p, TRK_ALIGN, bytes ? bytes : TRK_ALIGN) != 0) {
		log_error("out of memory allocating %zu bytes", bytes);
		abort();
	}
	return p;
}

void trk_prefault(void *zeroed, size_t bytes)
{
	/* volatile: a store of a zero into memory known to be zero could be dropped. 4096: the
	 * smallest page size; larger pages only take more stores. */
	volatile unsigned char *b = zeroed;

	for (size_t i = 0; i < bytes; i += 4096)
		b[i] = 0;
}

int trk_image_create(struct trk_image *img, unsigned width, unsigned height)
{
	memset(img, 0, sizeof(*img));
	if (width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE)
		return -EINVAL;
	img->width = width;
	img->height = height;
	img->stride = (width + ALIGN_FLOATS - 1) / ALIGN_FLOATS * ALIGN_FLOATS;
	img->data = trk_alloc_aligned(img->stride * height * sizeof(float));
	memset(img->data, 0, img->stride * height * sizeof(float));
	return 0;
}

void trk_image_destroy(struct trk_image *img)
{
	free(img->data);
	memset(img, 0, sizeof(*img));
}

void trk_image_from_luma(struct trk_image *dst, const uint8_t *luma, size_t luma_stride)
{
	for (unsigned y = 0; y < dst->height; y++) {
		const uint8_t *restrict s = luma + y * luma_stride;
		float *restrict d = dst->data + y * dst->stride;

		for (unsigned x = 0; x < dst->width; x++)
			d[x] = s[x];
	}
}

static const float *row_clamped(const struct trk_image *img, long y)
{
	if (y < 0)
		y = 0;
	if (y >= (long)img->height)
		y = (long)img->height - 1;
	return img->data + (size_t)y * img->stride;
}

/* The vertical [1 4 6 4 1] (unnormalized) of row y into buf[0..w-1], then the two edge
 * pixels replicated into buf[-2], buf[-1], buf[w], buf[w+1]. */
TRK_HOT static void vertical5(const struct trk_image *src, long y, float *buf)
{
	const float *restrict r0 = row_clamped(src, y - 2), *restrict r1 = row_clamped(src, y - 1);
	const float *restrict r2 = row_clamped(src, y), *restrict r3 = row_clamped(src, y + 1);
	const float *restrict r4 = row_clamped(src, y + 2);
	float *restrict b = buf;
	unsigned w = src->width;

	for (unsigned x = 0; x < w; x++)
		b[x] = r0[x] + r4[x] + 4.0f * (r1[x] + r3[x]) + 6.0f * r2[x];
	buf[-2] = buf[-1] = buf[0];
	buf[w] = buf[w + 1] = buf[w - 1];
}

TRK_HOT void trk_smooth(const struct trk_image *src, struct trk_image *dst, float *scratch)
{
	float *buf = scratch + 2;

	for (unsigned y = 0; y < src->height; y++) {
		float *restrict d = dst->data + y * dst->stride;
		/* Shifted views of the padded row: unsigned x - 2 would wrap. */
		const float *restrict m2 = buf - 2, *restrict m1 = buf - 1, *restrict b = buf;
		const float *restrict p1 = buf + 1, *restrict p2 = buf + 2;

		vertical5(src, y, buf);
		for (unsigned x = 0; x < src->width; x++)
			d[x] = (m2[x] + p2[x] + 4.0f * (m1[x] + p1[x]) + 6.0f * b[x]) * (1.0f / 256);
	}
}

TRK_HOT void trk_pyr_down(const struct trk_image *src, struct trk_image *dst, float *scratch)
{
	float *buf = scratch + 2;

	for (unsigned j = 0; j < dst->height; j++) {
		float *restrict d = dst->data + j * dst->stride;
		const float *restrict m2 = buf - 2, *restrict m1 = buf - 1, *restrict b = buf;
		const float *restrict p1 = buf + 1, *restrict p2 = buf + 2;

		vertical5(src, 2l * j, buf);
		for (unsigned i = 0; i < dst->width; i++) {
			unsigned x = 2 * i;

			d[i] = (m2[x] + p2[x] + 4.0f * (m1[x] + p1[x]) + 6.0f * b[x]) * (1.0f / 256);
		}
	}
}

void trk_gradient(const struct trk_image *src, struct trk_image *gx, struct trk_image *gy)
{
	unsigned w = src->width, h = src->height;

	for (unsigned y = 0; y < h; y++) {
		const float *restrict r = src->data + y * src->stride;
		/* One-sided at the top and bottom rows: the same slope for a ramp. */
		const float *restrict up = row_clamped(src, (long)y - 1);
		const float *restrict dn = row_clamped(src, (long)y + 1);
		float scale_y = (y == 0 || y == h - 1) ? 1.0f : 0.5f;
		float *restrict dx = gx->data + y * gx->stride;
		float *restrict dy = gy->data + y * gy->stride;

		if (h == 1)
			scale_y = 0;
		for (unsigned x = 0; x < w; x++)
			dy[x] = (dn[x] - up[x]) * scale_y;
		if (w == 1) {
			dx[0] = 0;
			continue;
		}
		for (unsigned x = 1; x + 1 < w; x++)
			dx[x] = (r[x + 1] - r[x - 1]) * 0.5f;
		dx[0] = r[1] - r[0];
		dx[w - 1] = r[w - 1] - r[w - 2];
	}
}

void trk_temporal_diff(const struct trk_image *i0, const struct trk_image *i1, struct trk_image *it)
{
	for (unsigned y = 0; y < i0->height; y++) {
		const float *restrict a = i0->data + y * i0->stride;
		const float *restrict b = i1->data + y * i1->stride;
		float *restrict d = it->data + y * it->stride;

		for (unsigned x = 0; x < i0->width; x++)
			d[x] = a[x] - b[x];
	}
}

static int inside(const struct trk_image *src, double x, double y)
{
	return x >= 0 && y >= 0 && x <= src->width - 1.0 && y <= src->height - 1.0;
}

/* The inner loop of trk_warp_row when every sample is inside: no tests, one gather per
 * corner. int, not unsigned, indices: there is no vector unsigned-to-float conversion
 * before AVX-512, and gathers take 32-bit offsets. */
TRK_HOT static void warp_span(const float *restrict data, int st, int n, float x0, float dx, float y0,
			      float dy, float *restrict out, int xmax, int ymax)
{
	for (int i = 0; i < n; i++) {
		float x = x0 + (float)i * dx, y = y0 + (float)i * dy;
		int ix = (int)x, iy = (int)y;

		ix = ix > xmax ? xmax : ix;
		iy = iy > ymax ? ymax : iy;
		float ax = x - (float)ix, ay = y - (float)iy;
		int k = iy * st + ix;
		float p00 = data[k], p01 = data[k + 1], p10 = data[k + st], p11 = data[k + st + 1];
		float top = p00 + ax * (p01 - p00), bot = p10 + ax * (p11 - p10);

		out[i] = top + ay * (bot - top);
	}
}

TRK_HOT size_t trk_warp_row(const struct trk_image *src, double sx, double sy, double dsx, double dsy,
		    unsigned n, float *out, float outside)
{
	const float *restrict data = src->data;
	size_t stride = src->stride;
	int xmax = (int)src->width - 2, ymax = (int)src->height - 2;
	size_t n_out = 0;

	if (n == 0)
		return 0;
	if (xmax < 0 || ymax < 0) { /* a 1-pixel-wide image has nothing to interpolate between */
		for (unsigned i = 0; i < n; i++)
			out[i] = outside;
		return n;
	}
	/* The samples lie on a segment: if both ends are inside, all are, and the loop needs
	 * no tests. The index clamp keeps x = width-1 exactly on the last pixel (weight 1). */
	if (inside(src, sx, sy) && inside(src, sx + (n - 1) * dsx, sy + (n - 1) * dsy)) {
		warp_span(data, (int)stride, (int)n, (float)sx, (float)dsx, (float)sy, (float)dsy, out,
			  xmax, ymax);
		return 0;
	}
	for (unsigned i = 0; i < n; i++) {
		double x = sx + i * dsx, y = sy + i * dsy;

		if (!inside(src, x, y)) {
			out[i] = outside;
			n_out++;
			continue;
		}
		int ix = (int)x, iy = (int)y;

		ix = ix > xmax ? xmax : ix;
		iy = iy > ymax ? ymax : iy;
		float ax = (float)(x - ix), ay = (float)(y - iy);
		const float *p = data + (size_t)iy * stride + ix;
		float top = p[0] + ax * (p[1] - p[0]);
		float bot = p[stride] + ax * (p[stride + 1] - p[stride]);

		out[i] = top + ay * (bot - top);
	}
	return n_out;
}

size_t trk_warp_affine(const struct trk_image *src, const struct trk_affine_map *map,
		       struct trk_image *dst, float outside)
{
	const double *m = map->m;
	size_t n_out = 0;

	for (unsigned y = 0; y < dst->height; y++)
		n_out += trk_warp_row(src, m[1] * y + m[2], m[4] * y + m[5], m[0], m[3], dst->width,
				      dst->data + y * dst->stride, outside);
	return n_out;
}
