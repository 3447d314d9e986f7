/* SPDX-License-Identifier: MIT */
/* Kernel densities on small known data: the joint and conditional densities integrate
 * to 1, conditioning picks the right kernels, sampling follows the conditional, and
 * the k-d tree gives the full sum's answers while evaluating fewer kernels. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "tests/check.h"
#include "texture/synth.h"

static double uni(uint64_t *s)
{
	*s = *s * 6364136223846793005ull + 1442695040888963407ull;
	return ((double)(*s >> 11) + 0.5) / 9007199254740992.0;
}

static double gau(uint64_t *s)
{
	return sqrt(-2 * log(uni(s))) * cos(2 * M_PI * uni(s));
}

int main(void)
{
	/* Three 2-D points; widths 0.5 and 1. */
	const double pts[6] = { 0, 0, 10, 5, 1, 0.5 };
	const double sig[2] = { 0.5, 1 };
	struct syn_kde *k = syn_kde_create(pts, 3, 2, sig, false);
	CHECK(syn_kde_count(k) == 3);

	/* The joint density integrates to 1 (midpoint rule, step 0.02 over +-8 widths). */
	double s = 0, hx = 0.02, hy = 0.02;
	for (double x = -4; x < 14; x += hx)
		for (double y = -8; y < 13; y += hy) {
			const double q[2] = { x + hx / 2, y + hy / 2 };
			s += syn_kde_density(k, q) * hx * hy;
		}
	CHECK_NEAR(s, 1, 1e-6);   /* the midpoint rule on Gaussians is far better than this */

	/* Conditionals integrate to 1 for any conditioning value and the 1-D marginal. */
	for (double c = -2; c <= 7; c += 1.5) {
		const double cv[2] = { 0, c };
		for (uint32_t mask = 0; mask <= 1; mask++) {
			double a = 0, h = 0.01;
			for (double x = -6; x < 16; x += h)
				a += syn_kde_cond_density(k, x + h / 2, cv, mask) * h;
			CHECK_NEAR(a, 1, 1e-6);
		}
	}

	/* Conditioned on y = 5 only the point (10, 5) counts (the others are >4.5 widths
	 * away: weights e^-10 and e^-12.5 of it), so p(x | y=5) is N(10, 0.5) to 1e-4. */
	const double c5[2] = { 0, 5 };
	CHECK_NEAR(syn_kde_cond_density(k, 10, c5, 1), 1 / (sqrt(2 * M_PI) * 0.5), 1e-4);
	/* Half way between y = 0 and y = 0.5 the two near points weigh the same. */
	const double cq[2] = { 0, 0.25 };
	double g0 = exp(-0.5 * 0.25 * 0.25), g1 = exp(-0.5 * 0.25 * 0.25), g2 = exp(-0.5 * 4.75 * 4.75);
	double want = (g0 * exp(-0.5 * 0.25 / 0.25 * 0) + g1 * exp(-0.5 * 1.0 / 0.25) +
		       g2 * exp(-0.5 * 100.0 / 0.25)) / ((g0 + g1 + g2) * sqrt(2 * M_PI) * 0.5);
	CHECK_NEAR(syn_kde_cond_density(k, 0, cq, 1), want, 1e-12);   /* the formula itself */

	/* Sampling p(x | y = 0.25): half the draws from the kernel at 0, half at 1. */
	uint64_t r = 42;
	double mean = 0, var = 0;
	const int n = 40000;
	for (int i = 0; i < n; i++) {
		double x = syn_kde_cond_sample(k, cq, 1, uni(&r), gau(&r));
		mean += x;
		var += x * x;
	}
	mean /= n;
	var = var / n - mean * mean;
	/* Mixture of N(0, .25) and N(1, .25) at equal weight (the third is e^-11 away):
	 * mean 0.5, variance 0.25 + 0.25 = 0.5. 5 sigma of the estimates: 0.018, 0.02. */
	CHECK_NEAR(mean, 0.5, 0.018);
	CHECK_NEAR(var, 0.5, 0.02);
	/* Mean shift from (0.8, 0.2) moves towards the kernels at x = 0 and 1, weighted. */
	const double xs[2] = { 0.8, 0.2 };
	double shift = syn_kde_shift(k, xs, NULL);
	CHECK(shift > 0 && shift < 1);
	syn_kde_destroy(k);

	/* The tree: 3000 points in 6-D on a curve with noise (as phase data lies), against
	 * the full sum on the same queries. */
	const int np = 3000, d = 6;
	double *p = malloc(sizeof(double) * np * d), sg[6];
	for (int i = 0; i < np; i++)
		for (int j = 0; j < d; j++)
			p[i * d + j] = sin(0.01 * i * (j + 1) + j) + 0.05 * gau(&r);
	for (int j = 0; j < d; j++)
		sg[j] = 0.07;
	struct syn_kde *full = syn_kde_create(p, (size_t)np, d, sg, false);
	struct syn_kde *tree = syn_kde_create(p, (size_t)np, d, sg, true);
	for (int q = 0; q < 200; q++) {
		double x[6];
		for (int j = 0; j < d; j++)
			x[j] = p[(q * 13 % np) * d + j] + 0.05 * gau(&r);
		for (uint32_t mask = 1; mask <= 31; mask = mask * 2 + 1) {
			double a = syn_kde_cond_density(full, x[0], x, mask);
			double b = syn_kde_cond_density(tree, x[0], x, mask);
			CHECK_NEAR(b, a, 1e-9 * (1 + a));   /* kernels dropped weigh < 1e-12 each */
		}
		CHECK_NEAR(syn_kde_shift(tree, x, NULL), syn_kde_shift(full, x, NULL), 1e-9);
	}
	CHECK(syn_kde_evaluations(tree) < syn_kde_evaluations(full) / 2);
	syn_kde_destroy(full);
	syn_kde_destroy(tree);
	free(p);
	return 0;
}
