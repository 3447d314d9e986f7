/* SPDX-License-Identifier: MIT */
/* texture bands: the Laplacian pyramid sums back to the signal and splits frequencies. */
#include "texture/texture.h"

#include <math.h>
#include <stdlib.h>

#include "tests/check.h"

static double lcg(unsigned *s)
{
	*s = *s * 1103515245u + 12345u;
	return ((*s >> 8) & 0xffff) / 65536.0 - 0.5;
}

static double energy(const double *x, size_t n)
{
	double e = 0;

	for (size_t i = 0; i < n; i++)
		e += x[i] * x[i];
	return e / (double)n;
}

int main(void)
{
	size_t lens[] = { 3, 7, 24, 100, 1901 };
	unsigned seed = 7;

	CHECK(tex_band_count(1, 8) == 1);
	CHECK(tex_band_count(2, 8) == 1);
	CHECK(tex_band_count(3, 8) == 2);
	CHECK(tex_band_count(24, 8) == 5);     /* levels 0..3 reach 2, 4, 8, 16 < 24 */
	CHECK(tex_band_count(10000, 8) == 8);
	CHECK(tex_band_count(10000, 20) == TEX_MAX_BANDS);

	for (size_t li = 0; li < sizeof(lens) / sizeof(lens[0]); li++) {
		size_t n = lens[li];
		int nb = tex_band_count(n, 8);
		double *x = malloc(n * sizeof(*x)), *bands = malloc(8 * n * sizeof(*bands));
		double *scratch = malloc(2 * n * sizeof(*scratch)), *r = malloc(n * sizeof(*r));

		for (size_t i = 0; i < n; i++)
			x[i] = 40 * sin(0.05 * i) + 10 * lcg(&seed) + 100;
		tex_pyramid(x, n, nb, bands, scratch);
		for (size_t i = 0; i < n; i++) {
			double sum = 0;

			for (int b = 0; b < nb; b++)
				sum += bands[b * n + i];
			/* Telescoping sum: only rounding of ~nb additions of values ~150. */
			CHECK_NEAR(sum, x[i], 1e-11);
		}
		/* A band range is the sum of those pyramid bands. */
		for (int lo = 1; lo <= nb; lo++)
			for (int hi = lo; hi <= nb; hi++) {
				tex_band_range(x, n, nb, lo, hi, r, scratch);
				for (size_t i = 0; i < n; i++) {
					double sum = 0;

					for (int b = lo; b <= hi; b++)
						sum += bands[(b - 1) * n + i];
					CHECK_NEAR(r[i], sum, 1e-10);   /* rounding, as above */
				}
			}
		free(x);
		free(bands);
		free(scratch);
		free(r);
	}

	/* Frequencies land in the right bands: a constant lives in the last band only; a
	 * fast oscillation (period 4) in band 1; a slow one (period 200) in the low bands. */
	{
		size_t n = 1000;
		double *x = malloc(n * sizeof(*x)), *bands = malloc(8 * n * sizeof(*bands));
		double *scratch = malloc(2 * n * sizeof(*scratch));

		for (size_t i = 0; i < n; i++)
			x[i] = 5.0;
		tex_pyramid(x, n, 8, bands, scratch);
		for (int b = 0; b < 7; b++)
			CHECK(energy(bands + b * n, n) < 1e-24);
		CHECK_NEAR(bands[7 * n + 500], 5.0, 1e-12);

		for (size_t i = 0; i < n; i++)
			x[i] = sin(M_PI / 2 * i);
		tex_pyramid(x, n, 8, bands, scratch);
		/* [1 4 6 4 1]/16 has zero gain at period 4 (1 - 6/16 ... = 0 for cos(pi/2 k)):
		 * the gain is (6 + 8 cos w + 2 cos 2w)/16 = (6 - 2)/16 at w = pi/2, so band 1
		 * holds 1 - 1/4 of the amplitude and the rest goes lower. */
		CHECK(energy(bands, n) > 0.5 * energy(x, n));

		for (size_t i = 0; i < n; i++)
			x[i] = sin(2 * M_PI * i / 200.0);
		tex_pyramid(x, n, 8, bands, scratch);
		CHECK(energy(bands, n) < 1e-3 * energy(x, n));
		CHECK(energy(bands + 5 * n, n) + energy(bands + 6 * n, n) > 0.3 * energy(x, n));
		free(x);
		free(bands);
		free(scratch);
	}
	return 0;
}
