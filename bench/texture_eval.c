/* SPDX-License-Identifier: MIT */
/* texture_eval: how good the fragment method is against a hidden truth, beside simple
 * baselines, on walks and dances of the shared data.
 *
 * For each case one clip is the data and another clip of the same performer and style
 * (or the other half of one long take) is the hidden truth, both at ~30 fps (120 fps
 * CMU takes are decimated by 4). The sketch is made from the truth as an animator would:
 * root and leg channels keyed every 10 frames and spline-interpolated (Catmull-Rom),
 * every other channel held at its first value. The upper body is synthesized and the
 * legs textured. Reported per method, on the synthesized channels that move in the
 * truth: coordination (correlation with the truth band by band: a held pose has none),
 * realism (energy in bands 2-4 over the truth's: 1.0 is ideal), glitches (the largest
 * second difference over the data's largest, per channel: median and worst), RMS
 * error, and for the fragment method the fraction of frames in consecutive runs and
 * how far the textured legs' bands 4.. moved from the sketch's.
 * Synthesized joints are compared as rotation vectors about the truth's mean rotation
 * (components in degrees), since Euler curves can wind through turns near gimbal lock.
 * Baselines: the data's mean pose; per-frame nearest neighbour on the matching angles;
 * chapter 4's PCA method (texture/pca.h, per band); and a linear regression of each
 * synthesized channel on the matching angles.
 * Usage: texture_eval [DATA_DIR] */
#include "texture/pca.h"
#include "texture/texture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bench/lib/eval.h"

static void run_case(const char *dir, const struct eval_case *c)
{
	struct ev_setup es;

	ev_setup_make(dir, c, &es);
	struct mo_motion *data = es.data, *truth = es.truth, *sketch = es.sketch;
	int n_match = es.n_match, n_legs = es.n_legs, n_up = es.n_up;
	int *match = es.match, *legs = es.legs, *up = es.up;
	size_t n = truth->n_frames;

	enum tex_role *role = ev_roles(&es);
	bool *needed = calloc(truth->n_channels, sizeof(bool));
	int *map = malloc(truth->n_channels * sizeof(int));
	char err[256];
	for (int ch = 0; ch < truth->n_channels; ch++)
		needed[ch] = role[ch] != TEX_UNTOUCHED;
	for (int i = 0; i < n_match; i++)
		needed[match[i]] = true;
	if (tex_map_channels(sketch, data, NULL, needed, map, err, sizeof(err))) {
		fprintf(stderr, "%s\n", err);
		exit(1);
	}
	const struct mo_motion *takes[] = { data };
	const int *maps[] = { map };
	struct tex_problem pb = { .sketch = sketch, .n_data = 1, .data = takes, .map = maps,
				  .match = match, .n_match = n_match, .role = role };
	struct tex_options o;
	struct tex_result *res;
	struct tex_path_info info;
	tex_options_default(&o);
	o.match_band = c->match_band;
	if (tex_run(&pb, &o, &res))
		exit(1);
	struct mo_motion *frag = mo_motion_clone(tex_result_motion(res, 0));
	tex_make_continuous(frag, 0);
	tex_result_info(res, 0, &info);

	int nb = tex_band_count(n, NB);
	ev_print_case(c, &es, nb);

	struct scores s;
	ev_score(frag, truth, data, up, n_up, &s);
	ev_print_scores("fragments (ch. 5)", &s, nb);
	/* The match band one lower in frequency, and chosen from the sketch
	 * (TEX_MATCH_BAND_AUTO, the band where its first matching angle moves most; the
	 * band it took is logged). The two walks here are slow (gait cycles of 50 and ~90
	 * frames at 30 fps): band 4 holds their harmonics, band 5 is nearer their steps. */
	for (int alt = 0; alt < 2; alt++) {
		struct tex_result *ra;
		struct tex_options oa = o;
		char label[40];

		oa.match_band = alt ? TEX_MATCH_BAND_AUTO : c->match_band + 1;
		if (oa.match_band >= tex_band_count(n, NB))
			continue;
		if (tex_run(&pb, &oa, &ra))
			exit(1);
		struct mo_motion *am = mo_motion_clone(tex_result_motion(ra, 0));
		tex_make_continuous(am, 0);
		ev_score(am, truth, data, up, n_up, &s);
		if (alt)
			snprintf(label, sizeof(label), "fragments, band auto");
		else
			snprintf(label, sizeof(label), "fragments, band %d", oa.match_band);
		ev_print_scores(label, &s, nb);
		mo_motion_destroy(am);
		tex_result_destroy(ra);
	}
	{   /* the same with every channel analysed as a continuous Euler curve */
		struct tex_result *re;
		struct tex_options oe = o;

		oe.rotations = TEX_ROT_EULER;
		if (tex_run(&pb, &oe, &re))
			exit(1);
		ev_score(tex_result_motion(re, 0), truth, data, up, n_up, &s);
		ev_print_scores("fragments, Euler", &s, nb);
		tex_result_destroy(re);
	}

	/* Baselines, written into copies of the sketch. */
	struct mo_motion *base = mo_motion_clone(sketch);
	for (int i = 0; i < n_up; i++) {
		double *d = ev_col(data, up[i]), mean = 0;

		for (size_t f = 0; f < data->n_frames; f++)
			mean += d[f] / data->n_frames;
		for (size_t f = 0; f < n; f++)
			mo_frame(base, f)[up[i]] = mean;
		free(d);
	}
	ev_score(base, truth, data, up, n_up, &s);
	ev_print_scores("mean pose", &s, nb);

	for (size_t f = 0; f < n; f++) {
		size_t best = 0;
		double bd = INFINITY;

		for (size_t g = 0; g < data->n_frames; g++) {
			double dist = 0;

			for (int i = 0; i < n_match; i++)
				dist += pow(mo_frame(sketch, f)[match[i]] - mo_frame(data, g)[match[i]], 2);
			if (dist < bd)
				bd = dist, best = g;
		}
		for (int i = 0; i < n_up; i++)
			mo_frame(base, f)[up[i]] = mo_frame(data, best)[up[i]];
	}
	ev_score(base, truth, data, up, n_up, &s);
	ev_print_scores("nearest frame", &s, nb);

	ev_print_regression(&es, base, nb);
	{
		struct mo_motion *pca;

		if (tex_pca_run(&pb, &o, NULL, &pca) == 0) {
			tex_make_continuous(pca, 0);
			ev_score(pca, truth, data, up, n_up, &s);
			ev_print_scores("PCA (ch. 4)", &s, nb);
			mo_motion_destroy(pca);
		} else {
			printf("  %-22s failed\n", "PCA (ch. 4)");
		}
	}
	ev_print_truth(&es, nb);

	/* Textured legs: how far bands 4.. moved from the sketch's, beside what analysing
	 * the sketch again moves by itself (Laplacian bands are not projections). */
	double moved = 0, leak = 0, swing = 0;
	double *scratch = malloc(2 * n * sizeof(double)), *b4 = malloc(n * sizeof(double));
	double *dd = malloc(n * sizeof(double));
	for (int i = 0; i < n_legs; i++) {
		double *r = ev_col(frag, legs[i]), *sk = ev_col(sketch, legs[i]), mean = 0, k = 0;

		for (size_t f = 0; f < n; f++)
			k += (r[f] - sk[f]) / n, mean += sk[f] / n;
		k = 360.0 * round(k / 360.0);
		for (size_t f = 0; f < n; f++)
			dd[f] = r[f] - k - sk[f], swing += pow(sk[f] - mean, 2);
		tex_band_range(dd, n, nb, 4, nb, b4, scratch);
		moved += ev_energy(b4, n) * n;
		tex_band_range(sk, n, nb, 4, nb, b4, scratch);
		for (size_t f = 0; f < n; f++)
			dd[f] = b4[f] - sk[f];
		tex_band_range(dd, n, nb, 4, nb, b4, scratch);
		leak += ev_energy(b4, n) * n;
		free(r), free(sk);
	}
	printf("  fragments: %.0f%% of frames in consecutive runs (%d of %d joins); textured legs' "
	       "bands 4.. moved %.2f deg rms (re-analysis alone %.2f) beside a sketch std of %.2f\n",
	       100 * info.consecutive_frac, info.consecutive_joins, info.n_frags - 1,
	       sqrt(moved / (n * n_legs)), sqrt(leak / (n * n_legs)), sqrt(swing / (n * n_legs)));
	free(scratch), free(b4), free(dd);
	{   /* Feet planting (5.4.1): how far the feet slide over the sketch's contacts. */
		struct tex_result *rp;
		struct tex_options op = o;
		struct tex_path_info pi;
		struct mo_motion *planted;
		double len = mo_skeleton_size(sketch);

		op.plant_feet = "auto";
		if (tex_run(&pb, &op, &rp)) {
			printf("  feet planting: failed\n");
		} else {
			tex_result_info(rp, 0, &pi);
			printf("  feet planting: %d feet, %zu contact frames in the sketch; foot drift "
			       "during contacts %.2f -> %.2f %% of the skeleton size (sketch %.2f)\n",
			       pi.planted_feet, pi.plant.contact_frames, 100 * pi.plant.drift_before / len,
			       100 * pi.plant.drift_after / len, 100 * pi.plant.drift_sketch / len);
			planted = mo_motion_clone(tex_result_motion(rp, 0));
			tex_make_continuous(planted, 0);
			ev_score(planted, truth, data, legs, n_legs, &s);
			ev_print_scores("  legs, planted", &s, nb);
			ev_score(frag, truth, data, legs, n_legs, &s);
			ev_print_scores("  legs, not planted", &s, nb);
			mo_motion_destroy(planted);
			tex_result_destroy(rp);
		}
	}

	tex_result_destroy(res);
	mo_motion_destroy(frag), mo_motion_destroy(base);
	ev_setup_free(&es);
	free(role), free(needed), free(map);
}

int main(int argc, char **argv)
{
	const char *dir = argc > 1 ? argv[1] : getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "../shared/data";
	printf("texture_eval: fragment method vs baselines against a hidden truth "
	       "(coord = correlation with the truth, overall and per band b2..b6)\n");
	for (size_t i = 0; i < ev_n_cases; i++)
		run_case(dir, &ev_cases[i]);
	return 0;
}
