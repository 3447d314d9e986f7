/* SPDX-License-Identifier: MIT */
/* tex_join: joining the chosen fragments into one curve (5.3.4): skew each fragment onto
 * new end points shared with its neighbours, then smooth every join that was not
 * consecutive in the data with a blended quadratic.
 *
 * The printed blend weight (eq 5.1) is garbled; the one used here is
 *   f(t) = cos^2(pi t / (2N)) = (1 + cos(pi t / N)) / 2,
 * t the signed distance from the join in samples: 1 at the join, 0 at |t| = N, smooth at
 * both ends, so s(t) = f(t) q(t) + (1 - f(t)) m(t) (eq 5.2) changes nothing N away. */
#include "texture/texture.h"

#include <math.h>
#include <string.h>

/* Least-squares q(d) = c0 + c1 d + c2 d^2 over the samples d in [-n, -2] u [2, n] around
 * t (clipped to the curve). Returns false with fewer than 3 samples. */
static bool fit_quadratic(const double *m, size_t len, size_t t, int n, double c[3])
{
	double s[5] = { 0 }, r[3] = { 0 };
	int used = 0;

	for (int d = -n; d <= n; d++) {
		long i = (long)t + d;
		double p = 1;

		if (d > -2 && d < 2)
			continue;
		if (i < 0 || i >= (long)len)
			continue;
		for (int k = 0; k < 5; k++, p *= d) {
			s[k] += p;
			if (k < 3)
				r[k] += p * m[i];
		}
		used++;
	}
	if (used < 3)
		return false;
	/* Normal equations A c = r, A[i][j] = s[i + j], solved by Cramer's rule (3x3). */
	double a[3][3] = { { s[0], s[1], s[2] }, { s[1], s[2], s[3] }, { s[2], s[3], s[4] } };
	double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
		     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
		     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
	if (fabs(det) < 1e-12)
		return false;   /* all samples on one or two abscissae: no quadratic */
	for (int k = 0; k < 3; k++) {
		double b[3][3];

		memcpy(b, a, sizeof(b));
		for (int i = 0; i < 3; i++)
			b[i][k] = r[i];
		c[k] = (b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) -
			b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0]) +
			b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0])) / det;
	}
	return true;
}

void tex_join(const double *frags, const size_t *b, size_t m, const bool *consecutive,
	      int blend, double *out)
{
	const double *fr = frags;
	size_t n;

	if (!m)
		return;
	n = b[m] + 1;
	for (size_t j = 0; j < m; j++) {
		size_t len = b[j + 1] - b[j] + 1;
		const double *next = fr + len;
		double o0 = fr[0], o1 = fr[len - 1];
		double n0 = j > 0 ? 0.5 * (o0 + fr[-1]) : o0;   /* fr[-1]: last of fragment j-1 */
		double n1 = j + 1 < m ? 0.5 * (o1 + next[0]) : o1;

		for (size_t i = 0; i < len; i++) {
			double u = (double)i / (double)(len - 1);

			out[b[j] + i] = fr[i] + (n0 - o0) + u * ((n1 - n0) - (o1 - o0));
		}
		fr = next;
	}
	if (blend < 3)
		return;
	for (size_t j = 0; j + 1 < m; j++) {
		size_t t = b[j + 1];
		double c[3];

		if (consecutive[j])
			continue;
		/* Fit on the curve as joined so far; the blends of nearby joins then chain. */
		if (!fit_quadratic(out, n, t, blend, c))
			continue;
		for (int d = -blend + 1; d < blend; d++) {
			long i = (long)t + d;
			double w = cos(M_PI * d / (2.0 * blend));

			if (i < 0 || i >= (long)n)
				continue;
			w *= w;
			out[i] = w * (c[0] + d * (c[1] + d * c[2])) + (1 - w) * out[i];
		}
	}
}
