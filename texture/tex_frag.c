/* SPDX-License-Identifier: MIT */
/* tex_frag: breaking a curve into fragments at the turning points of one matching angle,
 * and the linear resampling that lets fragments of different lengths be compared. */
#include "texture/texture.h"

static int sign_of(double d, int prev)
{
	if (d > 0)
		return 1;
	if (d < 0)
		return -1;
	return prev;   /* a flat step (a held key) does not turn the curve */
}

size_t tex_fragment_breaks(const double *x, size_t n, size_t *b)
{
	size_t m = 0;
	int prev = 0;

	if (n < 2)
		return 0;
	b[0] = 0;
	for (size_t i = 0; i + 1 < n; i++) {
		int s = sign_of(x[i + 1] - x[i], prev);

		/* Step i runs from sample i to i+1: a sign change at it means sample i turns. */
		if (prev && s != prev && i > b[m])
			b[++m] = i;
		prev = s;
	}
	b[++m] = n - 1;
	return m;
}

void tex_resample(const double *in, size_t n_in, double *out, size_t n_out)
{
	if (n_out == 1 || n_in == 1) {
		for (size_t i = 0; i < n_out; i++)
			out[i] = in[0];
		return;
	}
	double step = (double)(n_in - 1) / (double)(n_out - 1);
	for (size_t i = 0; i < n_out; i++) {
		double t = (double)i * step;
		size_t k = (size_t)t;

		if (k >= n_in - 1) {
			out[i] = in[n_in - 1];
			continue;
		}
		t -= (double)k;
		out[i] = in[k] + t * (in[k + 1] - in[k]);
	}
	out[n_out - 1] = in[n_in - 1];
}
