/* SPDX-License-Identifier: MIT */
/* texture joining: continuous curves whose ends match, untouched consecutive joins. */
#include "texture/texture.h"

#include <math.h>
#include <string.h>

#include "tests/check.h"

#define N 10

int main(void)
{
	/* Three fragments of 21, 31 and 21 samples sharing their end samples: 0..20..50..70. */
	size_t b[] = { 0, 20, 50, 70 };
	double frags[21 + 31 + 21], out[71], skew[71];
	bool none[2] = { false, false }, all[2] = { true, true };
	double *f0 = frags, *f1 = frags + 21, *f2 = frags + 52;

	/* Pieces of sines with jumps of 8 and -5 at the joins. */
	for (int i = 0; i < 21; i++)
		f0[i] = 3 * sin(0.2 * i);
	for (int i = 0; i < 31; i++)
		f1[i] = 8 + 3 * sin(0.2 * (i + 20));
	for (int i = 0; i < 21; i++)
		f2[i] = 3 + 3 * sin(0.2 * (i + 50));

	/* Skew only (no blend): the ends stay, the joins meet at the means. */
	tex_join(frags, b, 3, none, 0, skew);
	CHECK(skew[0] == f0[0] && skew[70] == f2[20]);
	CHECK_NEAR(skew[20], 0.5 * (f0[20] + f1[0]), 1e-12);   /* rounding of the line */
	CHECK_NEAR(skew[50], 0.5 * (f1[30] + f2[0]), 1e-12);
	/* Inside a fragment the change is a straight line: second differences unchanged. */
	for (int i = 1; i < 20; i++)
		CHECK_NEAR(skew[i + 1] - 2 * skew[i] + skew[i - 1],
			   f0[i + 1] - 2 * f0[i] + f0[i - 1], 1e-12);

	/* With the blend: continuous (steps no larger than the sines' own, 3 * 0.2 = 0.6,
	 * plus the slope the skew adds, 4 / 20 + 6.5 / 30 < 0.45), ends unchanged, and
	 * nothing moves N or more samples from a join. */
	tex_join(frags, b, 3, none, N, out);
	CHECK(out[0] == f0[0] && out[70] == f2[20]);
	for (int i = 0; i < 70; i++)
		CHECK(fabs(out[i + 1] - out[i]) < 1.05);
	for (int i = 0; i <= 70; i++)
		if (abs(i - 20) >= N && abs(i - 50) >= N)
			CHECK(out[i] == skew[i]);
	/* A corner at a join (a rise of slope 0.5 then a fall) is rounded: the second
	 * difference there, -1 for the corner, is far smaller after the blend (a parabola
	 * fitted to |t| / 2 over 2..10 samples has a curvature of about 0.05). */
	for (int i = 0; i < 21; i++)
		f0[i] = 0.5 * i;
	for (int i = 0; i < 31; i++)
		f1[i] = 10 - 0.5 * i;
	tex_join(frags, b, 3, none, 0, skew);
	CHECK(skew[21] - 2 * skew[20] + skew[19] < -0.8);   /* the skew tilts f1 a little */
	tex_join(frags, b, 3, none, N, out);
	for (int i = 11; i < 30; i++)
		CHECK(fabs(out[i + 1] - 2 * out[i] + out[i - 1]) < 0.25);

	/* Consecutive fragments already meet: joining changes nothing at all. */
	double line[71], seg[73];
	for (int i = 0; i <= 70; i++)
		line[i] = sin(0.1 * i) * 10;
	memcpy(seg, line, 21 * sizeof(double));
	memcpy(seg + 21, line + 20, 31 * sizeof(double));
	memcpy(seg + 52, line + 50, 21 * sizeof(double));
	tex_join(seg, b, 3, all, N, out);
	for (int i = 0; i <= 70; i++)
		CHECK(out[i] == line[i]);
	/* Even marked as not consecutive, a curve that is a quadratic comes back unchanged
	 * (the fit is exact and the blend mixes a curve with itself). */
	for (int i = 0; i <= 70; i++)
		line[i] = 0.01 * i * i - 0.3 * i + 2;
	memcpy(seg, line, 21 * sizeof(double));
	memcpy(seg + 21, line + 20, 31 * sizeof(double));
	memcpy(seg + 52, line + 50, 21 * sizeof(double));
	tex_join(seg, b, 3, none, N, out);
	for (int i = 0; i <= 70; i++)
		CHECK_NEAR(out[i], line[i], 1e-9);   /* a 3x3 solve on sums up to 1e5 */
	/* One fragment is returned as it is. */
	size_t b1[] = { 0, 20 };
	tex_join(f0, b1, 1, none, N, out);
	for (int i = 0; i <= 20; i++)
		CHECK(out[i] == f0[i]);
	return 0;
}
