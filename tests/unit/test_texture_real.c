/* SPDX-License-Identifier: MIT */
/* texture on real takes: a sketch made by low-pass filtering one take's legs (its upper
 * body held still), enhanced with another take, regains detail of about the take's own
 * amount, keeps its low bands, and synthesizes arms that move with the hidden truth. */
#include "texture/texture.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "tests/lib/texlib.h"

struct pairing {
	const char *data, *truth;
	const char *match, *texture, *synth;
	double min_corr;       /* synthesized channels' mean correlation with the truth */
};

static double *column(const struct mo_motion *m, int ch)
{
	double *x = malloc(m->n_frames * sizeof(*x));

	for (size_t f = 0; f < m->n_frames; f++)
		x[f] = mo_frame(m, f)[ch];
	return x;
}


static double corr(const double *a, const double *b, size_t n)
{
	double ma = 0, mb = 0, ab = 0, aa = 0, bb = 0;

	for (size_t i = 0; i < n; i++)
		ma += a[i], mb += b[i];
	ma /= n, mb /= n;
	for (size_t i = 0; i < n; i++)
		ab += (a[i] - ma) * (b[i] - mb), aa += (a[i] - ma) * (a[i] - ma),
		bb += (b[i] - mb) * (b[i] - mb);
	return aa > 0 && bb > 0 ? ab / sqrt(aa * bb) : 0;
}

static void run(const struct pairing *p)
{
	struct mo_motion *data, *truth, *sketch;
	struct test_tex_case cs;
	struct tex_options o;
	struct tex_result *res, *again;

	CHECK(mo_bvh_read(test_data_path(p->data), NULL, &data) == 0);
	CHECK(mo_bvh_read(test_data_path(p->truth), NULL, &truth) == 0);
	/* The sketch: the truth made continuous, its textured channels low-passed to bands
	 * 4.., its synthesized channels held at their first value. */
	size_t first = tex_has_reference_frame(truth), n = truth->n_frames - first;
	sketch = mo_motion_clone(truth);
	test_tex_case_init(&cs, sketch, data, p->match, p->synth, p->texture);
	const int *tex = cs.tex, *synth = cs.synth, n_tex = cs.n_tex, n_synth = cs.n_synth;
	tex_make_continuous(sketch, first);
	double *scratch = malloc(2 * n * sizeof(double)), *low = malloc(n * sizeof(double));
	int nb = tex_band_count(n, 8);
	for (int i = 0; i < n_tex; i++) {
		double *x = column(sketch, tex[i]);

		tex_band_range(x + first, n, nb, 4, nb, low, scratch);
		for (size_t f = 0; f < n; f++)
			mo_frame(sketch, first + f)[tex[i]] = low[f];
		free(x);
	}
	for (int i = 0; i < n_synth; i++)
		for (size_t f = first; f < sketch->n_frames; f++)
			mo_frame(sketch, f)[synth[i]] = mo_frame(sketch, first)[synth[i]];

	tex_options_default(&o);
	o.paths = 2;
	CHECK(tex_run(&cs.pb, &o, &res) == 0);
	const struct mo_motion *out = tex_result_motion(res, 0);

	/* Work on continuous curves of result and truth (the result is written wrapped). */
	struct mo_motion *rc = mo_motion_clone(out), *tc = mo_motion_clone(truth);
	tex_make_continuous(rc, first);
	tex_make_continuous(tc, first);
	double add_res = 0, add_truth = 0, moved = 0, swing = 0, leak = 0;
	for (int i = 0; i < n_tex; i++) {
		int c = tex[i];
		double *r = column(rc, c), *s = column(sketch, c), *t = column(tc, c);
		double *d = malloc(n * sizeof(double)), *band = malloc(n * sizeof(double));

		for (size_t f = 0; f < n; f++) {
			/* Align the result's turn count with the sketch's (360 k apart at most). */
			double k = round((r[first] - s[first]) / 360.0) * 360.0;

			d[f] = r[first + f] - k - s[first + f];
			add_res += d[f] * d[f];
			add_truth += pow(t[first + f] - s[first + f], 2);
		}
		tex_band_range(d, n, nb, 4, nb, band, scratch);
		/* What re-analysis alone moves: bands 4.. of (bands 4.. of s) - s. */
		tex_band_range(s + first, n, nb, 4, nb, low, scratch);
		for (size_t f = 0; f < n; f++)
			d[f] = low[f] - s[first + f];
		tex_band_range(d, n, nb, 4, nb, low, scratch);
		for (size_t f = 0; f < n; f++)
			leak += low[f] * low[f];
		double mean = 0;
		for (size_t f = 0; f < n; f++)
			mean += s[first + f] / n;
		for (size_t f = 0; f < n; f++)
			moved += band[f] * band[f], swing += pow(s[first + f] - mean, 2);
		free(r), free(s), free(t), free(d), free(band);
	}
	double corr_sum = 0;
	int n_corr = 0;
	for (int i = 0; i < n_synth; i++) {
		double *r = column(rc, synth[i]), *t = column(tc, synth[i]), sd = 0, mt = 0;

		for (size_t f = first; f < truth->n_frames; f++)
			mt += t[f] / n;
		for (size_t f = first; f < truth->n_frames; f++)
			sd += pow(t[f] - mt, 2) / n;
		if (sqrt(sd) > 2.0) {    /* channels that move in the truth */
			corr_sum += corr(r + first, t + first, n);
			n_corr++;
		}
		free(r), free(t);
	}
	fprintf(stderr, "%s -> %s: detail added rms %.2f (truth's %.2f); low bands moved rms %.2f "
		"(re-analysis alone %.2f) beside the sketch's std %.2f; synthesized: mean correlation %.2f over %d channels\n",
		p->data, p->truth, sqrt(add_res / (n * n_tex)), sqrt(add_truth / (n * n_tex)),
		sqrt(moved / (n * n_tex)), sqrt(leak / (n * n_tex)),
		sqrt(swing / (n * n_tex)), corr_sum / n_corr, n_corr);
	/* Detail comes back, though not all of the truth's: band 1 is left out by design
	 * (5.3.1) and linear resampling of fragments softens the rest. Measured: 0.64 of
	 * the truth's rms on the Bandai walk, 0.41 on CMU at 120 fps (where bands 1-3 are
	 * periods under 0.13 s, much of it noise). */
	CHECK(add_res > 0.25 * 0.25 * add_truth && add_res < 4.0 * add_truth);
	/* The low bands (4..) stay. Analysed again they move a little even so: Laplacian
	 * bands are not projections, so the sketch's own bands 1-3, which texturing drops,
	 * leak into bands 4.. (the "re-analysis alone" figure, 1.60 of the 1.94 degrees rms
	 * on the Bandai knees). Beyond that leak, the data may move them by at most a tenth
	 * of the sketch's own swing. */
	CHECK(sqrt(moved) < sqrt(leak) + 0.1 * sqrt(swing));
	/* Synthesized arms move with the hidden truth's (a held pose scores 0). */
	CHECK(n_corr > 0 && corr_sum / n_corr > p->min_corr);

	CHECK(tex_run(&cs.pb, &o, &again) == 0);
	for (int i = 0; i < 2; i++)
		CHECK(!memcmp(tex_result_motion(res, i)->values, tex_result_motion(again, i)->values,
			      sketch->n_frames * sketch->n_channels * sizeof(double)));
	tex_result_destroy(again);
	tex_result_destroy(res);
	mo_motion_destroy(rc), mo_motion_destroy(tc);
	mo_motion_destroy(data), mo_motion_destroy(truth), mo_motion_destroy(sketch);
	test_tex_case_free(&cs);
	free(scratch), free(low);
}

int main(void)
{
	static const struct pairing pairs[] = {
		{ "bvh/bandai1_walk_normal_001.bvh", "bvh/bandai1_walk_happy_001.bvh",
		  "UpperLeg_L.Yrotation,LowerLeg_L.Yrotation",
		  "UpperLeg_?.Yrotation,LowerLeg_?.Yrotation", "UpperArm_?.?rotation,LowerArm_?.Yrotation",
		  0.5 },   /* measured 0.71 */
		{ "bvh/cmu_08_01_walk.bvh", "bvh/cmu_07_01_walk.bvh",
		  "LeftUpLeg.Xrotation,LeftLeg.Xrotation",
		  "LeftUpLeg.Xrotation,LeftLeg.Xrotation,RightUpLeg.Xrotation,RightLeg.Xrotation",
		  "LeftArm.?rotation,RightArm.?rotation,LeftForeArm.?rotation,RightForeArm.?rotation",
		  0.6 },   /* measured 0.89 */
	};

	for (size_t i = 0; i < sizeof(pairs) / sizeof(pairs[0]); i++)
		run(&pairs[i]);
	return 0;
}
