/* SPDX-License-Identifier: MIT */
/* Gaussian kernel densities with a k-d tree over the kernels: the joint density,
 * conditionals of dimension 0 (density and sampling) and the mean shift of the soft
 * constraints (thesis eq 3.1, 3.5). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "texture/synth.h"

/* A kernel further than this (squared, in widths) beyond the nearest one weighs under
 * exp(-CUT / 2) = 1e-12 of it: leaving it out changes no result at double precision
 * that matters for sampling. */
#define CUT (2 * 27.631021115928547)
#define LEAF 8

struct node {
	int lo, hi;          /* points idx[lo..hi) */
	int left, right;     /* children, -1 for a leaf */
};

struct syn_kde {
	size_t n;
	int d;
	double *q;           /* points divided by sigma, n * d */
	double *p0;          /* dimension 0 in its own units */
	double sigma0;
	double inv_sigma[32];
	double norm;         /* 1 / prod_k (sqrt(2 pi) sigma_k) */
	bool index;
	int *idx;            /* tree order */
	struct node *nodes;
	int n_nodes;
	double *box;         /* per node: d minima then d maxima */
	int *hits;           /* scratch: points of the last query */
	double *hit_d2;
	uint64_t evals;
};

static int build(struct syn_kde *k, int lo, int hi)
{
	int id = k->n_nodes++, d = k->d;
	struct node *nd = &k->nodes[id];
	nd->lo = lo;
	nd->hi = hi;
	nd->left = nd->right = -1;
	double *mn = k->box + (size_t)id * 2 * (size_t)d, *mx = mn + d;
	for (int j = 0; j < d; j++) {
		mn[j] = INFINITY;
		mx[j] = -INFINITY;
	}
	for (int i = lo; i < hi; i++)
		for (int j = 0; j < d; j++) {
			double v = k->q[(size_t)k->idx[i] * (size_t)d + (size_t)j];
			mn[j] = fmin(mn[j], v);
			mx[j] = fmax(mx[j], v);
		}
	if (hi - lo <= LEAF)
		return id;
	/* Split the widest conditioning dimension (most queries condition on 1..d-1). */
	int dim = d > 1 ? 1 : 0;
	for (int j = dim; j < d; j++)
		if (mx[j] - mn[j] > mx[dim] - mn[dim])
			dim = j;
	if (!(mx[dim] > mn[dim]))
		return id;
	/* Quickselect the median on dim. */
	int mid = (lo + hi) / 2, a = lo, b = hi - 1;
	while (a < b) {
		double piv = k->q[(size_t)k->idx[(a + b) / 2] * (size_t)d + (size_t)dim];
		int i = a, j = b;
		while (i <= j) {
			while (k->q[(size_t)k->idx[i] * (size_t)d + (size_t)dim] < piv)
				i++;
			while (k->q[(size_t)k->idx[j] * (size_t)d + (size_t)dim] > piv)
				j--;
			if (i <= j) {
				int t = k->idx[i];
				k->idx[i] = k->idx[j];
				k->idx[j] = t;
				i++;
				j--;
			}
		}
		if (mid <= j)
			b = j;
		else if (mid >= i)
			a = i;
		else
			break;
	}
	int l = build(k, lo, mid);
	int r = build(k, mid, hi);
	k->nodes[id].left = l;
	k->nodes[id].right = r;
	return id;
}

struct syn_kde *syn_kde_create(const double *pts, size_t n, int d, const double *sigma,
			       bool index)
{
	if (d < 1 || d > 32)
		return NULL;
	struct syn_kde *k = xcalloc(1, sizeof(*k));
	k->n = n;
	k->d = d;
	k->q = xmalloc(sizeof(double) * (n ? n : 1) * (size_t)d);
	k->p0 = xmalloc(sizeof(double) * (n ? n : 1));
	k->sigma0 = sigma[0];
	for (int j = 0; j < d && j < 32; j++)
		k->inv_sigma[j] = 1 / sigma[j];
	k->norm = 1;
	for (int j = 0; j < d; j++)
		k->norm /= sqrt(2 * M_PI) * sigma[j];
	for (size_t i = 0; i < n; i++) {
		k->p0[i] = pts[i * (size_t)d];
		for (int j = 0; j < d; j++)
			k->q[i * (size_t)d + (size_t)j] = pts[i * (size_t)d + (size_t)j] / sigma[j];
	}
	k->idx = xmalloc(sizeof(int) * (n ? n : 1));
	for (size_t i = 0; i < n; i++)
		k->idx[i] = (int)i;
	k->hits = xmalloc(sizeof(int) * (n ? n : 1));
	k->hit_d2 = xmalloc(sizeof(double) * (n ? n : 1));
	k->index = index && n > LEAF;
	if (k->index) {
		size_t max_nodes = 2 * n / (LEAF / 2) + 2;
		k->nodes = xmalloc(sizeof(*k->nodes) * max_nodes);
		k->box = xmalloc(sizeof(double) * 2 * (size_t)d * max_nodes);
		build(k, 0, (int)n);
	}
	return k;
}

void syn_kde_destroy(struct syn_kde *k)
{
	if (!k)
		return;
	free(k->q);
	free(k->p0);
	free(k->idx);
	free(k->nodes);
	free(k->box);
	free(k->hits);
	free(k->hit_d2);
	free(k);
}

size_t syn_kde_count(const struct syn_kde *k)
{
	return k->n;
}

uint64_t syn_kde_evaluations(const struct syn_kde *k)
{
	return k->evals;
}

static double dist2(const struct syn_kde *k, size_t i, const double *xq, uint32_t mask)
{
	const double *p = k->q + i * (size_t)k->d;
	double s = 0;
	for (int j = 0; j < k->d; j++)
		if (mask & (1u << j)) {
			double t = p[j] - xq[j];
			s += t * t;
		}
	return s;
}

static double box_dist2(const struct syn_kde *k, int node, const double *xq, uint32_t mask)
{
	const double *mn = k->box + (size_t)node * 2 * (size_t)k->d, *mx = mn + k->d;
	double s = 0;
	for (int j = 0; j < k->d; j++)
		if (mask & (1u << j)) {
			double t = xq[j] < mn[j] ? mn[j] - xq[j] : xq[j] > mx[j] ? xq[j] - mx[j] : 0;
			s += t * t;
		}
	return s;
}

static void nearest(struct syn_kde *k, int node, const double *xq, uint32_t mask, double *best)
{
	const struct node *nd = &k->nodes[node];
	if (nd->left < 0) {
		for (int i = nd->lo; i < nd->hi; i++) {
			double s = dist2(k, (size_t)k->idx[i], xq, mask);
			k->evals++;
			if (s < *best)
				*best = s;
		}
		return;
	}
	double dl = box_dist2(k, nd->left, xq, mask), dr = box_dist2(k, nd->right, xq, mask);
	int first = dl <= dr ? nd->left : nd->right, second = dl <= dr ? nd->right : nd->left;
	if (fmin(dl, dr) < *best)
		nearest(k, first, xq, mask, best);
	if (fmax(dl, dr) < *best)
		nearest(k, second, xq, mask, best);
}

static void range(struct syn_kde *k, int node, const double *xq, uint32_t mask, double r2,
		  size_t *m)
{
	const struct node *nd = &k->nodes[node];
	if (box_dist2(k, node, xq, mask) > r2)
		return;
	if (nd->left < 0) {
		for (int i = nd->lo; i < nd->hi; i++) {
			double s = dist2(k, (size_t)k->idx[i], xq, mask);
			k->evals++;
			if (s <= r2) {
				k->hits[*m] = k->idx[i];
				k->hit_d2[*m] = s;
				(*m)++;
			}
		}
		return;
	}
	range(k, nd->left, xq, mask, r2, m);
	range(k, nd->right, xq, mask, r2, m);
}

/* Fills hits/hit_d2 with the kernels that matter at x (own units) over the masked
 * dimensions and returns how many; *dmin is the smallest squared distance. */
static size_t gather(struct syn_kde *k, const double *x, uint32_t mask, double *dmin)
{
	double xq[32];
	for (int j = 0; j < k->d; j++)
		xq[j] = (mask & (1u << j)) ? x[j] * k->inv_sigma[j] : 0;
	size_t m = 0;
	if (!k->index || mask == 0) {
		double best = INFINITY;
		for (size_t i = 0; i < k->n; i++) {
			double s = mask ? dist2(k, i, xq, mask) : 0;
			k->hits[i] = (int)i;
			k->hit_d2[i] = s;
			best = fmin(best, s);
		}
		k->evals += k->n;
		*dmin = best;
		return k->n;
	}
	double best = INFINITY;
	nearest(k, 0, xq, mask, &best);
	range(k, 0, xq, mask, best + CUT, &m);
	*dmin = best;
	return m;
}

double syn_kde_density(const struct syn_kde *k, const double *x)
{
	double s = 0;
	for (size_t i = 0; i < k->n; i++) {
		double d2 = 0;
		for (int j = 0; j < k->d; j++) {
			double t = k->q[i * (size_t)k->d + (size_t)j] - x[j] * k->inv_sigma[j];
			d2 += t * t;
		}
		s += exp(-d2 / 2);
	}
	return k->n ? s * k->norm / (double)k->n : 0;
}

/* Conditioning mask (bits of dimensions 1..d-1) from the caller's (bit k-1 = dim k). */
static uint32_t cond_mask(const struct syn_kde *k, uint32_t mask)
{
	uint32_t all = k->d >= 32 ? 0xffffffffu : ((1u << k->d) - 1);
	return (mask << 1) & all & ~1u;
}

double syn_kde_cond_density(const struct syn_kde *k_, double x0, const double *c,
			    uint32_t mask)
{
	struct syn_kde *k = (struct syn_kde *)k_;   /* scratch and counters only */
	double dmin;
	size_t m = gather(k, c, cond_mask(k, mask), &dmin);
	double sw = 0, s = 0;
	for (size_t h = 0; h < m; h++) {
		double w = exp(-(k->hit_d2[h] - dmin) / 2);
		double t = (x0 - k->p0[k->hits[h]]) / k->sigma0;
		sw += w;
		s += w * exp(-t * t / 2);
	}
	return sw > 0 ? s / (sw * sqrt(2 * M_PI) * k->sigma0) : 0;
}

/* Insertion sort of the hits by point index: few hits, and mostly in order already. */
static void sort_hits(struct syn_kde *k, size_t m)
{
	for (size_t i = 1; i < m; i++) {
		int h = k->hits[i];
		double w = k->hit_d2[i];
		size_t j = i;
		for (; j > 0 && k->hits[j - 1] > h; j--) {
			k->hits[j] = k->hits[j - 1];
			k->hit_d2[j] = k->hit_d2[j - 1];
		}
		k->hits[j] = h;
		k->hit_d2[j] = w;
	}
}

double syn_kde_cond_sample(const struct syn_kde *k_, const double *c, uint32_t mask,
			   double u1, double g)
{
	struct syn_kde *k = (struct syn_kde *)k_;
	double dmin;
	size_t m = gather(k, c, cond_mask(k, mask), &dmin);
	if (m == 0)
		return 0;
	double sw = 0;
	for (size_t h = 0; h < m; h++) {
		k->hit_d2[h] = exp(-(k->hit_d2[h] - dmin) / 2);
		sw += k->hit_d2[h];
	}
	/* Pick in point order, so the tree and the full sum pick the same kernel for the
	 * same u1 (the tree finds its hits in another order). */
	if (k->index)
		sort_hits(k, m);
	double target = u1 * sw, acc = 0;
	size_t pick = m - 1;
	for (size_t h = 0; h < m; h++) {
		acc += k->hit_d2[h];
		if (acc >= target) {
			pick = h;
			break;
		}
	}
	return k->p0[k->hits[pick]] + k->sigma0 * g;
}

double syn_kde_shift(const struct syn_kde *k_, const double *x, double *dens)
{
	struct syn_kde *k = (struct syn_kde *)k_;
	uint32_t all = k->d >= 32 ? 0xffffffffu : ((1u << k->d) - 1);
	double dmin;
	size_t m = gather(k, x, all, &dmin);
	double sw = 0, s = 0;
	for (size_t h = 0; h < m; h++) {
		double w = exp(-(k->hit_d2[h] - dmin) / 2);
		sw += w;
		s += w * k->p0[k->hits[h]];
	}
	if (dens)
		*dens = sw * exp(-dmin / 2);
	return sw > 0 ? s / sw : x[0];
}
