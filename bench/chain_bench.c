/* SPDX-License-Identifier: MIT */
/* chain_bench: time to form the chain tracker's normal equations B^T B, B^T z, naive vs ours.
 *
 * Three cases, each timed as the best of --reps runs in thread CPU time (the machine is shared):
 *  1. dense: N rows of D unknowns with no structure (the scale: 80 000 x 36), cycled
 *     from a pool of 1024 cached rows. A naive double triple loop against a register-blocked
 *     float kernel (6 x 16 tiles, AVX2/FMA when the CPU has it; float blocks of 128 rows
 *     summed into double totals).
 *  2. chain: the same size, but as the tracker's rows are: N pixels of the last segment of a
 *     single chain of 35 DOFs (+ the scale = 36 unknowns). The previous per-pixel chain loop
 *     (a copy of the code trk_chain_add had before: (chain length)^2 / 2 per pixel, double),
 *     the rows formed per block plus the blocked float kernel, and trk_chain_add +
 *     trk_chain_normal (per-segment 6 x 6 moments folded into B^T B; see trk_chain.c).
 *  3. body: the CMU walk skeleton (97 unknowns) with pixels spread over the 19 segments the
 *     renderer's body gives capsules, in proportion to each capsule's outline area, as the
 *     tracker sees them (N = 20 000 and 5 700, the mean per iteration on the 640x480 walk).
 *     The old loop and trk_chain_add; then the solve: the old dense Cholesky of all unknowns
 *     and trk_chain_solve (factored in reverse tree order, where the tree causes no fill).
 * Each case also prints how far ours is from the reference ("gap": the largest difference of
 * a B^T B entry over sqrt of the product of its two diagonal entries, or of B^T z over its
 * largest entry).
 *
 * Usage: chain_bench [--reps N] [--pixels N]   (run from the repository root; MOCAP_DATA) */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define HAVE_AVX2_KERNEL 1
#endif

#include "common/xalloc.h"
#include "motion/motion.h"
#include "motion/rot.h"
#include "render/render.h"
#include "tracker/tracker.h"

static double now_cpu(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static unsigned long long rng_state = 0x9e3779b97f4a7c15ULL;
static double uniform(double lo, double hi)
{
	rng_state ^= rng_state >> 12;
	rng_state ^= rng_state << 25;
	rng_state ^= rng_state >> 27;
	return lo + (hi - lo) * (double)((rng_state * 2685821657736338717ULL) >> 11) * 0x1.0p-53;
}

/* Largest difference of b from the reference a: each B^T B entry against its own scale
 * sqrt(a_ii a_jj) (Cauchy-Schwarz), B^T z against its largest entry. Upper triangles. */
static double rel_gap(const double *a, const double *az, const double *b, const double *bz, int n)
{
	double gap = 0, gz = 0, mz = 0;

	for (int i = 0; i < n; i++) {
		double di = a[(size_t)i * n + i];

		mz = fmax(mz, fabs(az[i]));
		gz = fmax(gz, fabs(az[i] - bz[i]));
		for (int j = i; j < n; j++) {
			double dj = a[(size_t)j * n + j], d = fabs(a[(size_t)i * n + j] - b[(size_t)i * n + j]);

			gap = fmax(gap, di > 0 && dj > 0 ? d / sqrt(di * dj) : d);
		}
	}
	return fmax(gap, mz > 0 ? gz / mz : gz);
}

/* ---- dense rows ---------------------------------------------------------------------- */

/* Rows come from a pool of POOL rows used over and over, so that the kernels are measured
 * on cached data (in the tracker the rows would be formed block by block, in cache) and not
 * on memory bandwidth. rows: POOL x stride floats, column d = z; btb: d x d (upper), btz. */
#define POOL 1024

static void naive_dense(const float *rows, size_t n, int d, int stride, double *btb, double *btz)
{
	memset(btb, 0, (size_t)d * d * sizeof(double));
	memset(btz, 0, (size_t)d * sizeof(double));
	for (size_t i = 0; i < n; i++) {
		const float *r = rows + (i % POOL) * (size_t)stride;

		for (int a = 0; a < d; a++) {
			double ra = r[a];

			btz[a] += ra * r[d];
			for (int b = a; b < d; b++)
				btb[(size_t)a * d + b] += ra * r[b];
		}
	}
}

#define ROW_BLOCK 128 /* rows summed in float before they go into the double totals */
#define TILE_R 6
#define TILE_C 16

/* One 6 x 16 tile of R^T R over rows [0, m) of a block: acc[u][v] = sum r[a0+u] r[b0+v]. */
static void tile_scalar(const float *rows, int m, int stride, int a0, int b0, float acc[TILE_R][TILE_C])
{
	memset(acc, 0, sizeof(float) * TILE_R * TILE_C);
	for (int i = 0; i < m; i++) {
		const float *r = rows + (size_t)i * stride;

		for (int u = 0; u < TILE_R; u++)
			for (int v = 0; v < TILE_C; v++)
				acc[u][v] += r[a0 + u] * r[b0 + v];
	}
}

#ifdef HAVE_AVX2_KERNEL
__attribute__((target("avx2,fma"))) static void tile_avx2(const float *rows, int m, int stride, int a0,
							  int b0, float acc[TILE_R][TILE_C])
{
	__m256 c[TILE_R][2];

#pragma GCC unroll 6
	for (int u = 0; u < TILE_R; u++)
		c[u][0] = c[u][1] = _mm256_setzero_ps();
	for (int i = 0; i < m; i++) {
		const float *r = rows + (size_t)i * stride;
		__m256 b0v = _mm256_loadu_ps(r + b0), b1v = _mm256_loadu_ps(r + b0 + 8);

#pragma GCC unroll 6
		for (int u = 0; u < TILE_R; u++) {
			__m256 a = _mm256_broadcast_ss(r + a0 + u);

			c[u][0] = _mm256_fmadd_ps(a, b0v, c[u][0]);
			c[u][1] = _mm256_fmadd_ps(a, b1v, c[u][1]);
		}
	}
#pragma GCC unroll 6
	for (int u = 0; u < TILE_R; u++) {
		_mm256_storeu_ps(acc[u], c[u][0]);
		_mm256_storeu_ps(acc[u] + 8, c[u][1]);
	}
}
#endif

static int use_avx2;

/* Adds R^T R of one block of m augmented rows [B z] (d + 1 columns, zero-padded to stride,
 * a multiple of 16 covering the last column tile) to btb (upper) and btz, register-blocked. */
static void blocked_block(const float *blk, int m, int d, int stride, double *btb, double *btz)
{
	int cols = d + 1;
	float acc[TILE_R][TILE_C];

	for (int a0 = 0; a0 < d; a0 += TILE_R)
			for (int b0 = a0 / TILE_C * TILE_C; b0 < cols; b0 += TILE_C) {
#ifdef HAVE_AVX2_KERNEL
				if (use_avx2)
					tile_avx2(blk, m, stride, a0, b0, acc);
				else
#endif
					tile_scalar(blk, m, stride, a0, b0, acc);
				for (int u = 0; u < TILE_R && a0 + u < d; u++)
					for (int v = 0; v < TILE_C && b0 + v < cols; v++) {
						int a = a0 + u, b = b0 + v;

						if (b == d)
							btz[a] += acc[u][v];
						else if (b >= a)
							btb[(size_t)a * d + b] += acc[u][v];
					}
			}
}

static void blocked_dense(const float *rows, size_t n, int d, int stride, double *btb, double *btz)
{
	memset(btb, 0, (size_t)d * d * sizeof(double));
	memset(btz, 0, (size_t)d * sizeof(double));
	for (size_t i0 = 0; i0 < n; i0 += ROW_BLOCK)
		blocked_block(rows + (i0 % POOL) * (size_t)stride, (int)(n - i0 < ROW_BLOCK ? n - i0 : ROW_BLOCK), d,
			      stride, btb, btz);
}

static double best_of(int reps, void (*fn)(void *), void *arg)
{
	double best = INFINITY;

	for (int r = 0; r < reps; r++) {
		double t0 = now_cpu();

		fn(arg);
		best = fmin(best, now_cpu() - t0);
	}
	return best;
}

struct dense_job {
	const float *rows;
	size_t n;
	int d, stride;
	double *btb, *btz;
	void (*kernel)(const float *, size_t, int, int, double *, double *);
};

static void run_dense(void *arg)
{
	struct dense_job *j = arg;

	j->kernel(j->rows, j->n, j->d, j->stride, j->btb, j->btz);
}

static void bench_dense(size_t n, int d, int reps)
{
	int stride = (d + 1 + TILE_C - 1) / TILE_C * TILE_C;
	float *rows = xcalloc(POOL * (size_t)stride, sizeof(float));
	double *b1 = xcalloc((size_t)d * d, sizeof(double)), *z1 = xcalloc((size_t)d, sizeof(double));
	double *b2 = xcalloc((size_t)d * d, sizeof(double)), *z2 = xcalloc((size_t)d, sizeof(double));
	struct dense_job j = { rows, n, d, stride, b1, z1, naive_dense };
	double t_naive, t_blocked;

	for (size_t i = 0; i < POOL; i++)
		for (int a = 0; a <= d; a++)
			rows[i * (size_t)stride + a] = (float)uniform(-30, 30);
	t_naive = best_of(reps, run_dense, &j);
	j = (struct dense_job){ rows, n, d, stride, b2, z2, blocked_dense };
	t_blocked = best_of(reps, run_dense, &j);
	printf("dense %zu x %d:  naive double loop %7.2f ms | register-blocked float (%s) %6.2f ms"
	       " | gap %.1e\n",
	       n, d, 1e3 * t_naive, use_avx2 ? "AVX2" : "scalar", 1e3 * t_blocked, rel_gap(b1, z1, b2, z2, d));
	free(rows);
	free(b1);
	free(z1);
	free(b2);
	free(z2);
}

/* ---- the tracker's rows ------------------------------------------------------------- */

struct pixels {
	size_t n;
	int *joint;
	double (*img)[2], *depth, *grad, *it, *w;
};

/* The previous trk_chain_add, outside the library: rows from the camera-frame twists, each
 * pixel's (chain length + 1)^2 / 2 products scattered into B^T B. */
struct old_chain {
	const struct trk_body *body;
	int n, n_dofs;
	int *start, *len, *dofs;
	double (*twist)[6], (*cam_twist)[6];
	struct mo_xform *world;
	double *btb, *btz, *row;
	int *idx;
	struct trk_camera cam; /* set by old_begin */
};

static void old_create(struct old_chain *o, const struct trk_body *body)
{
	int nj = trk_body_n_joints(body), total = 0;

	o->body = body;
	o->n_dofs = trk_body_n_dofs(body);
	o->n = 1 + o->n_dofs;
	o->start = xcalloc((size_t)nj, sizeof(int));
	o->len = xcalloc((size_t)nj, sizeof(int));
	o->dofs = xcalloc((size_t)nj * o->n_dofs + 1, sizeof(int));
	for (int j = 0; j < nj; j++) {
		o->start[j] = total;
		for (int k = 0; k < o->n_dofs; k++)
			if (trk_body_dof_moves(body, k, j))
				o->dofs[total++] = k;
		o->len[j] = total - o->start[j];
	}
	o->twist = xcalloc((size_t)o->n_dofs, sizeof(*o->twist));
	o->cam_twist = xcalloc((size_t)o->n_dofs, sizeof(*o->cam_twist));
	o->world = xcalloc((size_t)nj, sizeof(*o->world));
	o->btb = xcalloc((size_t)o->n * o->n, sizeof(double));
	o->btz = xcalloc((size_t)o->n, sizeof(double));
	o->row = xcalloc((size_t)o->n, sizeof(double));
	o->idx = xcalloc((size_t)o->n, sizeof(int));
}

static void old_destroy(struct old_chain *o)
{
	free(o->start);
	free(o->len);
	free(o->dofs);
	free(o->twist);
	free(o->cam_twist);
	free(o->world);
	free(o->btb);
	free(o->btz);
	free(o->row);
	free(o->idx);
}

static void old_begin(struct old_chain *o, const struct trk_camera *cam, const double *values)
{
	o->cam = *cam;
	memset(o->btb, 0, (size_t)o->n * o->n * sizeof(double));
	memset(o->btz, 0, (size_t)o->n * sizeof(double));
	trk_body_twists(o->body, values, o->world, o->twist);
	for (int k = 0; k < o->n_dofs; k++) {
		const double *v = o->twist[k], *w = o->twist[k] + 3;
		double rv[3], rw[3], *out = o->cam_twist[k];

		mo_mat_vec(cam->r, v, rv);
		mo_mat_vec(cam->r, w, rw);
		out[0] = cam->scale * (rv[0] + cam->t[1] * rw[2] - cam->t[2] * rw[1]);
		out[1] = cam->scale * (rv[1] + cam->t[2] * rw[0] - cam->t[0] * rw[2]);
		out[2] = cam->scale * (rv[2] + cam->t[0] * rw[1] - cam->t[1] * rw[0]);
		out[3] = rw[0];
		out[4] = rw[1];
		out[5] = rw[2];
	}
}

/* One pixel's row: o->row[0..m) at unknowns o->idx[0..m); returns m. */
static int old_row(struct old_chain *o, int joint, const double img[2], double depth, double ix, double iy)
{
	double x = img[0] - o->cam.cx, y = img[1] - o->cam.cy, z = depth;
	const int *dofs = o->dofs + o->start[joint];
	int m = 0;

	o->idx[m] = 0;
	o->row[m++] = ix * x + iy * y;
	for (int i = 0; i < o->len[joint]; i++) {
		const double *t = o->cam_twist[dofs[i]];

		o->idx[m] = 1 + dofs[i];
		o->row[m++] = ix * (t[4] * z - t[5] * y + t[0]) + iy * (t[5] * x - t[3] * z + t[1]);
	}
	return m;
}

static void old_add(struct old_chain *o, int joint, const double img[2], double depth, double ix,
		    double iy, double it, double w)
{
	int m = old_row(o, joint, img, depth, ix, iy);

	for (int a = 0; a < m; a++) {
		double wa = w * o->row[a];
		double *line = o->btb + (size_t)o->idx[a] * o->n;

		o->btz[o->idx[a]] += wa * it;
		for (int b = a; b < m; b++)
			line[o->idx[b]] += wa * o->row[b];
	}
}

/* The previous trk_chain_solve: dense Cholesky of every unknown. */
static int old_solve(int n, const double *btb, const double *btz, double damping, double *l, double *phi)
{
	double maxd = 0;

	for (int i = 0; i < n; i++)
		maxd = fmax(maxd, btb[(size_t)i * n + i]);
	if (!(maxd > 0))
		return -EDOM;
	for (int i = 0; i < n; i++)
		for (int j = 0; j <= i; j++) {
			double v = btb[(size_t)j * n + i];

			if (i == j)
				v = v * (1 + damping) + 1e-12 * maxd;
			for (int k = 0; k < j; k++)
				v -= l[(size_t)i * n + k] * l[(size_t)j * n + k];
			if (i == j) {
				if (!(v > 0))
					return -EDOM;
				l[(size_t)i * n + i] = sqrt(v);
			} else {
				l[(size_t)i * n + j] = v / l[(size_t)j * n + j];
			}
		}
	for (int i = 0; i < n; i++) {
		double v = btz[i];

		for (int k = 0; k < i; k++)
			v -= l[(size_t)i * n + k] * phi[k];
		phi[i] = v / l[(size_t)i * n + i];
	}
	for (int i = n - 1; i >= 0; i--) {
		double v = phi[i];

		for (int k = i + 1; k < n; k++)
			v -= l[(size_t)k * n + i] * phi[k];
		phi[i] = v / l[(size_t)i * n + i];
	}
	return 0;
}

struct chain_job {
	struct old_chain *old;
	struct trk_chain *chain;
	const struct pixels *px;
	const struct trk_camera *cam;
	const double *values;
	float *rows;     /* for the blocked kernel: ROW_BLOCK x stride */
	int stride;
	double *btb, *btz;
	double prior;
};

static void run_old(void *arg)
{
	struct chain_job *j = arg;
	const struct pixels *p = j->px;

	old_begin(j->old, j->cam, j->values);
	for (size_t i = 0; i < p->n; i++)
		old_add(j->old, p->joint[i], p->img[i], p->depth[i], p->grad[2 * i], p->grad[2 * i + 1], p->it[i],
			p->w[i]);
}

static void run_new(void *arg)
{
	struct chain_job *j = arg;
	const struct pixels *p = j->px;

	trk_chain_begin(j->chain, j->cam, j->values);
	for (size_t i = 0; i < p->n; i++)
		trk_chain_add(j->chain, p->joint[i], p->img[i], p->depth[i], p->grad[2 * i], p->grad[2 * i + 1],
			      p->it[i], p->w[i]);
	trk_chain_normal(j->chain, j->btb, j->btz);
}

/* The register-blocked route in full: per block of pixels, form the rows (weighted by sqrt(w),
 * z as the last column) into a float block in cache, then add its R^T R. */
static void run_blocked(void *arg)
{
	struct chain_job *j = arg;
	struct old_chain *o = j->old;
	const struct pixels *p = j->px;
	int nu = o->n;

	old_begin(o, j->cam, j->values);
	memset(j->btb, 0, (size_t)nu * nu * sizeof(double));
	memset(j->btz, 0, (size_t)nu * sizeof(double));
	for (size_t i0 = 0; i0 < p->n; i0 += ROW_BLOCK) {
		int m = (int)(p->n - i0 < ROW_BLOCK ? p->n - i0 : ROW_BLOCK);

		for (int r = 0; r < m; r++) {
			size_t i = i0 + (size_t)r;
			float *row = j->rows + (size_t)r * j->stride;
			int mm = old_row(o, p->joint[i], p->img[i], p->depth[i], p->grad[2 * i], p->grad[2 * i + 1]);
			double sw = sqrt(p->w[i]);

			memset(row, 0, (size_t)j->stride * sizeof(float));
			for (int a = 0; a < mm; a++)
				row[o->idx[a]] = (float)(sw * o->row[a]);
			row[nu] = (float)(sw * p->it[i]);
		}
		blocked_block(j->rows, m, nu, j->stride, j->btb, j->btz);
	}
}

/* Pixels around the segments of the given joints (share[j] of them on joint j): points
 * near the joint's origin and along its frame's axes, projected by the camera. */
static void make_pixels(struct pixels *p, size_t n, const struct trk_body *body, const double *values,
			const struct trk_camera *cam, const double *share, double spread)
{
	int nj = trk_body_n_joints(body);
	struct mo_xform *world = xcalloc((size_t)nj, sizeof(*world));
	double total = 0, acc = 0;
	size_t i = 0;

	p->n = n;
	p->joint = xcalloc(n, sizeof(int));
	p->img = xcalloc(n, sizeof(*p->img));
	p->depth = xcalloc(n, sizeof(double));
	p->grad = xcalloc(2 * n, sizeof(double));
	p->it = xcalloc(n, sizeof(double));
	p->w = xcalloc(n, sizeof(double));
	trk_body_pose(body, values, world);
	for (int j = 0; j < nj; j++)
		total += share[j];
	for (int j = 0; j < nj; j++) {
		size_t end;

		acc += share[j];
		end = j == nj - 1 ? n : (size_t)((double)n * acc / total);
		for (; i < end; i++) {
			double local[3], x[3];

			for (int a = 0; a < 3; a++)
				local[a] = uniform(-spread, spread);
			mo_mat_vec(world[j].r, local, x);
			for (int a = 0; a < 3; a++)
				x[a] += world[j].t[a];
			p->joint[i] = j;
			trk_camera_project(cam, x, p->img[i], &p->depth[i]);
			p->grad[2 * i] = uniform(-20, 20);
			p->grad[2 * i + 1] = uniform(-20, 20);
			p->it[i] = uniform(-5, 5);
			p->w[i] = uniform(0, 1) < 0.8 ? 1 : uniform(0, 1); /* as robust weights */
		}
	}
	free(world);
}

static void free_pixels(struct pixels *p)
{
	free(p->joint);
	free(p->img);
	free(p->depth);
	free(p->grad);
	free(p->it);
	free(p->w);
}

static void bench_rows(const char *label, const struct mo_motion *m, const double *share, size_t n,
		       double spread, int reps, int with_blocked, int with_solve)
{
	struct trk_body *body;
	struct trk_chain *chain;
	struct old_chain old = { 0 };
	struct pixels px;
	int nc = m->n_channels, nu = 1 + nc;
	double *values = xcalloc((size_t)nc + 1, sizeof(double));
	double *btb = xcalloc((size_t)nu * nu, sizeof(double)), *btz = xcalloc((size_t)nu, sizeof(double));
	struct trk_camera cam = { .r = { 1, 0, 0, 0, -0.98, -0.199, 0, 0.199, -0.98 },
				  .t = { 0.5, -1.0, 100 }, .scale = 6.0, .cx = 320, .cy = 240 };
	struct chain_job j;
	double t_old, t_new, t_blocked = 0, gap;

	if (trk_body_create(m, &body) || trk_chain_create(body, &chain)) {
		fprintf(stderr, "%s: cannot make the body\n", label);
		exit(1);
	}
	old_create(&old, body);
	for (int k = 0; k < nc; k++)
		values[k] = trk_body_dof_rotation(body, k) ? uniform(-30, 30) : uniform(-3, 3);
	make_pixels(&px, n, body, values, &cam, share, spread);
	j = (struct chain_job){ .old = &old, .chain = chain, .px = &px, .cam = &cam, .values = values,
				.btb = btb, .btz = btz };
	t_old = best_of(reps, run_old, &j);
	t_new = best_of(reps, run_new, &j);
	gap = rel_gap(old.btb, old.btz, btb, btz, nu);
	printf("%s: %zu pixels, %d unknowns:  previous per-pixel chain loop %7.3f ms | trk_chain_add + fold"
	       " %6.3f ms (%.1fx) | gap %.1e\n",
	       label, n, nu, 1e3 * t_old, 1e3 * t_new, t_old / t_new, gap);
	if (with_blocked) {
		j.stride = (nu + 1 + TILE_C - 1) / TILE_C * TILE_C;
		double *ref = xcalloc((size_t)nu * nu, sizeof(double)), *refz = xcalloc((size_t)nu, sizeof(double));

		j.rows = xcalloc(ROW_BLOCK * (size_t)j.stride, sizeof(float));
		run_old(&j);
		memcpy(ref, old.btb, (size_t)nu * nu * sizeof(double));
		memcpy(refz, old.btz, (size_t)nu * sizeof(double));
		t_blocked = best_of(reps, run_blocked, &j);
		printf("%*s  rows formed per block of %d + register-blocked float kernel %6.3f ms | gap %.1e\n",
		       (int)strlen(label), "", ROW_BLOCK, 1e3 * t_blocked, rel_gap(ref, refz, btb, btz, nu));
		free(j.rows);
		free(ref);
		free(refz);
	}
	if (with_solve) {
		double *l = xcalloc((size_t)nu * nu, sizeof(double)), *phi0 = xcalloc((size_t)nu, sizeof(double));
		double *phi1 = xcalloc((size_t)nu, sizeof(double)), t0, t_s0 = INFINITY, t_s1 = INFINITY, dphi = 0;
		double *full = xcalloc((size_t)nu * nu, sizeof(double)), *fz = xcalloc((size_t)nu, sizeof(double));

		/* As the tracker calls it: mocap track's prior 0.001 on every DOF, scale held. */
		run_new(&j);
		trk_chain_prior(chain, 0.001, 1e6, NULL);
		trk_chain_normal(chain, full, fz);
		for (int r = 0; r < reps; r++) {
			t0 = now_cpu();
			old_solve(nu, full, fz, 1e-3, l, phi0);
			t_s0 = fmin(t_s0, now_cpu() - t0);
			t0 = now_cpu();
			trk_chain_solve(chain, 1e-3, phi1);
			t_s1 = fmin(t_s1, now_cpu() - t0);
		}
		for (int k = 0; k < nu; k++)
			dphi = fmax(dphi, fabs(phi0[k] - phi1[k]));
		printf("%*s  solve: dense Cholesky of all %d unknowns %6.3f ms | trk_chain_solve %6.3f ms"
		       " | largest phi difference %.1e\n",
		       (int)strlen(label), "", nu, 1e3 * t_s0, 1e3 * t_s1, dphi);
		free(l);
		free(phi0);
		free(phi1);
		free(full);
		free(fz);
	}
	free_pixels(&px);
	old_destroy(&old);
	trk_chain_destroy(chain);
	trk_body_destroy(body);
	free(values);
	free(btb);
	free(btz);
}

/* Hips (6 channels) -> 9 joints of 3 rotations -> 1 of 2 -> End: one chain of 35 DOFs. */
static struct mo_motion *long_chain(void)
{
	static const uint8_t root6[6] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_YROT, MO_XROT };
	static const uint8_t rot3[3] = { MO_ZROT, MO_XROT, MO_YROT }, rot2[2] = { MO_XROT, MO_ZROT };
	struct mo_motion *m = mo_motion_create();
	double o0[3] = { 0, 0, 0 }, off[3] = { 0.4, -2.0, 0.3 };
	int p = mo_motion_add_joint(m, "Hips", -1, o0, root6, 6, false);
	char name[32];

	for (int i = 0; i < 10; i++) {
		snprintf(name, sizeof(name), "J%d", i);
		p = mo_motion_add_joint(m, name, p, off, i < 9 ? rot3 : rot2, i < 9 ? 3 : 2, false);
	}
	mo_motion_add_joint(m, "J_End", p, off, NULL, 0, true);
	mo_motion_set_frames(m, 1);
	return m;
}

int main(int argc, char **argv)
{
	int reps = 5;
	size_t pixels = 80000;
	const char *data = getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "/work/shared/data";
	char walk[512];

	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--reps") && i + 1 < argc)
			reps = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--pixels") && i + 1 < argc)
			pixels = (size_t)atol(argv[++i]);
		else {
			fprintf(stderr, "usage: chain_bench [--reps N] [--pixels N]\n");
			return 2;
		}
	}
	if (reps < 1 || pixels < 1) {
		fprintf(stderr, "chain_bench: --reps and --pixels must be positive\n");
		return 2;
	}
#ifdef HAVE_AVX2_KERNEL
	__builtin_cpu_init();
	use_avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
	printf("chain_bench: best of %d, thread CPU time\n", reps);
	bench_dense(pixels, 36, reps);

	struct mo_motion *lc = long_chain();
	double *share = xcalloc((size_t)lc->n_joints, sizeof(double));

	share[lc->n_joints - 2] = 1; /* every pixel on the last segment: 36-wide rows */
	bench_rows("chain", lc, share, pixels, 1.0, reps, 1, 0);
	free(share);
	mo_motion_destroy(lc);

	struct mo_motion *m = NULL;
	struct rnd_body *rb = NULL;

	snprintf(walk, sizeof(walk), "%s/bvh/cmu_07_01_walk.bvh", data);
	if (mo_bvh_read(walk, NULL, &m) || rnd_body_create(m, 0, NULL, &rb)) {
		fprintf(stderr, "chain_bench: cannot read %s (MOCAP_DATA)\n", walk);
		mo_motion_destroy(m);
		return 1;
	}
	share = xcalloc((size_t)m->n_joints, sizeof(double));
	for (int s = 0; s < rb->n_segments; s++) {
		const struct rnd_segment *g = &rb->seg[s];
		double len = sqrt((g->b[0] - g->a[0]) * (g->b[0] - g->a[0]) + (g->b[1] - g->a[1]) * (g->b[1] - g->a[1]) +
				  (g->b[2] - g->a[2]) * (g->b[2] - g->a[2]));

		share[g->joint] += 2 * g->radius * len + M_PI * g->radius * g->radius;
	}
	printf("body: %d segments with capsules\n", rb->n_segments);
	bench_rows("body", m, share, 20000, 1.0, reps, 0, 1);
	bench_rows("body", m, share, 5700, 1.0, reps, 0, 1);
	free(share);
	rnd_body_destroy(rb);
	mo_motion_destroy(m);
	return 0;
}
