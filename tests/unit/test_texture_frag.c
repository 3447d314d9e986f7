/* SPDX-License-Identifier: MIT */
/* texture fragments: breaks at the sign changes of the derivative; linear resampling. */
#include "texture/texture.h"

#include <math.h>

#include "tests/check.h"

int main(void)
{
	size_t b[200];
	double x[200], y[50];

	/* A sine of period 40 turns every 20 samples, at its peaks and troughs. */
	for (int i = 0; i < 200; i++)
		x[i] = sin(2 * M_PI * (i + 0.3) / 40.0);
	size_t m = tex_fragment_breaks(x, 200, b);
	CHECK(b[0] == 0 && b[m] == 199);
	CHECK(m == 11);   /* 10 turning points inside 200 samples */
	for (size_t j = 1; j < m; j++) {
		size_t t = b[j];

		/* The break is the extreme sample itself. */
		CHECK((x[t] >= x[t - 1] && x[t] >= x[t + 1]) || (x[t] <= x[t - 1] && x[t] <= x[t + 1]));
		if (j > 1)
			CHECK(b[j] - b[j - 1] == 20);
	}

	/* Held values (flat steps) do not break a rising curve; a hold then a fall does. */
	double h[] = { 0, 1, 1, 1, 2, 3, 3, 2, 1, 1, 0 };
	m = tex_fragment_breaks(h, 11, b);
	CHECK(m == 2 && b[1] == 6);   /* the last sample of the plateau, where it falls */
	/* A monotonic curve is one fragment; too short a curve none. */
	double mono[] = { 0, 1, 2, 3 };
	CHECK(tex_fragment_breaks(mono, 4, b) == 1 && b[1] == 3);
	CHECK(tex_fragment_breaks(mono, 1, b) == 0);

	/* Resampling a line stays the same line, end points included. */
	for (int i = 0; i < 200; i++)
		x[i] = 3.0 * i - 7.0;
	tex_resample(x, 37, y, 50);
	CHECK(y[0] == x[0] && y[49] == x[36]);
	for (int i = 0; i < 50; i++)
		CHECK_NEAR(y[i], -7.0 + 3.0 * 36.0 * i / 49.0, 1e-12);   /* rounding of t */
	tex_resample(x, 50, y, 10);     /* compressing */
	for (int i = 0; i < 10; i++)
		CHECK_NEAR(y[i], -7.0 + 3.0 * 49.0 * i / 9.0, 1e-12);
	tex_resample(x, 5, y, 5);       /* same length is the identity */
	for (int i = 0; i < 5; i++)
		CHECK(y[i] == x[i]);
	/* Between samples the interpolation is linear: 0, 10 onto 3 samples gives 5. */
	double two[] = { 0, 10 };
	tex_resample(two, 2, y, 3);
	CHECK(y[1] == 5.0);
	return 0;
}
