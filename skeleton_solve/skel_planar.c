/* SPDX-License-Identifier: MIT */
/* skel_planar: joint locations from frames in the planar case (thesis 2.3-2.4): every segment
 * followed by a rigid image motion, each joint's motion taken relative to its parent's, and
 * the 3 x t matrix of every joint factored by skel_factor_hinge. */
#include "skeleton_solve/skeleton_solve.h"
#include "skeleton_solve/skel_private.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/log.h"
#include "common/xalloc.h"
#include "motion/rot.h"

#define TAG "skeleton_solve"

struct px {
	float x, y, t, gx, gy; /* level coordinates, template value and gradients */
};

struct skel_planar {
	struct skel_planar_config cfg;
	struct trk_pyramid *p0, *p1;
	unsigned levels;
	struct trk_image gx[TRK_MAX_LEVELS], gy[TRK_MAX_LEVELS];
	uint8_t *labels;
	float *depth, *dist;
	double *rows;  /* segment_cost's residuals (max_pixels * 8 of them; in double: a float
			* version of its loop, gathering the pixels four at a time, measured slower) */
	float *soa;    /* track_segment's pixels and rows of one level, 8 arrays of soa_cap */
	size_t soa_cap;
};

/* The per-pixel loops get an AVX2/FMA clone where the CPU has it (as tracker/'s do). */
#if defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define HOT __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define HOT
#endif


int skel_planar_create(const struct skel_planar_config *cfg, struct skel_planar **out)
{
	struct skel_planar *sp;

	if (!cfg || cfg->width < 16 || cfg->height < 16 || cfg->width > 16384 || cfg->height > 16384) {
		log_write(LOG_LEVEL_ERROR, TAG, "planar solver: bad frame size");
		return -EINVAL;
	}
	sp = xcalloc(1, sizeof(*sp));
	sp->cfg = *cfg;
	if (!sp->cfg.iterations)
		sp->cfg.iterations = 30;
	if (!sp->cfg.passes)
		sp->cfg.passes = 1;
	if (sp->cfg.robust_k == 0)
		sp->cfg.robust_k = 20;
	if (sp->cfg.erode_px <= 0)
		sp->cfg.erode_px = 1.5;
	if (sp->cfg.min_rotation_deg <= 0)
		sp->cfg.min_rotation_deg = 2;
	if (!sp->cfg.min_pixels)
		sp->cfg.min_pixels = 70;
	if (sp->cfg.min_confidence <= 0)
		sp->cfg.min_confidence = 0.75;
	if (sp->cfg.joint_margin == 0)
		sp->cfg.joint_margin = 0.3;
	if (!sp->cfg.max_pixels)
		sp->cfg.max_pixels = 800;
	if (sp->cfg.max_pixels < sp->cfg.min_pixels)
		sp->cfg.max_pixels = sp->cfg.min_pixels;
	if (sp->cfg.window < 3)
		sp->cfg.window = 10;
	if (sp->cfg.max_move <= 0)
		sp->cfg.max_move = 0.5;
	if (trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &sp->p0) ||
	    trk_pyramid_create(cfg->width, cfg->height, cfg->levels, &sp->p1)) {
		skel_planar_destroy(sp);
		return -EINVAL;
	}
	sp->levels = trk_pyramid_levels(sp->p0);
	for (unsigned l = 0; l < sp->levels; l++) {
		const struct trk_image *im = trk_pyramid_level(sp->p0, l);
		trk_image_create(&sp->gx[l], im->width, im->height);
		trk_image_create(&sp->gy[l], im->width, im->height);
	}
	size_t n = (size_t)cfg->width * cfg->height;
	sp->labels = xmalloc(n);
	sp->depth = xmalloc(n * sizeof(float));
	sp->dist = xmalloc(n * sizeof(float));
	sp->rows = xmalloc(sp->cfg.max_pixels * 8 * sizeof(double));
	sp->soa_cap = (sp->cfg.max_pixels + 3) & ~(size_t)3;
	sp->soa = xmalloc(8 * sp->soa_cap * sizeof(float));
	*out = sp;
	return 0;
}

void skel_planar_destroy(struct skel_planar *sp)
{
	if (!sp)
		return;
	trk_pyramid_destroy(sp->p0);
	trk_pyramid_destroy(sp->p1);
	for (unsigned l = 0; l < TRK_MAX_LEVELS; l++) {
		trk_image_destroy(&sp->gx[l]);
		trk_image_destroy(&sp->gy[l]);
	}
	free(sp->labels);
	free(sp->depth);
	free(sp->dist);
	free(sp->rows);
	free(sp->soa);
	free(sp);
}




/* Support pixels a level needs: the configured count at level 0, fewer at coarse levels
 * (a quarter per level, at least 12), which carry large motion to the fine ones. */
static size_t level_min(const struct skel_planar *sp, int l)
{
	size_t n = sp->cfg.min_pixels >> (2 * l);
	return n < 12 ? 12 : n;
}

struct seg_px {
	struct px *p[TRK_MAX_LEVELS];
	size_t n[TRK_MAX_LEVELS];
	double c0[2];   /* centroid, level-0 pixels */
	double r0;      /* largest distance of a pixel from it */
};

/* The per-pixel sums of a fit run four pixels a step in float (skel_sample4) and are added
 * into doubles every FLUSH pixels, which keeps the sums' rounding far under the fit's (the
 * joints move by under 0.01 px against double sums). */
#define FLUSH 256

/* The sums of one fit: the upper triangle of the 6x6 normal matrix (h[3][3] is the weight
 * sum, column 3 of the rows being 1), the right side, the weighted squared residual and the
 * count of pixels used. */
enum { N_SUM = 21 + 6 + 2 };

/* Follows one segment from frame j-1 (its pixels carried there, in s) to frame j (sp->p1):
 * the rigid step m (level-0 pixels; the prediction on entry) and the brightness change
 * b0 + b1 ex + b2 ey (ex, ey: position across the segment in units of its size), inverse
 * compositional (Baker & Matthews) per level: the rows [Iy (x - c) - Ix (y - c), Ix, Iy,
 * 1, ex, ey] are eq 2.29's planar J~ with the brightness columns. (Without the ramp, Lambert
 * shading of a turning limb biased joints by 2-5 px at 640x480; a gain on T instead was
 * tried and ran away at coarse levels, where the smoothed template is nearly flat and gain
 * and offset are collinear.) Returns the rms residual at the finest level used, or -1 if
 * no level had pixels enough. */
static HOT double track_segment(const struct skel_planar *sp, const struct seg_px *s, struct skel_rigid2 *m)
{
	double br[3] = { 0, 0, 0 }, rms = -1;
	int used = 0;
	size_t cap = sp->soa_cap;
	float *sx = sp->soa, *sy = sx + cap, *st = sy + cap, *g0 = st + cap, *g1 = g0 + cap, *g2 = g1 + cap,
	      *g4 = g2 + cap, *g5 = g4 + cap;

	for (int l = (int)sp->levels - 1; l >= 0; l--) {
		if (s->n[l] < level_min(sp, l))
			continue;
		const struct trk_image *im = trk_pyramid_level(sp->p1, (unsigned)l);
		double sc = 1.0 / (double)(1u << l);
		double c[2] = { s->c0[0] * sc, s->c0[1] * sc }, rad = s->r0 * sc + 1;
		struct skel_rigid2 ml = { m->angle, { m->d[0] * sc, m->d[1] * sc } };
		size_t np = s->n[l] < sp->cfg.max_pixels ? s->n[l] : sp->cfg.max_pixels;
		size_t np4 = (np + 3) & ~(size_t)3;

		/* The rows are the template's (inverse compositional): the same every iteration.
		 * Padding pixels sit at NaN, outside every frame. */
		for (size_t i = 0; i < np4; i++) {
			if (i >= np) {
				sx[i] = sy[i] = NAN;
				st[i] = g0[i] = g1[i] = g2[i] = g4[i] = g5[i] = 0;
				continue;
			}
			const struct px *p = &s->p[l][i];
			sx[i] = p->x;
			sy[i] = p->y;
			st[i] = p->t;
			g0[i] = (float)(p->gy * (p->x - c[0]) - p->gx * (p->y - c[1]));
			g1[i] = p->gx;
			g2[i] = p->gy;
			g4[i] = (float)((p->x - c[0]) / rad);
			g5[i] = (float)((p->y - c[1]) / rad);
		}
		const skel_v4f zero = { 0, 0, 0, 0 }, one = { 1, 1, 1, 1 };
		for (unsigned it = 0; it < sp->cfg.iterations; it++) {
			double h[36], b[6], sum[N_SUM], ss = 0, wsum = 0;
			size_t inside = 0;
			double co = cos(ml.angle), si = sin(ml.angle);
			int robust = it > 0 && sp->cfg.robust_k > 0;
			double k2 = sp->cfg.robust_k * sp->cfg.robust_k, ik2 = 1 / k2;
			const skel_v4f vco = zero + (float)co, vsi = zero + (float)si;
			const skel_v4f vdx = zero + (float)ml.d[0], vdy = zero + (float)ml.d[1];
			const skel_v4f vk2 = zero + (float)k2, vik2 = zero + (float)ik2;
			const skel_v4f vb0 = zero + (float)br[0], vb1 = zero + (float)br[1], vb2 = zero + (float)br[2];

			for (int pass = 0; pass < 2; pass++) {
				for (int q = 0; q < N_SUM; q++)
					sum[q] = 0;
				for (size_t i0 = 0; i0 < np4; i0 += FLUSH) {
					size_t i1 = i0 + FLUSH < np4 ? i0 + FLUSH : np4;
					skel_v4f acc[N_SUM];
					for (int q = 0; q < N_SUM; q++)
						acc[q] = zero;
					for (size_t i = i0; i < i1; i += 4) {
						skel_v4f X = skel_ld4(sx + i), Y = skel_ld4(sy + i);
						skel_v4f wx = vco * X - vsi * Y + vdx;
						skel_v4f wy = vsi * X + vco * Y + vdy;
						skel_v4i in;
						skel_v4f v = skel_sample4(im, wx, wy, &in);
						skel_v4f R0 = skel_ld4(g0 + i), R1 = skel_ld4(g1 + i), R2 = skel_ld4(g2 + i);
						skel_v4f R4 = skel_ld4(g4 + i), R5 = skel_ld4(g5 + i);
						skel_v4f r = v - (skel_ld4(st + i) + vb0 + vb1 * R4 + vb2 * R5);
						skel_v4f w;
						if (robust) {
							skel_v4f u = one - r * r * vik2;
							in &= r * r < vk2;
							w = (skel_v4f)((skel_v4i)(u * u) & in);
						} else {
							w = (skel_v4f)((skel_v4i)one & in);
						}
						skel_v4f wr = w * r, w0 = w * R0, w1 = w * R1, w2 = w * R2;
						acc[0] += w0 * R0;
						acc[1] += w0 * R1;
						acc[2] += w0 * R2;
						acc[3] += w0;
						acc[4] += w0 * R4;
						acc[5] += w0 * R5;
						acc[6] += w1 * R1;
						acc[7] += w1 * R2;
						acc[8] += w1;
						acc[9] += w1 * R4;
						acc[10] += w1 * R5;
						acc[11] += w2 * R2;
						acc[12] += w2;
						acc[13] += w2 * R4;
						acc[14] += w2 * R5;
						acc[15] += w;
						acc[16] += w * R4;
						acc[17] += w * R5;
						acc[18] += w * R4 * R4;
						acc[19] += w * R4 * R5;
						acc[20] += w * R5 * R5;
						acc[21] += wr * R0;
						acc[22] += wr * R1;
						acc[23] += wr * R2;
						acc[24] += wr;
						acc[25] += wr * R4;
						acc[26] += wr * R5;
						acc[27] += wr * r;
						acc[28] += (skel_v4f)((skel_v4i)one & in);
					}
					for (int q = 0; q < N_SUM; q++)
						sum[q] += (double)acc[q][0] + (double)acc[q][1] + (double)acc[q][2] +
							  (double)acc[q][3];
				}
				wsum = sum[15];
				ss = sum[27];
				inside = (size_t)sum[28];
				/* Tukey rejected nearly everything (a bad start): least squares once */
				if (robust && wsum < 0.2 * (double)np) {
					robust = 0;
					continue;
				}
				break;
			}
			{
				/* the upper triangle, row by row, then mirrored */
				int q = 0;
				for (int a = 0; a < 6; a++)
					for (int e = a; e < 6; e++)
						h[a * 6 + e] = h[e * 6 + a] = sum[q++];
				for (int a = 0; a < 6; a++)
					b[a] = sum[21 + a];
			}
			if (inside < level_min(sp, l) / 2 + 6)
				break;
			if (skel_solve_small(h, b, 6))
				break;
			/* m <- m o W(dp)^-1, W(dp)(x) = R(dth) (x - c) + c + dt */
			struct skel_rigid2 wd = { b[0], { 0, 0 } }, wi;
			double rc[2];
			skel_rigid2_apply(&wd, c, rc);
			wd.d[0] = c[0] - rc[0] + b[1];
			wd.d[1] = c[1] - rc[1] + b[2];
			skel_rigid2_invert(&wd, &wi);
			skel_rigid2_compose(&ml, &wi, &ml);
			/* the ramp is in units of the segment's size at this level, so it carries
			 * across levels unchanged */
			br[0] += b[3];
			br[1] += b[4];
			br[2] += b[5];
			rms = sqrt(ss / (wsum > 0 ? wsum : 1));
			used = 1;
			/* done when the step moves no pixel of the segment 0.01 px (at this level) */
			if (fabs(b[0]) * rad + hypot(b[1], b[2]) < 0.01)
				break;
		}
		m->angle = ml.angle;
		m->d[0] = ml.d[0] / sc;
		m->d[1] = ml.d[1] / sc;
	}
	return used ? rms : -1;
}

/* Mean Tukey cost (in units of k^2) of the segment under map m at level l, over its pixels
 * that land inside the frame: how well a candidate start fits. */
static HOT double segment_cost(const struct skel_planar *sp, const struct seg_px *s, int l,
			   const struct skel_rigid2 *m)
{
	const struct trk_image *im = trk_pyramid_level(sp->p1, (unsigned)l);
	double sc = 1.0 / (double)(1u << l), co = cos(m->angle), si = sin(m->angle);
	double k2 = 400, sum = 0, mean = 0;
	double *res = sp->rows; /* free between segment fits; max_pixels * 8 entries */
	size_t n = 0;

	/* the offset first (shading), so that a brightness change does not pick the angle;
	 * the residuals are kept for the second sweep */
	for (size_t i = 0; i < s->n[l] && i < sp->cfg.max_pixels * 8; i++) {
		const struct px *p = &s->p[l][i];
		double v;
		if (!skel_sample(im, co * p->x - si * p->y + m->d[0] * sc, si * p->x + co * p->y + m->d[1] * sc, &v))
			continue;
		res[n] = v - p->t;
		mean += res[n];
		n++;
	}
	if (n < s->n[l] / 2 + 1)
		return 1e9;
	mean /= (double)n;
	for (size_t i = 0; i < n; i++) {
		double r = res[i] - mean;
		sum += r * r < k2 ? 1 - (1 - r * r / k2) * (1 - r * r / k2) * (1 - r * r / k2) : 1;
	}
	return sum / (double)n;
}

/* Gathers every segment's support pixels (capsule owner = segment) per level. */
static void gather(struct skel_planar *sp, const struct trk_capsule *caps, int n_joints, struct seg_px *segs,
		   const double (*excl)[3])
{
	unsigned w = sp->cfg.width, h = sp->cfg.height;
	size_t n = (size_t)w * h;
	uint8_t *seg = xmalloc(n);

	/* a label per owner joint (+1), so capsules of one joint form one segment */
	for (size_t i = 0; i < n; i++) {
		int lab = sp->labels[i];
		seg[i] = lab ? (uint8_t)(caps[lab - 1].joint % 255 + 1) : 0;
	}
	/* The distance map over the labels' box and a pixel around it only (the figure is a
	 * small part of the frame): the same distances, the box's edge being background or the
	 * frame's border. Pixels outside it have no label and are not looked at. */
	unsigned bx0 = w, by0 = h, bx1 = 0, by1 = 0;
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++)
			if (seg[(size_t)y * w + x]) {
				bx0 = x < bx0 ? x : bx0;
				bx1 = x > bx1 ? x : bx1;
				by0 = y < by0 ? y : by0;
				by1 = y > by1 ? y : by1;
			}
	if (bx0 > bx1) {
		bx0 = by0 = 1;
		bx1 = by1 = 0; /* no label: empty box */
	} else {
		bx0 = bx0 ? bx0 - 1 : 0;
		by0 = by0 ? by0 - 1 : 0;
		bx1 = bx1 + 1 < w ? bx1 + 1 : w - 1;
		by1 = by1 + 1 < h ? by1 + 1 : h - 1;
		unsigned bw = bx1 - bx0 + 1, bh = by1 - by0 + 1;
		uint8_t *sub = xmalloc((size_t)bw * bh);
		float *sd = xmalloc((size_t)bw * bh * sizeof(float));
		for (unsigned y = 0; y < bh; y++)
			memcpy(sub + (size_t)y * bw, seg + (size_t)(y + by0) * w + bx0, bw);
		skel_distance_map(sub, bw, bh, sd);
		for (unsigned y = 0; y < bh; y++)
			memcpy(sp->dist + (size_t)(y + by0) * w + bx0, sd + (size_t)y * bw, bw * sizeof(float));
		free(sub);
		free(sd);
	}
	if (excl)
		skel_clear_discs(sp->dist, w, h, excl, n_joints);
	for (int j = 0; j < n_joints; j++) {
		memset(&segs[j], 0, sizeof(segs[j]));
	}
	for (unsigned l = 0; l < sp->levels; l++) {
		const struct trk_image *im = trk_pyramid_level(sp->p0, l);
		double thr = sp->cfg.erode_px + 0.5 * (double)((1u << l) - 1);
		size_t *count = xcalloc((size_t)n_joints, sizeof(size_t));
		for (int pass = 0; pass < 2; pass++) {
			for (unsigned y = by0 >> l; y <= (by1 >> l) && y < im->height; y++)
				for (unsigned x = bx0 >> l; x <= (bx1 >> l) && x < im->width; x++) {
					unsigned x0 = x << l, y0 = y << l;
					if (x0 >= w || y0 >= h)
						continue;
					size_t i0 = (size_t)y0 * w + x0;
					int lab = sp->labels[i0];
					if (!lab || sp->dist[i0] <= thr)
						continue;
					int j = caps[lab - 1].joint;
					if (j < 0 || j >= n_joints)
						continue;
					if (pass == 0) {
						count[j]++;
						continue;
					}
					struct px *p = &segs[j].p[l][segs[j].n[l]++];
					size_t ii = (size_t)y * im->stride + x;
					p->x = (float)x;
					p->y = (float)y;
					p->t = im->data[ii];
					p->gx = sp->gx[l].data[ii];
					p->gy = sp->gy[l].data[ii];
				}
			if (pass == 0)
				for (int j = 0; j < n_joints; j++)
					segs[j].p[l] = count[j] ? xmalloc(count[j] * sizeof(struct px)) : NULL;
		}
		free(count);
	}
	/* A big segment (the pelvis: thousands of pixels at 640x480) pins its 3 unknowns with a
	 * fraction of them: keep an even spread of at most max_pixels per level. */
	for (int j = 0; j < n_joints; j++)
		for (unsigned l = 0; l < sp->levels; l++) {
			struct seg_px *s = &segs[j];
			if (s->n[l] <= sp->cfg.max_pixels)
				continue;
			double step = (double)s->n[l] / (double)sp->cfg.max_pixels;
			size_t m = 0;
			for (double q = 0; (size_t)q < s->n[l] && m < sp->cfg.max_pixels; q += step)
				s->p[l][m++] = s->p[l][(size_t)q];
			s->n[l] = m;
		}
	for (int j = 0; j < n_joints; j++) {
		struct seg_px *s = &segs[j];
		double sx = 0, sy = 0;
		for (size_t i = 0; i < s->n[0]; i++) {
			sx += s->p[0][i].x;
			sy += s->p[0][i].y;
		}
		if (s->n[0]) {
			s->c0[0] = sx / (double)s->n[0];
			s->c0[1] = sy / (double)s->n[0];
		}
		for (size_t i = 0; i < s->n[0]; i++)
			s->r0 = fmax(s->r0, hypot(s->p[0][i].x - s->c0[0], s->p[0][i].y - s->c0[1]));
	}
	free(seg);
}


/* The segment's frame-0 pixels carried into frame j-1 (sp->p0 and its gradients) by m, the
 * segment's motion from frame 0 to frame j-1: the template of the pair (j-1, j), sampled
 * there. out's arrays hold base's counts. */
static HOT void carry_pixels(const struct skel_planar *sp, const struct seg_px *base, const struct skel_rigid2 *m,
			 struct seg_px *out)
{
	double co = cos(m->angle), si = sin(m->angle);
	double sx = 0, sy = 0;

	for (unsigned l = 0; l < sp->levels; l++) {
		const struct trk_image *im = trk_pyramid_level(sp->p0, l);
		double sc = 1.0 / (double)(1u << l), dx = m->d[0] * sc, dy = m->d[1] * sc;
		size_t n = 0;
		for (size_t i = 0; i < base->n[l]; i++) {
			const struct px *b = &base->p[l][i];
			double x = co * b->x - si * b->y + dx, y = si * b->x + co * b->y + dy, v, gx, gy;
			float fv, fgx, fgy;
			if (skel_sample_grad_inner(im, x, y, &fv, &fgx, &fgy)) {
				out->p[l][n++] = (struct px){ (float)x, (float)y, fv, fgx, fgy };
				continue;
			}
			if (!skel_sample_grad(im, x, y, &v, &gx, &gy))
				continue;
			out->p[l][n++] = (struct px){ (float)x, (float)y, (float)v, (float)gx, (float)gy };
		}
		out->n[l] = n;
	}
	for (size_t i = 0; i < out->n[0]; i++) {
		sx += out->p[0][i].x;
		sy += out->p[0][i].y;
	}
	out->c0[0] = out->n[0] ? sx / (double)out->n[0] : 0;
	out->c0[1] = out->n[0] ? sy / (double)out->n[0] : 0;
	double r2 = 0;
	for (size_t i = 0; i < out->n[0]; i++) {
		double ex = out->p[0][i].x - out->c0[0], ey = out->p[0][i].y - out->c0[1];
		r2 = fmax(r2, ex * ex + ey * ey);
	}
	out->r0 = sqrt(r2);
}

static void build_level_gradients(struct skel_planar *sp)
{
	for (unsigned l = 0; l < sp->levels; l++)
		trk_gradient(trk_pyramid_level(sp->p0, l), &sp->gx[l], &sp->gy[l]);
}

static void free_segs(struct seg_px *segs, int n_joints)
{
	for (int j = 0; j < n_joints; j++)
		for (int l = 0; l < TRK_MAX_LEVELS; l++)
			free(segs[j].p[l]);
}

static int has_rotation(const struct mo_joint *jt)
{
	for (int c = 0; c < jt->n_channels; c++)
		if (jt->channels[c] == MO_XROT || jt->channels[c] == MO_YROT || jt->channels[c] == MO_ZROT)
			return 1;
	return 0;
}

/* Moves solved joints' offsets so they project to their solved uv at frame 0 (camera depth
 * kept); unsolved joints ride along with their parents. Capsule ends at a child's old offset
 * follow it. */
static void apply_offsets(struct mo_motion *m, const struct mo_xform *world, const struct trk_camera *cam,
			  const struct skel_joint_fit *fits, struct trk_capsule *caps, int n_caps)
{
	int nj = m->n_joints;
	double (*pos)[3] = xcalloc((size_t)nj, sizeof(*pos));
	double (*old)[3] = xcalloc((size_t)nj, sizeof(*old));

	for (int k = 0; k < nj; k++) {
		struct mo_joint *jt = &m->joints[k];
		int p = jt->parent;
		memcpy(old[k], jt->offset, sizeof(old[k]));
		if (p < 0) {
			memcpy(pos[k], world[k].t, sizeof(pos[k]));
			continue;
		}
		if (fits[k].status != SKEL_SOLVED) {
			double d[3];
			mo_mat_vec(world[p].r, jt->offset, d);
			for (int i = 0; i < 3; i++)
				pos[k][i] = pos[p][i] + d[i];
			continue;
		}
		double q[3], x[3], rt[9], d[3];
		mo_mat_vec(cam->r, world[k].t, q);
		q[0] = (fits[k].uv[0] - cam->cx) / cam->scale - cam->t[0];
		q[1] = (fits[k].uv[1] - cam->cy) / cam->scale - cam->t[1];
		/* q[2] stays r X (the prior joint's depth); x = r^T (q) */
		mo_mat_transpose(cam->r, rt);
		mo_mat_vec(rt, q, x);
		memcpy(pos[k], x, sizeof(pos[k]));
		for (int i = 0; i < 3; i++)
			d[i] = x[i] - pos[p][i];
		mo_mat_transpose(world[p].r, rt);
		mo_mat_vec(rt, d, jt->offset);
		/* position channels on a child replace offsets: none here (hinged joints) */
	}
	for (int c = 0; c < n_caps; c++) {
		int o = caps[c].joint;
		for (int k = 0; k < nj; k++) {
			if (m->joints[k].parent != o)
				continue;
			for (int e = 0; e < 2; e++) {
				double *pt = e ? caps[c].b : caps[c].a;
				if (fabs(pt[0] - old[k][0]) + fabs(pt[1] - old[k][1]) + fabs(pt[2] - old[k][2]) < 1e-6)
					memcpy(pt, m->joints[k].offset, sizeof(double) * 3);
			}
		}
	}
	free(pos);
	free(old);
}

/* The Gauss-Newton refinement of every solved hinge (skel_refine_hinge), from its SVD
 * location and its tracked angles relative to the parent; kept only where it lowers the
 * cost and stays within the checks' reach of the SVD location. */
static void refine_joints(const struct skel_planar *sp, const struct frame *const *frames, int n_frames,
			  const struct mo_motion *cur, const struct seg_px *segs, const struct skel_rigid2 *mot,
			  const int *ok, struct skel_joint_fit *fits)
{
	double *theta = xmalloc((size_t)n_frames * sizeof(double));
	float *px = NULL;

	for (int k = 0; k < cur->n_joints; k++) {
		struct skel_joint_fit *f = &fits[k];
		int p = cur->joints[k].parent;
		if (f->status != SKEL_SOLVED || p < 0 || !ok[p] || !ok[k] || segs[k].n[0] < 8)
			continue;
		const struct skel_rigid2 *mp = &mot[(size_t)p * n_frames], *mk = &mot[(size_t)k * n_frames];
		for (int j = 0; j < n_frames; j++) {
			struct skel_rigid2 inv, rel;
			skel_rigid2_invert(&mp[j], &inv);
			skel_rigid2_compose(&inv, &mk[j], &rel);
			theta[j] = rel.angle;
		}
		/* the template: frame 0's raw luma at the segment's pixels (the pyramid's level 0
		 * is smoothed; the refinement samples the raw frames) */
		const struct frame *f0 = frames[0];
		size_t n = segs[k].n[0];
		px = xreallocarray(px, n * 3, sizeof(float));
		for (size_t i = 0; i < n; i++) {
			const struct px *q = &segs[k].p[0][i];
			px[3 * i] = q->x;
			px[3 * i + 1] = q->y;
			px[3 * i + 2] = f0->luma[(size_t)q->y * f0->stride + (size_t)q->x];
		}
		double q[2] = { f->uv[0], f->uv[1] }, cost[2];
		if (skel_refine_hinge(frames, n_frames, px, n, 3, mp, q, theta, sp->cfg.refine,
				      sp->cfg.robust_k > 0 ? sp->cfg.robust_k : 20, cost))
			continue;
		double shift = hypot(q[0] - f->uv[0], q[1] - f->uv[1]);
		f->refine_cost[0] = cost[0];
		f->refine_cost[1] = cost[1];
		if (!(cost[1] < cost[0]) || shift > 3 + 0.1 * segs[k].r0)
			continue;
		f->refine_shift = shift;
		f->uv[0] = q[0];
		f->uv[1] = q[1];
		f->hinge.q[0] = f->uv[0] - f->prior_uv[0];
		f->hinge.q[1] = f->uv[1] - f->prior_uv[1];
	}
	free(px);
	free(theta);
}

int skel_planar_solve(struct skel_planar *sp, const struct frame *const *frames, int n_frames,
		      const struct mo_motion *skel, const double *values0, const struct trk_camera *cam,
		      const struct trk_capsule *caps, int n_caps, struct skel_joint_fit *fits,
		      struct mo_motion **out)
{
	if (!sp || !frames || !skel || !values0 || !cam || !caps || !fits || n_caps < 1 || n_caps > 254) {
		log_write(LOG_LEVEL_ERROR, TAG, "planar solve: missing input");
		return -EINVAL;
	}
	if (n_frames < 3) {
		log_write(LOG_LEVEL_ERROR, TAG, "planar solve: %d frames; at least 3 (2 frame pairs)", n_frames);
		return -EINVAL;
	}
	for (int j = 0; j < n_frames; j++)
		if (frames[j]->width != sp->cfg.width || frames[j]->height != sp->cfg.height) {
			log_write(LOG_LEVEL_ERROR, TAG, "planar solve: frame %d is %ux%u, the solver %ux%u", j,
				  frames[j]->width, frames[j]->height, sp->cfg.width, sp->cfg.height);
			return -EINVAL;
		}
	int nj = skel->n_joints, t = n_frames - 1, n_solved = 0;
	struct mo_motion *cur = mo_motion_clone(skel);
	struct trk_capsule *cc = xmalloc((size_t)n_caps * sizeof(*cc));
	struct mo_xform *world = xcalloc((size_t)nj, sizeof(*world));
	struct seg_px *segs = xcalloc((size_t)nj, sizeof(*segs));
	struct skel_rigid2 *mot = xcalloc((size_t)nj * (size_t)n_frames, sizeof(*mot));
	double *rms = xcalloc((size_t)nj, sizeof(double));
	double (*excl)[3] = xcalloc((size_t)nj, sizeof(*excl));
	struct skel_joint_fit *prev = xcalloc((size_t)nj, sizeof(*prev));
	int *ok = xcalloc((size_t)nj, sizeof(int));
	double *a = xmalloc(sizeof(double) * 3 * (size_t)t);
	struct skel_factor_config fcfg = { .min_rotation_rad = sp->cfg.min_rotation_deg * M_PI / 180 };

	memcpy(cc, caps, (size_t)n_caps * sizeof(*cc));
	mo_fk(skel, values0, world);
	for (int k = 0; k < nj; k++) {
		memset(&fits[k], 0, sizeof(fits[k]));
		fits[k].joint = k;
		fits[k].parent_segment = -1;
		fits[k].status = SKEL_NO_MOTION;
		trk_camera_project(cam, world[k].t, fits[k].prior_uv, NULL);
		memcpy(fits[k].uv, fits[k].prior_uv, sizeof(fits[k].uv));
	}
	struct seg_px carried;
	memset(&carried, 0, sizeof(carried));

	for (unsigned pass = 0; pass < sp->cfg.passes; pass++) {
		/* p0 holds frame j-1 during the loop over frames: frame 0 at the start */
		trk_pyramid_build(sp->p0, frames[0]->luma, frames[0]->stride, 1);
		build_level_gradients(sp);
		mo_fk(cur, values0, world);
		trk_support_render(cc, n_caps, world, cam, sp->cfg.width, sp->cfg.height, sp->labels, sp->depth);
		free_segs(segs, nj);
		for (int k = 0; k < nj; k++) {
			int p = cur->joints[k].parent;
			double uk[2], up[2];
			excl[k][2] = 0;
			if (p < 0 || cur->joints[k].end_site || !(sp->cfg.joint_margin > 0))
				continue;
			trk_camera_project(cam, world[k].t, uk, NULL);
			trk_camera_project(cam, world[p].t, up, NULL);
			excl[k][0] = uk[0];
			excl[k][1] = uk[1];
			excl[k][2] = sp->cfg.joint_margin * hypot(uk[0] - up[0], uk[1] - up[1]);
		}
		gather(sp, cc, nj, segs, excl);
		for (int l = 0; l < TRK_MAX_LEVELS; l++) {
			size_t most = 0;
			for (int k = 0; k < nj; k++)
				most = segs[k].n[l] > most ? segs[k].n[l] : most;
			free(carried.p[l]);
			carried.p[l] = most ? xmalloc(most * sizeof(struct px)) : NULL;
		}
		for (int k = 0; k < nj; k++) {
			ok[k] = segs[k].n[0] >= sp->cfg.min_pixels;
			rms[k] = 0;
			for (int j = 0; j < n_frames; j++)
				mot[(size_t)k * n_frames + j] = (struct skel_rigid2){ 0, { 0, 0 } };
		}
		for (int j = 1; j < n_frames; j++) {
			trk_pyramid_build(sp->p1, frames[j]->luma, frames[j]->stride, 1);
			for (int k = 0; k < nj; k++) {
				if (!ok[k])
					continue;
				struct skel_rigid2 *mk = &mot[(size_t)k * n_frames];
				struct skel_rigid2 pred = mk[j - 1], inv, rel;
				int p = cur->joints[k].parent;
				while (p >= 0 && !ok[p])
					p = cur->joints[p].parent;
				if (p >= 0) {
					/* the parent is done (joints come parent first): the segment rides
					 * on it with the relative motion of the previous frame, or that
					 * relative motion extrapolated */
					const struct skel_rigid2 *mp = &mot[(size_t)p * n_frames];
					skel_rigid2_invert(&mp[j - 1], &inv);
					skel_rigid2_compose(&inv, &mk[j - 1], &rel);
					if (j >= 2) {
						struct skel_rigid2 rel2, inv2, step;
						skel_rigid2_invert(&mp[j - 2], &inv2);
						skel_rigid2_compose(&inv2, &mk[j - 2], &rel2);
						skel_rigid2_invert(&rel2, &inv2);
						skel_rigid2_compose(&rel, &inv2, &step);
						skel_rigid2_compose(&step, &rel, &rel);
					}
					skel_rigid2_compose(&mp[j], &rel, &pred);
				} else if (j >= 2) { /* constant velocity: m(j-1) m(j-2)^-1 m(j-1) */
					skel_rigid2_invert(&mk[j - 2], &inv);
					skel_rigid2_compose(&mk[j - 1], &inv, &pred);
					skel_rigid2_compose(&pred, &mk[j - 1], &pred);
				}
				/* the pair (j-1, j): the template is frame j-1 where the segment was, and
				 * pred becomes the step from there (drift grows slowly; appearance
				 * changes between neighbours are small) */
				carry_pixels(sp, &segs[k], &mk[j - 1], &carried);
				if (p < 0) {
					struct skel_rigid2 back;
					skel_rigid2_invert(&mk[j - 1], &back);
					skel_rigid2_compose(&pred, &back, &pred);
				}
				if (p >= 0) {
					/* a hinge turns about the joint: try starts turned about its prior
					 * position, the gradient fit's reach being a few degrees only */
					double o[2], best = 1e18;
					struct skel_rigid2 start = pred, back;
					skel_rigid2_invert(&mk[j - 1], &back);
					skel_rigid2_compose(&pred, &back, &start);
					int lv = 0;
					while (lv + 1 < (int)sp->levels && carried.n[lv + 1] >= 60)
						lv++;
					trk_camera_project(cam, world[k].t, o, NULL);
					for (int c = -4; c <= 4; c++) {
						struct skel_rigid2 rot = { c * 6.0 * M_PI / 180, { 0, 0 } }, cand;
						double ro[2];
						skel_rigid2_apply(&rot, o, ro);
						rot.d[0] = o[0] - ro[0];
						rot.d[1] = o[1] - ro[1];
						skel_rigid2_compose(&pred, &rot, &cand);
						skel_rigid2_compose(&cand, &back, &cand);
						double cost = segment_cost(sp, &carried, lv, &cand);
						if (cost < best) {
							best = cost;
							start = cand;
						}
					}
					pred = start;
				}
				double r = track_segment(sp, &carried, &pred);
				if (r < 0) {
					ok[k] = 0;
					continue;
				}
				skel_rigid2_compose(&pred, &mk[j - 1], &mk[j]);
				rms[k] += r / t;
			}
			struct trk_pyramid *tmp = sp->p0;
			sp->p0 = sp->p1;
			sp->p1 = tmp;
		}
		n_solved = 0;
		memcpy(prev, fits, (size_t)nj * sizeof(*fits));
		for (int k = 0; k < nj; k++) {
			struct skel_joint_fit *f = &fits[k];
			const struct mo_joint *jt = &cur->joints[k];
			f->pixels = segs[k].n[0];
			f->rms_residual = rms[k];
			f->status = SKEL_NO_MOTION;
			f->parent_segment = -1;
			memcpy(f->uv, f->prior_uv, sizeof(f->uv));
			if (jt->parent < 0 || jt->end_site || !has_rotation(jt) || !ok[k])
				continue;
			/* Only against the parent's own segment: against a grandparent the motion
			 * compounds two hinges and A is not rank 1 (a joint whose parent shows no
			 * pixels, like a chest hidden inside the pelvis, stays unsolved). */
			int p = jt->parent;
			if (!ok[p])
				continue;
			f->parent_segment = p;
			/* this pass's prior location: where the current skeleton puts the joint */
			double o[2];
			trk_camera_project(cam, world[k].t, o, NULL);
			double op[2];
			trk_camera_project(cam, world[p].t, op, NULL);
			double reach = sp->cfg.max_move * hypot(o[0] - op[0], o[1] - op[1]) + 3;
			/* Windows of `window` frames (sharing their end frames): within one, the motions
			 * from its first frame s, D = M_j M_s^-1, have drifted little, and the relative
			 * motion D_parent^-1 D_joint turns about the joint's place in frame s, M_p,s(q);
			 * each window's fit is taken back to frame 0 through the parent's motion and the
			 * windows that pass the checks are averaged, weighted by s1 (how far they turned). */
			const struct skel_rigid2 *mp = &mot[(size_t)p * n_frames], *mk = &mot[(size_t)k * n_frames];
			int win = (int)sp->cfg.window, n_win = 0, n_fail = 0;
			double wsum = 0, acc[2] = { 0, 0 }, best_w = -1;
			enum skel_status last = SKEL_NO_MOTION;
			for (int s0 = 0; s0 + 2 < n_frames; s0 += win - 1) {
				int s1 = s0 + win - 1 < n_frames - 1 ? s0 + win - 1 : n_frames - 1;
				if (s0 > 0 && s1 - s0 < 2)
					break; /* a tail too short to check a rank */
				int tw = s1 - s0;
				struct skel_rigid2 ips, iks, dp, dk, idp, rel;
				double os[2], col[3];
				skel_rigid2_invert(&mp[s0], &ips);
				skel_rigid2_invert(&mk[s0], &iks);
				skel_rigid2_apply(&mp[s0], o, os); /* the prior joint seen at frame s0 */
				for (int j = s0 + 1; j <= s1; j++) {
					skel_rigid2_compose(&mp[j], &ips, &dp);
					skel_rigid2_compose(&mk[j], &iks, &dk);
					skel_rigid2_invert(&dp, &idp);
					skel_rigid2_compose(&idp, &dk, &rel);
					skel_rigid2_log(&rel, os, col);
					a[0 * tw + j - s0 - 1] = col[0];
					a[1 * tw + j - s0 - 1] = col[1];
					a[2 * tw + j - s0 - 1] = col[2];
				}
				struct skel_hinge hw;
				double qp[3] = { 0, 0, 0 };
				if (skel_factor_hinge(a, 3, tw, qp, &fcfg, &hw, NULL)) {
					last = hw.status;
					continue;
				}
				double qs[2] = { os[0] + hw.q[0], os[1] + hw.q[1] }, q0[2];
				skel_rigid2_apply(&ips, qs, q0);
				if (hw.confidence < sp->cfg.min_confidence ||
				    hypot(q0[0] - o[0], q0[1] - o[1]) > reach) {
					n_fail++;
					continue;
				}
				acc[0] += hw.sigma[0] * q0[0];
				acc[1] += hw.sigma[0] * q0[1];
				wsum += hw.sigma[0];
				if (hw.sigma[0] > best_w) {
					best_w = hw.sigma[0];
					f->hinge = hw;
				}
				n_win++;
			}
			if (!n_win) {
				f->status = n_fail ? SKEL_IMPLAUSIBLE : last;
				continue;
			}
			f->status = SKEL_SOLVED;
			f->uv[0] = acc[0] / wsum;
			f->uv[1] = acc[1] / wsum;
			/* q relative to the original prior, as the header says */
			f->hinge.q[0] = f->uv[0] - f->prior_uv[0];
			f->hinge.q[1] = f->uv[1] - f->prior_uv[1];
			n_solved++;
		}
		if (sp->cfg.refine && pass + 1 == sp->cfg.passes)
			refine_joints(sp, frames, n_frames, cur, segs, mot, ok, fits);
		/* a joint solved on an earlier pass and not on this one keeps that solution (the
		 * redrawn maps sharpen most joints but can starve one) */
		for (int k = 0; pass > 0 && k < nj; k++)
			if (fits[k].status != SKEL_SOLVED && prev[k].status == SKEL_SOLVED) {
				fits[k] = prev[k];
				n_solved++;
			}
		apply_offsets(cur, world, cam, fits, cc, n_caps);
	}
	free_segs(segs, nj);
	free_segs(&carried, 1);
	free(segs);
	free(mot);
	free(rms);
	free(excl);
	free(prev);
	free(ok);
	free(a);
	free(world);
	free(cc);
	if (!n_solved) {
		mo_motion_destroy(cur);
		log_write(LOG_LEVEL_WARN, TAG, "planar solve: no joint could be solved");
		return -ENODATA;
	}
	if (out)
		*out = cur;
	else
		mo_motion_destroy(cur);
	return 0;
}

int skel_capsules_follow(const struct mo_motion *old_skel, const struct mo_motion *solved,
			 struct trk_capsule *caps, int n_caps)
{
	int moved = 0;

	if (!old_skel || !solved || old_skel->n_joints != solved->n_joints || (n_caps && !caps))
		return -EINVAL;
	for (int c = 0; c < n_caps; c++)
		for (int k = 0; k < old_skel->n_joints; k++) {
			if (old_skel->joints[k].parent != caps[c].joint)
				continue;
			const double *o = old_skel->joints[k].offset;
			for (int e = 0; e < 2; e++) {
				double *pt = e ? caps[c].b : caps[c].a;
				if (fabs(pt[0] - o[0]) + fabs(pt[1] - o[1]) + fabs(pt[2] - o[2]) < 1e-6) {
					memcpy(pt, solved->joints[k].offset, sizeof(double) * 3);
					moved++;
				}
			}
		}
	return moved;
}
