/* SPDX-License-Identifier: MIT */
/* The planar side's float samplers (skel_sample4, skel_sample_grad_inner) against the double
 * ones they replace in the per-pixel loops (skel_sample, skel_sample_grad): the same values,
 * the same inside/outside decisions, on a random image at points all over and around it. */
#include "skeleton_solve/skel_private.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "tests/check.h"

static double urand(double lo, double hi)
{
	return lo + (hi - lo) * ((double)rand() / RAND_MAX);
}

int main(void)
{
	struct trk_image im;
	unsigned w = 37, h = 29;
	int n_inner = 0, n_in = 0, n_out = 0;

	srand(7);
	CHECK(trk_image_create(&im, w, h) == 0);
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++)
			im.data[y * im.stride + x] = (float)urand(0, 255);
	for (int it = 0; it < 4000; it++) {
		skel_v4f X, Y;
		double xs[4], ys[4];
		for (int k = 0; k < 4; k++) {
			/* a margin of 2 px around the image: outside points too */
			xs[k] = urand(-2, w + 1);
			ys[k] = urand(-2, h + 1);
			X[k] = (float)xs[k];
			Y[k] = (float)ys[k];
		}
		skel_v4i in;
		skel_v4f v = skel_sample4(&im, X, Y, &in);
		for (int k = 0; k < 4; k++) {
			double ref;
			int ok = skel_sample(&im, X[k], Y[k], &ref);
			CHECK(!!in[k] == ok);
			if (ok) {
				/* float bilinear of values <= 255: a few float roundings, under 1e-3 */
				CHECK_NEAR(v[k], ref, 1e-3);
				n_in++;
			} else {
				CHECK(v[k] == 0);
				n_out++;
			}
			double rv, rgx, rgy;
			float fv, fgx, fgy;
			int inner = skel_sample_grad_inner(&im, xs[k], ys[k], &fv, &fgx, &fgy);
			/* the inner path covers every point at least one pixel from the border */
			if (xs[k] >= 1 && ys[k] >= 1 && xs[k] < w - 3.0 && ys[k] < h - 3.0)
				CHECK(inner);
			if (!inner)
				continue;
			n_inner++;
			CHECK(skel_sample_grad(&im, xs[k], ys[k], &rv, &rgx, &rgy));
			/* as above; the differences of two such samples, halved */
			CHECK_NEAR(fv, rv, 1e-3);
			CHECK_NEAR(fgx, rgx, 1e-3);
			CHECK_NEAR(fgy, rgy, 1e-3);
		}
	}
	fprintf(stderr, "%d inside, %d outside, %d on the inner gradient path\n", n_in, n_out, n_inner);
	CHECK(n_in > 1000 && n_out > 500 && n_inner > 1000);
	trk_image_destroy(&im);
	return 0;
}
