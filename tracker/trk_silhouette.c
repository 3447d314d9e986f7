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
	uint8_t *rows;     /* morphology: the row pass, w * h */
	int32_t *up, *dn;  /* column distance pass: per column the last / next site row, w each */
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
	bg->rows = xcalloc(n, 1);
	bg->up = xcalloc(width, sizeof(int32_t));
	bg->dn = xcalloc(width, sizeof(int32_t));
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
	free(bg->rows);
	free(bg->up);
	free(bg->dn);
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

/* 3x3 max (dilate != 0) or min of a 0/1 mask, edges replicated; src and dst may not alias.
 * Separable (the 3x3 square is a row of 3 then a column of 3, both with replicated edges):
 * the rows into row (w bytes of scratch per row, rows y-1..y+1 kept), then the columns, with no
 * clamping inside; the same result as the 9-tap loop it replaced at a fraction of its cost
 * (it was 9 % of the 640x480 frame). */
static void morph3(const uint8_t *src, uint8_t *dst, uint8_t *rows, unsigned w, unsigned h, int dilate)
{
	for (unsigned y = 0; y < h; y++) {
		const uint8_t *s = src + (size_t)y * w;
		uint8_t *r = rows + (size_t)y * w;

		if (w == 1) {
			r[0] = s[0];
			continue;
		}
		if (dilate) {
			r[0] = s[0] | s[1];
			for (unsigned x = 1; x + 1 < w; x++)
				r[x] = s[x - 1] | s[x] | s[x + 1];
			r[w - 1] = s[w - 2] | s[w - 1];
		} else {
			r[0] = s[0] & s[1];
			for (unsigned x = 1; x + 1 < w; x++)
				r[x] = s[x - 1] & s[x] & s[x + 1];
			r[w - 1] = s[w - 2] & s[w - 1];
		}
	}
	for (unsigned y = 0; y < h; y++) {
		const uint8_t *a = rows + (size_t)(y ? y - 1 : 0) * w, *b = rows + (size_t)y * w;
		const uint8_t *c = rows + (size_t)(y + 1 < h ? y + 1 : y) * w;
		uint8_t *d = dst + (size_t)y * w;

		if (dilate)
			for (unsigned x = 0; x < w; x++)
				d[x] = a[x] | b[x] | c[x];
		else
			for (unsigned x = 0; x < w; x++)
				d[x] = a[x] & b[x] & c[x];
	}
}

/* dst = src with every background region that does not reach the image border made
 * foreground: holes where the body's texture matches the background. (A gap enclosed by
 * limbs is filled too; it is rarer and smaller than the holes.) */
static uint32_t find_root(uint32_t *par, uint32_t k)
{
	while (par[k] != k) {
		par[k] = par[par[k]]; /* path halving */
		k = par[k];
	}
	return k;
}

static void join(uint32_t *par, uint32_t a, uint32_t b)
{
	uint32_t ra = find_root(par, a), rb = find_root(par, b);

	/* The smaller index is the root: a component's root is its first pixel in raster order. */
	if (ra < rb)
		par[rb] = ra;
	else if (rb < ra)
		par[ra] = rb;
}

/* Labels the 4-connected background components in two raster passes (union-find in
 * bg->stack) rather than a flood fill from the border: the same set, but sequential memory
 * access and no division per pixel (the flood fill was most of trk_bg_foreground). */
static void fill_holes(struct trk_bg *bg, const uint8_t *src, uint8_t *dst)
{
	unsigned w = bg->w, h = bg->h;
	size_t n = (size_t)w * h;
	uint32_t *par = bg->stack;

	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			uint32_t k = (uint32_t)((size_t)y * w + x);

			if (src[k])
				continue;
			int left = x > 0 && !src[k - 1];

			/* With the left pixel: its root directly (k is new). With the one above: unless
			 * the upper-left one is background too, which already joins left and up. */
			par[k] = left ? find_root(par, k - 1) : k;
			if (y > 0 && !src[k - w] && !(left && !src[k - w - 1]))
				join(par, k, k - w);
		}
	/* dst at a root: 0 if its component reaches the border. A root is its component's first
	 * pixel, so the last pass reads dst[root] after it is final. */
	memset(dst, 1, n);
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			uint32_t k = (uint32_t)((size_t)y * w + x);

			if ((x == 0 || y == 0 || x == w - 1 || y == h - 1) && !src[k])
				dst[find_root(par, k)] = 0;
		}
	for (uint32_t k = 0; k < (uint32_t)n; k++)
		if (!src[k])
			dst[k] = dst[find_root(par, k)];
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
	morph3(bg->tmp, mask, bg->rows, bg->w, bg->h, 1);
	morph3(mask, bg->tmp, bg->rows, bg->w, bg->h, 0);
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

/* The column pass of the squared EDT for a 0/1 input (sites where sel[] == target): for every
 * pixel the squared distance to the nearest site in its column into bg->g (FAR for a column
 * without one) and, if row != NULL, that site's row (the upper one on a tie, as edt1_arg
 * gives; -1 without one). With only 0 or FAR samples the lower envelope of edt1 is exactly
 * the nearest site's parabola, so this is the same result, from two sweeps over whole rows
 * (contiguous, all columns at once) instead of w strided edt1 calls: those were most of the
 * silhouette's cost per frame. */
static void column_pass(struct trk_bg *bg, const uint8_t *sel, uint8_t target, int32_t *row)
{
	unsigned w = bg->w, h = bg->h;
	int32_t *up = bg->up, *dn = bg->dn;
	const int32_t none = -(1 << 30);

	for (unsigned x = 0; x < w; x++)
		up[x] = none;
	/* Down: the last site at or above; stored as its row in row[] or, without row[], the
	 * distance in g for now. */
	for (unsigned y = 0; y < h; y++) {
		const uint8_t *s = sel + (size_t)y * w;
		float *g = bg->g + (size_t)y * w;

		for (unsigned x = 0; x < w; x++) {
			if ((s[x] != 0) == (target != 0))
				up[x] = (int32_t)y;
			g[x] = (float)up[x]; /* the site row above, or `none` */
		}
	}
	for (unsigned x = 0; x < w; x++)
		dn[x] = none;
	for (unsigned y = h; y-- > 0;) {
		const uint8_t *s = sel + (size_t)y * w;
		float *g = bg->g + (size_t)y * w;
		int32_t *r = row ? row + (size_t)y * w : NULL;

		for (unsigned x = 0; x < w; x++) {
			int32_t a = (int32_t)g[x], best;
			int64_t da, db;

			if ((s[x] != 0) == (target != 0))
				dn[x] = (int32_t)y;
			da = a == none ? INT64_MAX : (int64_t)y - a;
			db = dn[x] == none ? INT64_MAX : (int64_t)dn[x] - (int64_t)y;
			if (da == INT64_MAX && db == INT64_MAX) {
				g[x] = (float)FAR;
				if (r)
					r[x] = -1;
				continue;
			}
			best = da <= db ? a : dn[x];
			da = da <= db ? da : db;
			g[x] = (float)(da * da);
			if (r)
				r[x] = best;
		}
	}
}

int trk_nearest_site(struct trk_bg *bg, const uint8_t *sites, int32_t *nearest)
{
	unsigned w = bg->w, h = bg->h;
	int m = (int)(w > h ? w : h);
	int *arg = (int *)bg->stack; /* max(w, h) ints */
	int32_t *row = (int32_t *)bg->stack + m;
	int any = 0;

	/* Columns: nearest site row of every pixel. */
	for (size_t k = 0; k < (size_t)w * h && !any; k++)
		any |= sites[k] != 0;
	if (any)
		column_pass(bg, sites, 1, nearest);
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

/* Squared distance of every pixel to the nearest pixel whose mask equals `target` (with
 * inside_only, only in the rows that hold a mask pixel). */
static void edt2(struct trk_bg *bg, const uint8_t *mask, uint8_t target, int inside_only)
{
	unsigned w = bg->w, h = bg->h;

	column_pass(bg, mask, target, NULL);
	for (unsigned y = 0; y < h; y++) {
		/* inside_only: the caller reads g only where mask != 0; a row without such a pixel
		 * (most of them, beside a body) needs no row pass. */
		if (inside_only) {
			const uint8_t *r = mask + (size_t)y * w;
			unsigned x = 0;

			while (x < w && !r[x])
				x++;
			if (x == w)
				continue;
		}
		for (unsigned x = 0; x < w; x++)
			bg->f[x] = bg->g[(size_t)y * w + x];
		edt1(bg->f, bg->d, bg->v, bg->z, (int)w);
		for (unsigned x = 0; x < w; x++) {
			double d = bg->d[x];

			bg->g[(size_t)y * w + x] = (float)(d < FAR ? d : FAR); /* fmin, not a libm call */
		}
	}
}

void trk_signed_distance(struct trk_bg *bg, const uint8_t *mask, struct trk_image *out)
{
	unsigned w = bg->w, h = bg->h;
	/* Pixels more than this far from any outline all look the same: the cap keeps an empty
	 * (or full) mask finite. */
	const float cap = (float)(w + h);

	edt2(bg, mask, 1, 0); /* to the nearest foreground pixel */
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			float g = bg->g[(size_t)y * w + x];

			/* Half-pixel convention: the outline lies between the last foreground and the
			 * first background pixel centre, -0.5 and +0.5, so the map has slope 1 across. */
			float r = sqrtf(g);

			out->data[(size_t)y * out->stride + x] = g > 0 ? (r < cap ? r : cap) - 0.5f : 0;
		}
	edt2(bg, mask, 0, 1); /* to the nearest background pixel, read inside only */
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			float g = bg->g[(size_t)y * w + x];

			float r = sqrtf(g);

			if (mask[(size_t)y * w + x])
				out->data[(size_t)y * out->stride + x] = -((r < cap ? r : cap) - 0.5f);
		}
}
