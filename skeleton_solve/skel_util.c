/* SPDX-License-Identifier: MIT */
/* skel_util: the distance map and small solver both image sides of skeleton_solve use. */
#include "skeleton_solve/skel_private.h"

#include <math.h>

/* Chamfer (3-4) distance of every pixel to the nearest pixel of another segment (the
 * background and the image border count): how far inside its own segment a pixel is. */
void skel_distance_map(const uint8_t *seg, unsigned w, unsigned h, float *d)
{
	const float big = 1e9f;

	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			size_t i = (size_t)y * w + x;
			d[i] = seg[i] ? big : 0;
		}
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			size_t i = (size_t)y * w + x;
			if (!d[i])
				continue;
			float v = d[i];
			uint8_t s = seg[i];
			/* a neighbour of another label (or outside) is at distance 3 (one pixel) */
			float l = x ? (seg[i - 1] == s ? d[i - 1] + 3 : 3) : 3;
			float u = y ? (seg[i - w] == s ? d[i - w] + 3 : 3) : 3;
			float ul = x && y ? (seg[i - w - 1] == s ? d[i - w - 1] + 4 : 4) : 4;
			float ur = y && x + 1 < w ? (seg[i - w + 1] == s ? d[i - w + 1] + 4 : 4) : 4;
			v = fminf(fminf(v, l), fminf(u, fminf(ul, ur)));
			d[i] = v;
		}
	for (unsigned y = h; y-- > 0;)
		for (unsigned x = w; x-- > 0;) {
			size_t i = (size_t)y * w + x;
			if (!d[i])
				continue;
			float v = d[i];
			uint8_t s = seg[i];
			float r = x + 1 < w ? (seg[i + 1] == s ? d[i + 1] + 3 : 3) : 3;
			float dn = y + 1 < h ? (seg[i + w] == s ? d[i + w] + 3 : 3) : 3;
			float dr = x + 1 < w && y + 1 < h ? (seg[i + w + 1] == s ? d[i + w + 1] + 4 : 4) : 4;
			float dl = x && y + 1 < h ? (seg[i + w - 1] == s ? d[i + w - 1] + 4 : 4) : 4;
			v = fminf(fminf(v, r), fminf(dn, fminf(dr, dl)));
			d[i] = v;
		}
	for (size_t i = 0; i < (size_t)w * h; i++)
		d[i] /= 3;
}

/* Solves the n x n system a x = b in place (Gaussian elimination, partial pivoting).
 * Returns 0 or -1 if singular. */
int skel_solve_small(double *a, double *b, int n)
{
	for (int c = 0; c < n; c++) {
		int p = c;
		for (int r = c + 1; r < n; r++)
			if (fabs(a[r * n + c]) > fabs(a[p * n + c]))
				p = r;
		if (!(fabs(a[p * n + c]) > 1e-12 * (fabs(a[0]) + 1e-30)))
			return -1;
		if (p != c) {
			for (int k = 0; k < n; k++) {
				double tmp = a[c * n + k];
				a[c * n + k] = a[p * n + k];
				a[p * n + k] = tmp;
			}
			double tmp = b[c];
			b[c] = b[p];
			b[p] = tmp;
		}
		for (int r = c + 1; r < n; r++) {
			double f = a[r * n + c] / a[c * n + c];
			for (int k = c; k < n; k++)
				a[r * n + k] -= f * a[c * n + k];
			b[r] -= f * b[c];
		}
	}
	for (int c = n - 1; c >= 0; c--) {
		for (int k = c + 1; k < n; k++)
			b[c] -= a[c * n + k] * b[k];
		b[c] /= a[c * n + c];
	}
	return 0;
}

void skel_clear_discs(float *d, unsigned w, unsigned h, const double (*discs)[3], int n)
{
	for (int k = 0; k < n; k++) {
		double r = discs[k][2];
		if (!(r > 0))
			continue;
		int x0 = (int)floor(discs[k][0] - r), x1 = (int)ceil(discs[k][0] + r);
		int y0 = (int)floor(discs[k][1] - r), y1 = (int)ceil(discs[k][1] + r);
		for (int y = y0 < 0 ? 0 : y0; y <= y1 && y < (int)h; y++)
			for (int x = x0 < 0 ? 0 : x0; x <= x1 && x < (int)w; x++)
				if (hypot(x - discs[k][0], y - discs[k][1]) <= r)
					d[(size_t)y * w + (size_t)x] = 0;
	}
}
