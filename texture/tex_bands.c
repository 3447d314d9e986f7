/* SPDX-License-Identifier: MIT */
/* tex_bands: the Laplacian pyramid of a motion signal without subsampling (thesis 5.3.1,
 * after Bruderlin & Williams): low-pass level k+1 is level k smoothed by a 5-tap kernel
 * spread by 2^k, and band k+1 = level k - level k+1, so the bands telescope back to the
 * signal exactly (up to rounding). */
#include "texture/texture.h"

#include <string.h>

/* Mirrors an index into 0..n-1 (the end sample is not repeated), folding as often as a
 * wide kernel needs on a short signal. */
static size_t mirror(long i, size_t n)
{
	long period;

	if (n == 1)
		return 0;
	period = 2 * ((long)n - 1);
	i %= period;
	if (i < 0)
		i += period;
	return (size_t)(i < (long)n ? i : period - i);
}

int tex_band_count(size_t n, int max_bands)
{
	int b = 1;

	if (max_bands > TEX_MAX_BANDS)
		max_bands = TEX_MAX_BANDS;
	/* Level k (0-based) reaches 2 * 2^k samples each side; keep that within the signal. */
	while (b < max_bands && (size_t)(4u << (b - 1)) < 2 * n)
		b++;
	return b;
}

void tex_smooth(const double *in, size_t n, int level, double *out)
{
	long s = 1L << level;
	long ln = (long)n;

	long lo = 2 * s < ln ? 2 * s : ln, hi = ln - 2 * s > lo ? ln - 2 * s : lo;

	/* The ends mirror; the middle, nearly all of a long take, runs branch-free so the
	 * compiler can vectorize it. */
	for (long i = 0; i < lo; i++)
		out[i] = (in[mirror(i - 2 * s, n)] + 4 * in[mirror(i - s, n)] + 6 * in[i] +
			  4 * in[mirror(i + s, n)] + in[mirror(i + 2 * s, n)]) * (1.0 / 16.0);
	for (long i = lo; i < hi; i++)
		out[i] = (in[i - 2 * s] + 4 * in[i - s] + 6 * in[i] + 4 * in[i + s] +
			  in[i + 2 * s]) * (1.0 / 16.0);
	for (long i = hi; i < ln; i++)
		out[i] = (in[mirror(i - 2 * s, n)] + 4 * in[mirror(i - s, n)] + 6 * in[i] +
			  4 * in[mirror(i + s, n)] + in[mirror(i + 2 * s, n)]) * (1.0 / 16.0);
}

void tex_pyramid(const double *x, size_t n, int n_bands, double *bands, double *scratch)
{
	double *g = scratch, *next = scratch + n;

	memcpy(g, x, n * sizeof(*g));
	for (int b = 0; b + 1 < n_bands; b++) {
		double *band = bands + (size_t)b * n;

		tex_smooth(g, n, b, next);
		for (size_t i = 0; i < n; i++)
			band[i] = g[i] - next[i];
		double *t = g;
		g = next;
		next = t;
	}
	memcpy(bands + (size_t)(n_bands - 1) * n, g, n * sizeof(*g));
}

/* Low-pass level `level` (0 = the signal) into out, using tmp. */
static void lowpass(const double *x, size_t n, int level, double *out, double *tmp)
{
	const double *src = x;

	if (level == 0) {
		memcpy(out, x, n * sizeof(*out));
		return;
	}
	/* Alternate so that the last smoothing lands in out. */
	double *dst = (level % 2) ? out : tmp;
	for (int k = 0; k < level; k++) {
		tex_smooth(src, n, k, dst);
		src = dst;
		dst = (dst == out) ? tmp : out;
	}
}

void tex_band_range(const double *x, size_t n, int n_bands, int lo, int hi, double *out,
		    double *scratch)
{
	double *hi_level = scratch, *tmp = scratch + n;

	if (hi > n_bands)
		hi = n_bands;
	if (lo < 1)
		lo = 1;
	/* bands lo..hi = level(lo-1) - level(hi), and the last band is level(n_bands-1). */
	lowpass(x, n, lo - 1, out, tmp);
	if (hi >= n_bands)
		return;
	/* level(hi) goes on from level(lo-1) rather than from the signal again. */
	const double *src = out;
	double *dst = ((hi - lo + 1) % 2) ? hi_level : tmp;
	for (int k = lo - 1; k < hi; k++) {
		tex_smooth(src, n, k, dst);
		src = dst;
		dst = dst == hi_level ? tmp : hi_level;
	}
	for (size_t i = 0; i < n; i++)
		out[i] -= hi_level[i];
}
