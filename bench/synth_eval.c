/* SPDX-License-Identifier: MIT */
/* synth_eval: how good kernel synthesis (ch. 3) and PCA synthesis (ch. 4) are.
 *
 * Kernels, on every walk of the shared data, 10 s synthesized continuing the data's
 * stride (seed 1): footstep error during contacts (cm); the hip-knee joint
 * distribution (figure 3.4) against the data's as a Jensen-Shannon divergence of 16x16
 * histograms over the data's range (bits, 0 = same, 1 = disjoint), beside the same
 * divergence between the data's own two halves and for sampling without optimization;
 * cycle-to-cycle variation (RMS deviation of the left hip and knee rotations, cycles
 * cut at left heel strikes and resampled to 32 points, from their mean cycle) for the
 * result and the data, and how far the result's mean cycle is from the data's;
 * glitches (per moving rotation channel, the largest second difference over the
 * data's: median and worst); seconds of computing per second of motion with and
 * without the k-d tree, and kernels evaluated.
 * PCA, on the pairs and with the measures of bench/texture_eval.c (the sketch made from
 * a hidden truth by keying root and legs every 10 frames, upper body synthesized, legs
 * textured): coordination with the truth (overall and per band), realism (band 2-4
 * energy over the truth's), glitches, RMS error; beside the linear regression baseline
 * texture_eval uses as a stand-in for PCA. The helpers below are texture_eval's.
 * Usage: synth_eval [DATA_DIR] [--quick] */
#include "texture/pca.h"
#include "texture/synth.h"
#include "texture/texture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <stdint.h>
#include <time.h>

#include "bench/lib/eval.h"


/* --- kernel synthesis --------------------------------------------------------------- */

/* The left hip's and knee's rotation channels, and of them the one moving most each. */
static int leg_channels(const struct mo_motion *d, const struct syn_leg *leg, int *ch,
			int *hip_main, int *knee_main)
{
	int n = 0;
	double best[2] = { -1, -1 };
	for (int s = 0; s < 2; s++) {
		const struct mo_joint *jt = &d->joints[s ? leg->knee : leg->hip];
		for (int i = 0; i < jt->n_channels; i++) {
			if (jt->channels[i] < MO_XROT)
				continue;
			int c = jt->first_channel + i;
			double *x = ev_col(d, c), m = 0, v = 0;
			for (size_t f = 0; f < d->n_frames; f++)
				m += x[f] / (double)d->n_frames;
			for (size_t f = 0; f < d->n_frames; f++)
				v += (x[f] - m) * (x[f] - m);
			free(x);
			if (v > best[s]) {
				best[s] = v;
				*(s ? knee_main : hip_main) = c;
			}
			ch[n++] = c;
		}
	}
	return n;
}

/* Jensen-Shannon divergence (bits) of the (hip, knee) histograms of frames [a0, a1) of
 * a and [b0, b1) of b, over the bounds of ref. */
static double js_divergence(const struct mo_motion *a, size_t a0, size_t a1,
			    const struct mo_motion *b, size_t b0, size_t b1,
			    const struct mo_motion *ref, int hip, int knee)
{
	enum { K = 16 };
	double lo[2] = { INFINITY, INFINITY }, hi[2] = { -INFINITY, -INFINITY };
	int ch[2] = { hip, knee };
	for (size_t f = 0; f < ref->n_frames; f++)
		for (int k = 0; k < 2; k++) {
			lo[k] = fmin(lo[k], mo_frame(ref, f)[ch[k]]);
			hi[k] = fmax(hi[k], mo_frame(ref, f)[ch[k]]);
		}
	for (int k = 0; k < 2; k++) {
		double m = 0.1 * (hi[k] - lo[k]) + 1e-9;
		lo[k] -= m;
		hi[k] += m;
	}
	double p[K][K] = { { 0 } }, q[K][K] = { { 0 } };
	for (int w = 0; w < 2; w++) {
		const struct mo_motion *m = w ? b : a;
		size_t f0 = w ? b0 : a0, f1 = w ? b1 : a1;
		for (size_t f = f0; f < f1; f++) {
			int i[2];
			for (int k = 0; k < 2; k++) {
				double u = (mo_frame(m, f)[ch[k]] - lo[k]) / (hi[k] - lo[k]);
				i[k] = (int)fmin(K - 1, fmax(0, floor(u * K)));
			}
			(w ? q : p)[i[0]][i[1]] += 1.0 / (double)(f1 - f0);
		}
	}
	double js = 0;
	for (int i = 0; i < K; i++)
		for (int j = 0; j < K; j++) {
			double mm = (p[i][j] + q[i][j]) / 2;
			if (p[i][j] > 0)
				js += 0.5 * p[i][j] * log2(p[i][j] / mm);
			if (q[i][j] > 0)
				js += 0.5 * q[i][j] * log2(q[i][j] / mm);
		}
	return js;
}

/* Cycle-to-cycle variation of channels ch over cycles starting at starts[]; also
 * returns the mean cycle (ncy x 32 per channel) in mean_out if not NULL. */
static double cycle_variation(const struct mo_motion *m, const int *ch, int nch,
			      const size_t *starts, int ns, double *mean_out, int *ncycles)
{
	enum { S = 32 };
	int nc = 0;
	double *cyc = calloc((size_t)(ns > 1 ? ns - 1 : 1) * (size_t)nch * S, sizeof(double));
	for (int k = 0; k + 1 < ns; k++) {
		size_t a = starts[k], b = starts[k + 1];
		if (b > m->n_frames || b <= a + 4)
			continue;
		for (int c = 0; c < nch; c++)
			for (int s = 0; s < S; s++) {
				double t = a + (double)(b - a) * s / S;
				size_t i = (size_t)t;
				double u = t - (double)i;
				double v0 = mo_frame(m, i)[ch[c]], v1 = mo_frame(m, i + 1 < m->n_frames ? i + 1 : i)[ch[c]];
				cyc[((size_t)nc * (size_t)nch + (size_t)c) * S + (size_t)s] = (1 - u) * v0 + u * v1;
			}
		nc++;
	}
	double var = 0, *mean = calloc((size_t)nch * S, sizeof(double));
	for (int k = 0; k < nc; k++)
		for (int i = 0; i < nch * S; i++)
			mean[i] += cyc[(size_t)k * (size_t)nch * S + (size_t)i] / nc;
	for (int k = 0; k < nc; k++)
		for (int i = 0; i < nch * S; i++)
			var += pow(cyc[(size_t)k * (size_t)nch * S + (size_t)i] - mean[i], 2);
	if (mean_out)
		memcpy(mean_out, mean, sizeof(double) * (size_t)nch * S);
	*ncycles = nc;
	free(cyc);
	free(mean);
	return nc > 1 ? sqrt(var / (nc * nch * S)) : NAN;
}

static void glitches(const struct mo_motion *res, const struct mo_motion *data, double *med,
		     double *worst)
{
	double *r = malloc(sizeof(double) * (size_t)data->n_channels);
	int n = 0;
	for (int j = 0; j < data->n_joints; j++) {
		const struct mo_joint *jt = &data->joints[j];
		for (int i = 0; i < jt->n_channels; i++) {
			int c = jt->first_channel + i;
			if (jt->channels[i] < MO_XROT)
				continue;
			double *x = ev_col(data, c), *y = ev_col(res, c), m = 0, v = 0;
			for (size_t f = 0; f < data->n_frames; f++)
				m += x[f] / (double)data->n_frames;
			for (size_t f = 0; f < data->n_frames; f++)
				v += (x[f] - m) * (x[f] - m) / (double)data->n_frames;
			if (sqrt(v) >= 1.0)
				r[n++] = ev_max_d2(y, res->n_frames) / fmax(ev_max_d2(x, data->n_frames), 1e-9);
			free(x);
			free(y);
		}
	}
	qsort(r, (size_t)n, sizeof(double), ev_cmp_double);
	*med = n ? r[n / 2] : NAN;
	*worst = n ? r[n - 1] : NAN;
	free(r);
}

static void kernel_case(const char *dir, const char *file, double cm_per_unit, bool timing,
			double seconds)
{
	struct mo_motion *dfile = ev_load(dir, file);
	struct syn_options o;
	syn_options_default(&o);
	struct syn_model *m;
	if (syn_model_create(dfile, &o, &m)) {
		printf("  %-34s cannot be analysed\n", file);
		mo_motion_destroy(dfile);
		return;
	}
	const struct mo_motion *data = syn_model_data(m);
	const struct syn_leg *leg = syn_model_legs(m);
	double ft = data->frame_time;
	size_t n = (size_t)(seconds / ft);
	struct syn_step *st = malloc(sizeof(*st) * 4096), ds[512];
	int ns = syn_continue_steps(m, n, st, 4096), nds = syn_model_steps(m, ds, 512);
	if (ns < 0) {
		printf("  %-34s no stride to continue\n", file);
		syn_model_destroy(m);
		mo_motion_destroy(dfile);
		free(st);
		return;
	}
	struct mo_motion *res, *samp;
	struct syn_report rep, rs;
	syn_synthesize(m, st, ns, n, 1, &res, &rep);
	tex_make_continuous(res, 0);

	int ch[6], hip = -1, knee = -1, nch = leg_channels(data, leg, ch, &hip, &knee);
	size_t half = data->n_frames / 2;
	double js = js_divergence(res, 0, n, data, 0, data->n_frames, data, hip, knee);
	double js_half = js_divergence(data, 0, half, data, half, data->n_frames, data, hip, knee);
	/* Sampling alone (no optimization) from a model built the same way. */
	struct syn_options os = o;
	os.optimize = false;
	struct syn_model *ms;
	syn_model_create(dfile, &os, &ms);
	syn_synthesize(ms, st, ns, n, 1, &samp, &rs);
	tex_make_continuous(samp, 0);
	double js_samp = js_divergence(samp, 0, n, data, 0, data->n_frames, data, hip, knee);

	size_t cs[4096], cd[512];
	int ncs = 0, ncd = 0, kr, kd;
	for (int i = 0; i < ns; i++)
		if (st[i].foot == 0)
			cs[ncs++] = st[i].start;
	for (int i = 0; i < nds && i < 512; i++)
		if (ds[i].foot == 0)
			cd[ncd++] = ds[i].start;
	double mr[6 * 32], md[6 * 32], dm = 0;
	double vr = cycle_variation(res, ch, nch, cs, ncs, mr, &kr);
	double vd = cycle_variation(data, ch, nch, cd, ncd, md, &kd);
	for (int i = 0; i < nch * 32; i++)
		dm += (mr[i] - md[i]) * (mr[i] - md[i]) / (nch * 32);
	double gmed, gmax, smed, smax;
	glitches(res, data, &gmed, &gmax);
	glitches(samp, data, &smed, &smax);

	printf("  %-34s %5.2f %4zu/%-4zu  %5.3f %5.3f %5.3f  %5.2f(%2d) %5.2f(%d) %5.2f  %4.2f %5.2f "
	       "(%4.2f %5.2f)  %6.3f\n",
	       file, rep.max_foot_error * cm_per_unit, rep.unmet_frames, rep.constrained_frames, js,
	       js_half, js_samp, vr, kr, vd, kd, sqrt(dm), gmed, gmax, smed, smax,
	       rep.seconds / seconds);
	if (timing) {
		struct syn_options on = o;
		on.use_index = false;
		struct syn_model *mn;
		struct mo_motion *rn;
		struct syn_report rp;
		syn_model_create(dfile, &on, &mn);
		syn_synthesize(mn, st, ns, n, 1, &rn, &rp);
		tex_make_continuous(rn, 0);
		double same = 0;
		for (size_t i = 0; i < n * (size_t)rn->n_channels; i++)
			same = fmax(same, fabs(rn->values[i] - res->values[i]));
		printf("    timing: k-d tree %.3f s per s, %.1fM kernels; every kernel %.3f s per s, "
		       "%.1fM kernels (%.1fx the evaluations, %.2fx the time); results differ by "
		       "at most %.2g deg\n", rep.seconds / seconds, rep.kernel_evaluations / 1e6,
		       rp.seconds / seconds, rp.kernel_evaluations / 1e6,
		       (double)rp.kernel_evaluations / (double)rep.kernel_evaluations,
		       rp.seconds / rep.seconds, same);
		mo_motion_destroy(rn);
		syn_model_destroy(mn);
	}
	mo_motion_destroy(res);
	mo_motion_destroy(samp);
	syn_model_destroy(m);
	syn_model_destroy(ms);
	mo_motion_destroy(dfile);
	free(st);
}

/* The index alone, on more kernels than one walk's phase has (~50-250): conditional
 * densities of dimension 0 on 5 conditioning dimensions, points on a noisy curve as
 * motion data lies, queries near the data. */
static void index_scaling(void)
{
	printf("\nk-d tree vs every kernel, conditional density queries in 6-D (5 conditioning):\n");
	for (int np = 250; np <= 16000; np *= 4) {
		const int d = 6, nq = 4000;
		double *p = malloc(sizeof(double) * (size_t)np * d), sg[6];
		uint64_t r = 1;
		for (int i = 0; i < np; i++)
			for (int j = 0; j < d; j++) {
				r = r * 6364136223846793005ull + 1442695040888963407ull;
				p[i * d + j] = sin(0.05 * i * (j + 1) + j) + 0.1 * ((double)(r >> 11) / 9007199254740992.0 - 0.5);
			}
		for (int j = 0; j < d; j++)
			sg[j] = 0.07;   /* ~1/10 of the spread, as the synthesis uses */
		double t[2];
		uint64_t ev[2];
		double sum[2] = { 0, 0 };
		for (int k = 0; k < 2; k++) {
			struct syn_kde *kd = syn_kde_create(p, (size_t)np, d, sg, k == 0);
			struct timespec a, b;
			clock_gettime(CLOCK_MONOTONIC, &a);
			for (int q = 0; q < nq; q++)
				sum[k] += syn_kde_cond_density(kd, p[(q * 7 % np) * d], p + (q * 7 % np) * d, 31);
			clock_gettime(CLOCK_MONOTONIC, &b);
			t[k] = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
			ev[k] = syn_kde_evaluations(kd);
			syn_kde_destroy(kd);
		}
		printf("  %6d kernels: tree %7.2f us/query (%6.1f kernels), all %7.2f us/query: "
		       "%.1fx faster; sums agree to %.1g\n", np, 1e6 * t[0] / nq,
		       (double)ev[0] / nq, 1e6 * t[1] / nq, t[1] / t[0], fabs(sum[0] - sum[1]) / sum[1]);
		free(p);
	}
}

/* --- PCA on texture_eval's pairs ---------------------------------------------------- */

static void pca_case(const char *dir, const struct eval_case *c)
{
	struct ev_setup es;

	ev_setup_make(dir, c, &es);
	struct mo_motion *data = es.data, *truth = es.truth, *sketch = es.sketch;
	int n_match = es.n_match, n_up = es.n_up;
	int *match = es.match, *up = es.up;
	size_t n = truth->n_frames;
	enum tex_role *role = ev_roles(&es);
	int *map = malloc(truth->n_channels * sizeof(int));
	for (int ch = 0; ch < truth->n_channels; ch++)
		map[ch] = ch;   /* data and truth are the same rig here */
	const struct mo_motion *takes[] = { data };
	const int *maps[] = { map };
	struct tex_problem pb = { .sketch = sketch, .n_data = 1, .data = takes, .map = maps,
				  .match = match, .n_match = n_match, .role = role };
	struct tex_options o;
	tex_options_default(&o);
	o.match_band = c->match_band;
	int nb = tex_band_count(n, NB);
	ev_print_case(c, &es, nb);
	struct scores s;
	struct tex_pca_options po;
	tex_pca_options_default(&po);
	const char *names[2] = { "PCA (ch. 4), solve", "PCA, projection 4.8" };
	for (int k = 0; k < 2; k++) {
		struct mo_motion *r;
		po.coef = k ? TEX_PCA_PROJECT : TEX_PCA_SOLVE;
		if (tex_pca_run(&pb, &o, &po, &r))
			exit(1);
		tex_make_continuous(r, 0);
		ev_score(r, truth, data, up, n_up, &s);
		ev_print_scores(names[k], &s, nb);
		mo_motion_destroy(r);
	}
	/* texture_eval's stand-in: least squares of each channel on the matching angles. */
	struct mo_motion *base = mo_motion_clone(sketch);
	ev_print_regression(&es, base, nb);
	ev_print_truth(&es, nb);
	mo_motion_destroy(base);
	ev_setup_free(&es);
	free(role), free(map);
}

int main(int argc, char **argv)
{
	const char *dir = getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "../shared/data";
	bool quick = false;
	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--quick"))
			quick = true;
		else
			dir = argv[i];
	}
	static const char *const walks[] = {
		"bandai1_walk_normal_001.bvh", "bandai1_walk_angry_001.bvh",
		"bandai1_walk_childish_001.bvh", "bandai1_walk_feminine_001.bvh",
		"bandai1_walk_happy_001.bvh", "bandai1_walk_masculinity_001.bvh",
		"bandai1_walk_old_001.bvh", "bandai1_walk_proud_001.bvh", "bandai1_walk_sad_001.bvh",
		"bandai1_walk_tired_001.bvh", "cmu_07_01_walk.bvh", "cmu_08_01_walk.bvh",
		"cmu-ccrig_007_01_walk.bvh",
	};
	double seconds = quick ? 4 : 10;
	printf("synth_eval: kernel synthesis, %.0f s per walk, seed 1 (defaults: 4 bands, N = 4, "
	       "8 future, sigma = std/10, 3 rounds)\n", seconds);
	printf("  %-34s %5s %9s  %5s %5s %5s  %8s %8s %5s  %4s %5s %12s  %6s\n", "walk",
	       "foot", "off/held", "JS", "JShalf", "JSsamp", "cyc.var", "data", "mean",
	       "glitch", "max", "(sampling)", "s/s");
	printf("  %-34s %5s %9s  %5s %5s %5s  %8s %8s %5s\n", "", "cm", "frames", "bits", "bits",
	       "bits", "deg(n)", "deg(n)", "deg");
	for (size_t i = 0; i < sizeof(walks) / sizeof(walks[0]); i++) {
		if (quick && i > 1 && i < 10)
			continue;
		double cm = !strncmp(walks[i], "cmu_", 4) ? 5.64 : 1.0;   /* CMU: 1/0.45 inch */
		kernel_case(dir, walks[i], cm, i == 0 || i == 10, seconds);
	}

	index_scaling();

	printf("\nsynth_eval: PCA synthesis on texture_eval's pairs (coord = correlation with the "
	       "truth, overall and per band b2..b6)\n");
	for (size_t i = 0; i < ev_n_cases; i++)
		pca_case(dir, &ev_cases[i]);
	return 0;
}
