/* SPDX-License-Identifier: MIT */
/* trk_silhouette: a background model of the empty scene, the foreground mask of a frame and its
 * signed distance map, which anchor the tracked body's outline to the image.
 *
 * The kiosk sees a fixed camera and a fixed scene, so a few frames of the empty scene give each
 * pixel's mean and spread. A frame's foreground is where it departs from that by more than a
 * threshold; the mask is closed (3x3 dilation then erosion) and its holes filled because a
 * textured body has pixels that happen to match the background. The signed distance to the mask's outline (Felzenszwalb
 * and Huttenlocher's exact squared EDT, twice) is what the tracker's silhouette rows measure:
 * it is linear across the outline, so a Gauss-Newton step on it has a wide capture range,
 * unlike the texture whose gradients reach a few pixels at most. */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"

struct trk_bg {
	unsigned w, h;
	size_t n;          /* frames added */
	double *sum, *sum2;
	float *mean, *sd;
	uint8_t *tmp;      /* morphology scratch */
	double *f, *d, *z; /* EDT scratch, max(w, h) + 1 */
	int *v;
	float *g;          /* squared distances, w * h */
	uint32_t *stack;   /* flood fill, w * h */
};

int trk_bg_create(unsigned width, unsigned height, struct trk_bg **out)
{
	struct trk_bg *bg;
	size_t n = (size_t)width * height, m = (width > height ? width : height) + 1;

	if (!width || !height || width > 16384 || height > 16384) {
		log_error("background model of %ux%u pixels", width, height);
		return -EINVAL;
	}
	bg = xcalloc(1, sizeof(*bg));
	bg->w = width;
	bg->h = height;
	bg->sum = xcalloc(n, sizeof(double));
	bg->sum2 = xcalloc(n, sizeof(double));
	bg->mean = xcalloc(n, sizeof(float));
	bg->sd = xcalloc(n, sizeof(float));
	bg->tmp = xcalloc(n, 1);
	bg->g = xcalloc(n, sizeof(float));
	bg->stack = xcalloc(n + 2 * m, sizeof(uint32_t));
	bg->f = xcalloc(m, sizeof(double));
	bg->d = xcalloc(m, sizeof(double));
	bg->z = xcalloc(m + 1, sizeof(double));
	bg->v = xcalloc(m, sizeof(int));
	*out = bg;
	return 0;
}

void trk_bg_destroy(struct trk_bg *bg)
{
	if (!bg)
		return;
	free(bg->sum);
	free(bg->sum2);
	free(bg->mean);
	free(bg->sd);
	free(bg->tmp);
	free(bg->g);
	free(bg->stack);
	free(bg->f);
	free(bg->d);
	free(bg->z);
	free(bg->v);
	free(bg);
}

static int check_size(const struct trk_bg *bg, const struct frame *f)
{
	if (f->width != bg->w || f->height != bg->h) {
		log_error("frame is %ux%u, the background model is %ux%u", f->width, f->height,
			  bg->w, bg->h);
		return -EINVAL;
	}
	return 0;
}

int trk_bg_add(struct trk_bg *bg, const struct frame *f)
{
	int rc = check_size(bg, f);

	if (rc)
		return rc;
	for (unsigned y = 0; y < bg->h; y++)
		for (unsigned x = 0; x < bg->w; x++) {
			size_t k = (size_t)y * bg->w + x;
			double v = f->luma[(size_t)y * f->stride + x];

			bg->sum[k] += v;
			bg->sum2[k] += v * v;
		}
	bg->n++;
	for (size_t k = 0; k < (size_t)bg->w * bg->h; k++) {
		double m = bg->sum[k] / (double)bg->n, var = bg->sum2[k] / (double)bg->n - m * m;

		bg->mean[k] = (float)m;
		bg->sd[k] = (float)sqrt(var > 0 ? var : 0);
	}
	return 0;
}

void trk_bg_set_flat(struct trk_bg *bg, double level)
{
	for (size_t k = 0; k < (size_t)bg->w * bg->h; k++) {
		bg->mean[k] = (float)level;
		bg->sd[k] = 0;
	}
	bg->n = 1;
}

size_t trk_bg_frames(const struct trk_bg *bg)
{
	return bg->n;
}

void trk_bg_size(const struct trk_bg *bg, unsigned *width, unsigned *height)
{
	*width = bg->w;
	*height = bg->h;
}

/* 3x3 max (dilate != 0) or min of a 0/1 mask, edges replicated; src and dst may not alias. */
static void morph3(const uint8_t *src, uint8_t *dst, unsigned w, unsigned h, int dilate)
{
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			int acc = dilate ? 0 : 1;

			for (int dy = -1; dy <= 1; dy++)
				for (int dx = -1; dx <= 1; dx++) {
					long yy = (long)y + dy, xx = (long)x + dx;

					yy = yy < 0 ? 0 : (yy >= (long)h ? (long)h - 1 : yy);
					xx = xx < 0 ? 0 : (xx >= (long)w ? (long)w - 1 : xx);
					if (dilate)
						acc |= src[(size_t)yy * w + (size_t)xx];
					else
						acc &= src[(size_t)yy * w + (size_t)xx];
				}
			dst[(size_t)y * w + x] = (uint8_t)acc;
		}
}

/* dst = src with every background region that does not reach the image border made
 * foreground: holes where the body's texture matches the background. (A gap enclosed by
 * limbs is filled too; it is rarer and smaller than the holes.) */
static void fill_holes(struct trk_bg *bg, const uint8_t *src, uint8_t *dst)
{
	unsigned w = bg->w, h = bg->h;
	size_t top = 0, n = (size_t)w * h;

	/* dst: 1 foreground or not yet reached, 0 background reached from the border */
	memset(dst, 1, n);
	for (size_t k = 0; k < n; k++) {
		unsigned x = (unsigned)(k % w), y = (unsigned)(k / w);

		if ((x == 0 || y == 0 || x == w - 1 || y == h - 1) && !src[k]) {
			dst[k] = 0;
			bg->stack[top++] = (uint32_t)k;
		}
	}
	while (top) {
		size_t k = bg->stack[--top];
		unsigned x = (unsigned)(k % w), y = (unsigned)(k / w);
		size_t nb[4];
		int m = 0;

		if (x > 0)
			nb[m++] = k - 1;
		if (x + 1 < w)
			nb[m++] = k + 1;
		if (y > 0)
			nb[m++] = k - w;
		if (y + 1 < h)
			nb[m++] = k + w;
		for (int i = 0; i < m; i++)
			if (dst[nb[i]] && !src[nb[i]]) {
				dst[nb[i]] = 0;
				bg->stack[top++] = (uint32_t)nb[i];
			}
	}
}

int trk_bg_foreground(struct trk_bg *bg, const struct frame *f, double threshold, uint8_t *mask)
{
	int rc = check_size(bg, f);
	size_t count = 0;

	if (rc)
		return rc;
	if (!bg->n) {
		log_error("the background model has no frame");
		return -ENODATA;
	}
	for (unsigned y = 0; y < bg->h; y++)
		for (unsigned x = 0; x < bg->w; x++) {
			size_t k = (size_t)y * bg->w + x;
			float d = fabsf((float)f->luma[(size_t)y * f->stride + x] - bg->mean[k]);

			/* 3 sigma of the pixel's own spread on top: sensor noise and flicker. */
			bg->tmp[k] = d > (float)threshold + 3 * bg->sd[k];
		}
	/* Close: a textured body has pixels that match the background by chance. */
	morph3(bg->tmp, mask, bg->w, bg->h, 1);
	morph3(mask, bg->tmp, bg->w, bg->h, 0);
	fill_holes(bg, bg->tmp, mask);
	for (size_t k = 0; k < (size_t)bg->w * bg->h; k++)
		count += mask[k];
	return (int)(count > (size_t)INT32_MAX ? INT32_MAX : count);
}

/* Felzenszwalb-Huttenlocher: d[p] = min_q (p - q)^2 + f[q] over n samples. An empty sample
 * is FAR (finite, so no inf - inf arises); any real sample dominates it. */
#define FAR 1e20
static void edt1(const double *f, double *d, int *v, double *z, int n)
{
	int k = 0;

	v[0] = 0;
	z[0] = -HUGE_VAL;
	z[1] = HUGE_VAL;
	for (int q = 1; q < n; q++) {
		double s;

		for (;;) {
			int p = v[k];

			s = ((f[q] + (double)q * q) - (f[p] + (double)p * p)) / (2.0 * (q - p));
			if (s <= z[k] && k > 0) {
				k--;
				continue;
			}
			break;
		}
		k++;
		v[k] = q;
		z[k] = s;
		z[k + 1] = HUGE_VAL;
	}
	k = 0;
	for (int q = 0; q < n; q++) {
		while (z[k + 1] < q)
			k++;
		double dq = q - v[k];

		d[q] = dq * dq + f[v[k]];
	}
}

/* edt1 that also gives the sample each minimum comes from. */
static void edt1_arg(const double *f, double *d, int *arg, int *v, double *z, int n)
{
	int k = 0;

	v[0] = 0;
	z[0] = -HUGE_VAL;
	z[1] = HUGE_VAL;
	for (int q = 1; q < n; q++) {
		double s;

		for (;;) {
			int p = v[k];

			s = ((f[q] + (double)q * q) - (f[p] + (double)p * p)) / (2.0 * (q - p));
			if (s <= z[k] && k > 0) {
				k--;
				continue;
			}
			break;
		}
		k++;
		v[k] = q;
		z[k] = s;
		z[k + 1] = HUGE_VAL;
	}
	k = 0;
	for (int q = 0; q < n; q++) {
		while (z[k + 1] < q)
			k++;
		double dq = q - v[k];

		d[q] = dq * dq + f[v[k]];
		arg[q] = v[k];
	}
}

int trk_nearest_site(struct trk_bg *bg, const uint8_t *sites, int32_t *nearest)
{
	unsigned w = bg->w, h = bg->h;
	int m = (int)(w > h ? w : h);
	int *arg = (int *)bg->stack; /* max(w, h) ints */
	int32_t *row = (int32_t *)bg->stack + m;
	int any = 0;

	/* Columns: nearest site row of every pixel (row[] = w * h entries after arg). */
	for (unsigned x = 0; x < w; x++) {
		for (unsigned y = 0; y < h; y++) {
			bg->f[y] = sites[(size_t)y * w + x] ? 0 : FAR;
			any |= sites[(size_t)y * w + x] != 0;
		}
		edt1_arg(bg->f, bg->d, arg, bg->v, bg->z, (int)h);
		for (unsigned y = 0; y < h; y++) {
			bg->g[(size_t)y * w + x] = (float)fmin(bg->d[y], FAR);
			nearest[(size_t)y * w + x] = arg[y];
		}
	}
	if (!any) {
		for (size_t k = 0; k < (size_t)w * h; k++)
			nearest[k] = -1;
		return -ENODATA;
	}
	for (unsigned y = 0; y < h; y++) {
		for (unsigned x = 0; x < w; x++) {
			bg->f[x] = bg->g[(size_t)y * w + x];
			row[x] = nearest[(size_t)y * w + x];
		}
		edt1_arg(bg->f, bg->d, arg, bg->v, bg->z, (int)w);
		for (unsigned x = 0; x < w; x++)
			nearest[(size_t)y * w + x] = row[arg[x]] * (int32_t)w + arg[x];
	}
	return 0;
}

/* Squared distance of every pixel to the nearest pixel whose mask equals `target`. */
static void edt2(struct trk_bg *bg, const uint8_t *mask, uint8_t target)
{
	unsigned w = bg->w, h = bg->h;

	for (unsigned x = 0; x < w; x++) {
		for (unsigned y = 0; y < h; y++)
			bg->f[y] = mask[(size_t)y * w + x] == target ? 0 : FAR;
		edt1(bg->f, bg->d, bg->v, bg->z, (int)h);
		for (unsigned y = 0; y < h; y++)
			bg->g[(size_t)y * w + x] = (float)fmin(bg->d[y], FAR);
	}
	for (unsigned y = 0; y < h; y++) {
		for (unsigned x = 0; x < w; x++)
			bg->f[x] = bg->g[(size_t)y * w + x];
		edt1(bg->f, bg->d, bg->v, bg->z, (int)w);
		for (unsigned x = 0; x < w; x++)
			bg->g[(size_t)y * w + x] = (float)fmin(bg->d[x], FAR);
	}
}

void trk_signed_distance(struct trk_bg *bg, const uint8_t *mask, struct trk_image *out)
{
	unsigned w = bg->w, h = bg->h;
	/* Pixels more than this far from any outline all look the same: the cap keeps an empty
	 * (or full) mask finite. */
	const float cap = (float)(w + h);

	edt2(bg, mask, 1); /* to the nearest foreground pixel */
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			float g = bg->g[(size_t)y * w + x];

			/* Half-pixel convention: the outline lies between the last foreground and the
			 * first background pixel centre, -0.5 and +0.5, so the map has slope 1 across. */
			out->data[(size_t)y * out->stride + x] = g > 0 ? fminf(sqrtf(g), cap) - 0.5f : 0;
		}
	edt2(bg, mask, 0); /* to the nearest background pixel */
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			float g = bg->g[(size_t)y * w + x];

			if (mask[(size_t)y * w + x])
				out->data[(size_t)y * out->stride + x] = -(fminf(sqrtf(g), cap) - 0.5f);
		}
}
