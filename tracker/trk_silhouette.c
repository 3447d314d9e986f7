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
#include "tracker/trk_private.h"

struct trk_bg {
	unsigned w, h;
	size_t n;          /* frames added */
	int gain;          /* trk_bg_set_gain: each frame's exposure against the model is divided out */
	double last_gain;  /* of the last trk_bg_foreground */
	double *sum, *sum2;
	float *mean, *sd;
	uint8_t *tmp;      /* morphology scratch */
	uint8_t *rows;     /* morphology: the row pass, w * h */
	int32_t *up, *dn;  /* column distance pass: per column the last / next site row, w each */
	int32_t *colup;    /* column distance pass: per pixel the last site row at or above, w * h */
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
	bg->colup = xcalloc(n, sizeof(int32_t));
	bg->g = xcalloc(n, sizeof(float));
	bg->stack = xcalloc(n + 2 * m, sizeof(uint32_t));
	bg->f = xcalloc(m, sizeof(double));
	bg->d = xcalloc(m, sizeof(double));
	bg->z = xcalloc(m + 1, sizeof(double));
	bg->v = xcalloc(m, sizeof(int));
	/* The per-frame scratch, so that the first frame's foreground and distances do not fault
	 * its pages in (trk_prefault). */
	trk_prefault(bg->tmp, n);
	trk_prefault(bg->rows, n);
	trk_prefault(bg->colup, n * sizeof(int32_t));
	trk_prefault(bg->g, n * sizeof(float));
	trk_prefault(bg->stack, (n + 2 * m) * sizeof(uint32_t));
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
	free(bg->colup);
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

/* The pyramid's binomial weights (trk_pyr_down), clamped at the borders. */
static float half_sample(const float *src, unsigned w, unsigned h, unsigned x, unsigned y)
{
	static const float k[5] = { 1, 4, 6, 4, 1 };
	float s = 0;

	for (int j = -2; j <= 2; j++) {
		long yy = (long)y * 2 + j;
		yy = yy < 0 ? 0 : yy >= (long)h ? (long)h - 1 : yy;
		for (int i = -2; i <= 2; i++) {
			long xx = (long)x * 2 + i;
			xx = xx < 0 ? 0 : xx >= (long)w ? (long)w - 1 : xx;
			s += k[j + 2] * k[i + 2] * src[(size_t)yy * w + (size_t)xx];
		}
	}
	return s * (1.0f / 256);
}

int trk_bg_half(const struct trk_bg *src, struct trk_bg *dst)
{
	if (dst->w != (src->w + 1) / 2 || dst->h != (src->h + 1) / 2) {
		log_error("background at half size: %ux%u for %ux%u", dst->w, dst->h, src->w, src->h);
		return -EINVAL;
	}
	if (!src->n) {
		log_error("background at half size: no background frame");
		return -ENODATA;
	}
	for (unsigned y = 0; y < dst->h; y++)
		for (unsigned x = 0; x < dst->w; x++) {
			size_t k = (size_t)y * dst->w + x;
			double m = half_sample(src->mean, src->w, src->h, x, y);
			double sd = half_sample(src->sd, src->w, src->h, x, y);

			dst->mean[k] = (float)m;
			dst->sd[k] = (float)sd;
			/* as if the same frames had been added, so trk_bg_add can go on */
			dst->sum[k] = m * (double)src->n;
			dst->sum2[k] = (sd * sd + m * m) * (double)src->n;
		}
	dst->n = src->n;
	/* a take's background divides each frame's exposure out (trk_bg_set_gain): so must its half */
	dst->gain = src->gain;
	dst->last_gain = 1;
	return 0;
}

void trk_bg_set_gain(struct trk_bg *bg, int on)
{
	bg->gain = on;
	bg->last_gain = 1;
}

double trk_bg_last_gain(const struct trk_bg *bg)
{
	return bg->gain ? bg->last_gain : 1;
}

/* The frame's exposure against the model: the median of I / mean over every 4th pixel of every
 * 4th row whose mean is above 16 (dark pixels give noisy ratios), from a histogram of 1/512
 * steps over [0.25, 2.25) on the stack: no allocation. The person covers less than half the
 * frame, so the median is the scene's. 1 if too few pixels qualify. */
#define GAIN_BINS 1024
static double frame_gain(const struct trk_bg *bg, const struct frame *f)
{
	unsigned hist[GAIN_BINS] = { 0 }, total = 0, acc = 0;

	for (unsigned y = 0; y < bg->h; y += 4)
		for (unsigned x = 0; x < bg->w; x += 4) {
			float m = bg->mean[(size_t)y * bg->w + x];

			if (m <= 16)
				continue;
			double r = (f->luma[(size_t)y * f->stride + x] / m - 0.25) * 512;

			if (r >= 0 && r < GAIN_BINS) {
				hist[(int)r]++;
				total++;
			}
		}
	if (total < 16)
		return 1;
	for (int b = 0; b < GAIN_BINS; b++) {
		acc += hist[b];
		if (2 * acc >= total)
			return 0.25 + (b + 0.5) / 512;
	}
	return 1;
}

int trk_bg_set_model(struct trk_bg *bg, const float *mean, const float *sd, size_t frames)
{
	if (!frames) {
		log_error("background model from no frame");
		return -EINVAL;
	}
	for (size_t k = 0; k < (size_t)bg->w * bg->h; k++) {
		double m = mean[k], s = sd[k] > 0 ? sd[k] : 0;

		bg->mean[k] = (float)m;
		bg->sd[k] = (float)s;
		/* The sums the model would have after `frames` frames of it, so that a later
		 * trk_bg_add extends it instead of starting over. */
		bg->sum[k] = m * (double)frames;
		bg->sum2[k] = (s * s + m * m) * (double)frames;
	}
	bg->n = frames;
	return 0;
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

/* A rectangle of pixels, corners included; the work of a frame is confined to the box around
 * its foreground (a body covers a tenth of a 640x480 frame, its box a fifth). */
struct box {
	unsigned x0, y0, x1, y1;
};

/* First / last index in [a, b] with p[i] != 0, 8 bytes at a time; b + 1 / a - 1 if none (as
 * unsigned: callers check against the bounds). */
static unsigned first_set(const uint8_t *p, unsigned a, unsigned b)
{
	while (a + 8 <= b + 1) {
		uint64_t v;

		memcpy(&v, p + a, 8);
		if (v)
			break;
		a += 8;
	}
	while (a <= b && !p[a])
		a++;
	return a;
}

static unsigned last_set(const uint8_t *p, unsigned a, unsigned b)
{
	while (b + 1 >= a + 8) {
		uint64_t v;

		memcpy(&v, p + b - 7, 8);
		if (v)
			break;
		if (b < 8)
			return a - 1;
		b -= 8;
	}
	while (b + 1 > a && !p[b])
		b--;
	return b + 1 > a ? b : a - 1;
}

/* The box of the pixels with m != 0 (w x h, stride w); 0 if there is none. */
static int mask_box(const uint8_t *m, unsigned w, unsigned h, struct box *b)
{
	int any = 0;

	for (unsigned y = 0; y < h; y++) {
		const uint8_t *r = m + (size_t)y * w;
		unsigned a = first_set(r, 0, w - 1);

		if (a >= w)
			continue;
		unsigned e = last_set(r, a, w - 1);

		if (!any) {
			*b = (struct box){ a, y, e, y };
			any = 1;
		}
		b->x0 = a < b->x0 ? a : b->x0;
		b->x1 = e > b->x1 ? e : b->x1;
		b->y1 = y;
	}
	return any;
}

/* b grown by g pixels on every side, within the w x h image. */
static struct box grow(const struct box *b, unsigned g, unsigned w, unsigned h)
{
	return (struct box){ b->x0 > g ? b->x0 - g : 0, b->y0 > g ? b->y0 - g : 0,
			     b->x1 + g < w ? b->x1 + g : w - 1, b->y1 + g < h ? b->y1 + g : h - 1 };
}

/* 3x3 max (dilate != 0) or min of a 0/1 mask inside box b (stride w), its edges replicated;
 * src and dst may not alias. Separable (the 3x3 square is a row of 3 then a column of 3, both
 * with replicated edges): the rows into `rows`, then the columns. trk_bg_foreground gives it
 * the mask's box grown by 2, whose edge rows and columns are background unless they are the
 * image's: so replicating the box's edges is replicating the image's, and the result is the
 * whole-image closing's. */
static void morph3(const uint8_t *src, uint8_t *dst, uint8_t *rows, unsigned w, const struct box *b, int dilate)
{
	unsigned x0 = b->x0, x1 = b->x1;

	for (unsigned y = b->y0; y <= b->y1; y++) {
		const uint8_t *s = src + (size_t)y * w;
		uint8_t *r = rows + (size_t)y * w;

		if (x0 == x1) {
			r[x0] = s[x0];
			continue;
		}
		if (dilate) {
			r[x0] = s[x0] | s[x0 + 1];
			for (unsigned x = x0 + 1; x < x1; x++)
				r[x] = s[x - 1] | s[x] | s[x + 1];
			r[x1] = s[x1 - 1] | s[x1];
		} else {
			r[x0] = s[x0] & s[x0 + 1];
			for (unsigned x = x0 + 1; x < x1; x++)
				r[x] = s[x - 1] & s[x] & s[x + 1];
			r[x1] = s[x1 - 1] & s[x1];
		}
	}
	for (unsigned y = b->y0; y <= b->y1; y++) {
		const uint8_t *a = rows + (size_t)(y > b->y0 ? y - 1 : y) * w, *m = rows + (size_t)y * w;
		const uint8_t *c = rows + (size_t)(y < b->y1 ? y + 1 : y) * w;
		uint8_t *d = dst + (size_t)y * w;

		if (dilate)
			for (unsigned x = x0; x <= x1; x++)
				d[x] = a[x] | m[x] | c[x];
		else
			for (unsigned x = x0; x <= x1; x++)
				d[x] = a[x] & m[x] & c[x];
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
 * access and no division per pixel. Only inside box b, whose edges stand for the border: the
 * caller's box holds the foreground with a margin of background, and that margin is connected
 * to the image border around the outside of the box. dst is written inside b only. */
static void fill_holes(struct trk_bg *bg, const uint8_t *src, uint8_t *dst, const struct box *b)
{
	unsigned w = bg->w;
	uint32_t *par = bg->stack;

	for (unsigned y = b->y0; y <= b->y1; y++)
		for (unsigned x = b->x0; x <= b->x1; x++) {
			uint32_t k = (uint32_t)((size_t)y * w + x);

			if (src[k])
				continue;
			int left = x > b->x0 && !src[k - 1];

			/* With the left pixel: its root directly (k is new). With the one above: unless
			 * the upper-left one is background too, which already joins left and up. */
			par[k] = left ? find_root(par, k - 1) : k;
			if (y > b->y0 && !src[k - w] && !(left && !src[k - w - 1]))
				join(par, k, k - w);
		}
	/* dst at a root: 0 if its component reaches the border. A root is its component's first
	 * pixel, so the last pass reads dst[root] after it is final. */
	for (unsigned y = b->y0; y <= b->y1; y++)
		memset(dst + (size_t)y * w + b->x0, 1, b->x1 - b->x0 + 1);
	for (unsigned y = b->y0; y <= b->y1; y++)
		for (unsigned x = b->x0; x <= b->x1; x++) {
			uint32_t k = (uint32_t)((size_t)y * w + x);

			if ((x == b->x0 || y == b->y0 || x == b->x1 || y == b->y1) && !src[k])
				dst[find_root(par, k)] = 0;
		}
	for (unsigned y = b->y0; y <= b->y1; y++)
		for (unsigned x = b->x0; x <= b->x1; x++) {
			uint32_t k = (uint32_t)((size_t)y * w + x);

			if (!src[k])
				dst[k] = dst[find_root(par, k)];
		}
}

int trk_bg_foreground(struct trk_bg *bg, const struct frame *f, double threshold, uint8_t *mask)
{
	int rc = check_size(bg, f);
	unsigned w = bg->w, h = bg->h;
	size_t count = 0;
	struct box b;

	if (rc)
		return rc;
	if (!bg->n) {
		log_error("the background model has no frame");
		return -ENODATA;
	}
	float g = 1;

	if (bg->gain) {
		bg->last_gain = frame_gain(bg, f);
		g = (float)bg->last_gain;
	}
	for (unsigned y = 0; y < h; y++) {
		const uint8_t *restrict l = f->luma + (size_t)y * f->stride;
		const float *restrict mean = bg->mean + (size_t)y * w, *restrict sd = bg->sd + (size_t)y * w;
		uint8_t *restrict t = bg->tmp + (size_t)y * w;

		for (unsigned x = 0; x < w; x++) {
			float d = fabsf((float)l[x] - g * mean[x]);

			/* 3 sigma of the pixel's own spread on top: sensor noise and flicker. */
			t[x] = d > (float)threshold + 3 * g * sd[x];
		}
	}
	memset(mask, 0, (size_t)w * h);
	if (!mask_box(bg->tmp, w, h, &b))
		return 0;
	/* Close: a textured body has pixels that match the background by chance. Outside the
	 * box grown by 2 both steps give 0 (the dilation reaches 1 pixel out, the erosion keeps
	 * within it), and on its edges the input and the dilation are background. */
	b = grow(&b, 2, w, h);
	morph3(bg->tmp, mask, bg->rows, w, &b, 1);
	morph3(mask, bg->tmp, bg->rows, w, &b, 0);
	fill_holes(bg, bg->tmp, mask, &b);
	for (unsigned y = b.y0; y <= b.y1; y++)
		for (unsigned x = b.x0; x <= b.x1; x++)
			count += mask[(size_t)y * w + x];
	return (int)(count > (size_t)INT32_MAX ? INT32_MAX : count);
}

/* Felzenszwalb-Huttenlocher: the lower envelope of the parabolas (q - p)^2 + f[p] over the
 * samples p in [lo, hi], at q in [a, b]: d[q] and, with arg, the p it comes from. Indices are
 * the row's own (f, d, arg are whole rows), so the arithmetic is that of the whole-row
 * transform whatever the range. An empty sample is FAR (finite, so no inf - inf arises): it
 * never gives the minimum at a pixel while a real sample is in range, so a range that leaves
 * out only FAR samples, or samples that cannot be nearer than one in range, changes nothing. */
#define FAR 1e20
static void edt1(const double *f, unsigned lo, unsigned hi, unsigned a, unsigned b, double *d, int *arg,
		 int *v, double *z)
{
	int k = 0;

	v[0] = (int)lo;
	z[0] = -HUGE_VAL;
	z[1] = HUGE_VAL;
	for (int q = (int)lo + 1; q <= (int)hi; q++) {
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
	for (int q = (int)a; q <= (int)b; q++) {
		while (z[k + 1] < q)
			k++;
		double dq = q - v[k];

		d[q] = dq * dq + f[v[k]];
		if (arg)
			arg[q] = v[k];
	}
}

/* The column pass of the squared EDT for a 0/1 input (sites where (sel[] != 0) == target),
 * over the columns and rows of box c: for every pixel the squared distance to the nearest
 * site of its column within c's rows into bg->g (FAR for a column without one) and, if
 * row != NULL, that site's row (the upper one on a tie, as edt1's arg gives; -1 without one).
 * With only 0 or FAR samples the lower envelope of edt1 is exactly the nearest site's
 * parabola, so this is the same result, from two sweeps over rows (contiguous, all columns at
 * once) instead of strided edt1 calls. Branch-free int32 selects, so both sweeps vectorize. */
#define NONE (1 << 30) /* no site: its distances from any row (< 2^14) are > 2^29, and fit in int32 */
TRK_HOT static void column_pass(struct trk_bg *bg, const uint8_t *sel, int target, const struct box *c, int32_t *row)
{
	unsigned w = bg->w, x0 = c->x0, nx = c->x1 - c->x0 + 1;
	int32_t *restrict up = bg->up + x0, *restrict dn = bg->dn + x0;
	const uint8_t on = target ? 1 : 0;

	for (unsigned x = 0; x < nx; x++)
		up[x] = -NONE;
	/* Down: the last site at or above, kept per pixel in bg->colup. */
	for (unsigned y = c->y0; y <= c->y1; y++) {
		const uint8_t *restrict s = sel + (size_t)y * w + x0;
		int32_t *restrict u = bg->colup + (size_t)y * w + x0;

		for (unsigned x = 0; x < nx; x++) {
			up[x] = (s[x] != 0) == on ? (int32_t)y : up[x];
			u[x] = up[x];
		}
	}
	for (unsigned x = 0; x < nx; x++)
		dn[x] = NONE;
	for (unsigned y = c->y1 + 1; y-- > c->y0;) {
		const uint8_t *restrict s = sel + (size_t)y * w + x0;
		const int32_t *restrict u = bg->colup + (size_t)y * w + x0;
		float *restrict g = bg->g + (size_t)y * w + x0;
		int32_t *restrict r = row ? row + (size_t)y * w + x0 : NULL;
		const int32_t yy = (int32_t)y;

		for (unsigned x = 0; x < nx; x++) {
			dn[x] = (s[x] != 0) == on ? yy : dn[x];
			int32_t da = yy - u[x], db = dn[x] - yy; /* > 2^29 without a site */
			int32_t d = da <= db ? da : db, dc = d < (1 << 15) ? d : (1 << 15);

			g[x] = d > (1 << 29) ? (float)FAR : (float)(dc * dc);
			if (r)
				r[x] = d > (1 << 29) ? -1 : da <= db ? u[x] : dn[x];
		}
	}
}

/* One row's samples [lo, hi] of bg->g into bg->f, as edt1 reads them. */
static void load_row(struct trk_bg *bg, unsigned y, unsigned lo, unsigned hi)
{
	const float *g = bg->g + (size_t)y * bg->w;

	for (unsigned x = lo; x <= hi; x++)
		bg->f[x] = g[x];
}

int trk_nearest_site_in(struct trk_bg *bg, const uint8_t *sites, const uint8_t *where, int32_t *nearest)
{
	unsigned w = bg->w, h = bg->h;
	size_t n = (size_t)w * h;
	int32_t *row = (int32_t *)bg->stack; /* the column pass's site rows, w * h */
	int *arg = (int *)bg->stack + n;     /* max(w, h) */
	struct box b, wb = { 0, 0, w - 1, h - 1 };

	if (where && !mask_box(where, w, h, &wb))
		return mask_box(sites, w, h, &b) ? 0 : -ENODATA;
	if (!mask_box(sites, w, h, &b)) {
		for (size_t k = 0; k < n; k++)
			if (!where || where[k])
				nearest[k] = -1;
		return -ENODATA;
	}
	/* Columns: the nearest site row of every pixel, in the columns that have sites (the
	 * others are FAR, never nearest), over the rows from the first site or wanted pixel to
	 * the last. */
	struct box c = { b.x0, b.y0 < wb.y0 ? b.y0 : wb.y0, b.x1, b.y1 > wb.y1 ? b.y1 : wb.y1 };

	column_pass(bg, sites, 1, &c, row);
	for (unsigned y = wb.y0; y <= wb.y1; y++) {
		const uint8_t *wr = where ? where + (size_t)y * w : NULL;
		const int32_t *rr = row + (size_t)y * w;
		int32_t *o = nearest + (size_t)y * w;
		unsigned a = 0, e = w - 1;

		if (wr) {
			a = first_set(wr, wb.x0, wb.x1);
			if (a > wb.x1)
				continue;
			e = last_set(wr, a, wb.x1);
		}
		load_row(bg, y, b.x0, b.x1);
		edt1(bg->f, b.x0, b.x1, a, e, bg->d, arg, bg->v, bg->z);
		for (unsigned x = a; x <= e; x++)
			if (!wr || wr[x])
				o[x] = rr[arg[x]] * (int32_t)w + arg[x];
	}
	return 0;
}

int trk_nearest_site(struct trk_bg *bg, const uint8_t *sites, int32_t *nearest)
{
	return trk_nearest_site_in(bg, sites, NULL, nearest);
}

/* One half of the signed distance map: for target 1 the distance to the nearest foreground
 * pixel, written at every pixel (0 at the foreground's own, which target 0 overwrites); for
 * target 0 the distance to the nearest background pixel, negative, written inside only. Box
 * b holds the foreground. Target 1 needs only b's columns (the others have no site), target
 * 0 only b's rows with a margin of one and, in a row, the samples from one before its first
 * foreground pixel to one after its last (those background pixels are at distance 0, nearer
 * to the row's inside than anything beyond them). */
static void signed_half(struct trk_bg *bg, const uint8_t *mask, int target, const struct box *b, struct trk_image *out)
{
	unsigned w = bg->w, h = bg->h;
	/* Pixels more than this far from any outline all look the same: the cap keeps an empty
	 * (or full) mask finite. */
	const float cap = (float)(w + h);
	struct box c = target ? (struct box){ b->x0, 0, b->x1, h - 1 } : grow(b, 1, w, h);

	column_pass(bg, mask, target, &c, NULL);
	for (unsigned y = target ? 0 : b->y0; y <= (target ? h - 1 : b->y1); y++) {
		const uint8_t *mr = mask + (size_t)y * w;
		unsigned lo = b->x0, hi = b->x1, a = 0, e = w - 1;
		float *o = out->data + (size_t)y * out->stride;

		if (!target) {
			a = first_set(mr, b->x0, b->x1);
			if (a > b->x1)
				continue;
			e = last_set(mr, a, b->x1);
			lo = a ? a - 1 : 0;
			hi = e + 1 < w ? e + 1 : e;
		}
		load_row(bg, y, lo, hi);
		edt1(bg->f, lo, hi, a, e, bg->d, NULL, bg->v, bg->z);
		for (unsigned x = a; x <= e; x++) {
			double d = bg->d[x];
			float g = (float)(d < FAR ? d : FAR), r = sqrtf(g);
			/* Half-pixel convention: the outline lies between the last foreground and the
			 * first background pixel centre, -0.5 and +0.5, so the map has slope 1 across. */
			float v = g > 0 ? (r < cap ? r : cap) - 0.5f : 0;

			if (target)
				o[x] = v;
			else if (mr[x])
				o[x] = -v;
		}
	}
}

void trk_signed_distance(struct trk_bg *bg, const uint8_t *mask, struct trk_image *out)
{
	unsigned w = bg->w, h = bg->h;
	struct box b;

	if (!mask_box(mask, w, h, &b)) {
		/* No foreground: every pixel at the cap, as a transform without sites gives. */
		const float v = (float)(w + h) - 0.5f;

		for (unsigned y = 0; y < h; y++)
			for (unsigned x = 0; x < w; x++)
				out->data[(size_t)y * out->stride + x] = v;
		return;
	}
	signed_half(bg, mask, 1, &b, out);
	signed_half(bg, mask, 0, &b, out);
}
