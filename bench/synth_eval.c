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

#define NB 8

struct eval_case {
	const char *name, *data, *truth;   /* truth NULL: the data's second half */
	const char *match, *legs, *upper;
	int match_band;
};

static struct mo_motion *load(const char *dir, const char *file)
{
	char path[4096];
	struct mo_motion *m;

	snprintf(path, sizeof(path), "%s/bvh/%s", dir, file);
	if (mo_bvh_read(path, NULL, &m))
		exit(1);
	return m;
}

/* Frames [a, b) of m, every step-th, as a new continuous motion. */
static struct mo_motion *cut(const struct mo_motion *m, size_t a, size_t b, size_t step)
{
	struct mo_motion *c = mo_motion_clone(m);
	size_t n = (b - a + step - 1) / step;

	tex_make_continuous(c, a);
	for (size_t i = 0; i < n; i++)
		memmove(mo_frame(c, i), mo_frame(c, a + i * step), m->n_channels * sizeof(double));
	mo_motion_set_frames(c, n);
	c->frame_time = m->frame_time * step;
	return c;
}

static int *sel(const struct mo_motion *m, const char *globs, int *n)
{
	int got = mo_select_channels(m, globs, NULL, 0), *out;

	if (got <= 0) {
		fprintf(stderr, "synth_eval: '%s' selects nothing\n", globs);
		exit(1);
	}
	out = malloc(got * sizeof(int));
	*n = mo_select_channels(m, globs, out, got);
	return out;
}

static double *col(const struct mo_motion *m, int ch)
{
	double *x = malloc(m->n_frames * sizeof(double));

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
	for (size_t i = 0; i < n; i++) {
		ab += (a[i] - ma) * (b[i] - mb);
		aa += (a[i] - ma) * (a[i] - ma);
		bb += (b[i] - mb) * (b[i] - mb);
	}
	return aa > 1e-12 && bb > 1e-12 ? ab / sqrt(aa * bb) : 0;
}

static double energy(const double *x, size_t n)
{
	double e = 0;

	for (size_t i = 0; i < n; i++)
		e += x[i] * x[i];
	return e / n;
}

static double max_d2(const double *x, size_t n)
{
	double w = 0;

	for (size_t i = 1; i + 1 < n; i++)
		w = fmax(w, fabs(x[i + 1] - 2 * x[i] + x[i - 1]));
	return w;
}

/* Catmull-Rom through keys every `every` frames (and the last frame). */
static void keyframe(double *x, size_t n, size_t every)
{
	size_t nk = (n - 1 + every - 1) / every + 1;
	size_t *kt = malloc(nk * sizeof(size_t));
	double *kv = malloc(nk * sizeof(double));

	for (size_t k = 0; k < nk; k++) {
		kt[k] = k * every < n - 1 ? k * every : n - 1;
		kv[k] = x[kt[k]];
	}
	for (size_t k = 0; k + 1 < nk; k++) {
		double p0 = kv[k ? k - 1 : 0], p1 = kv[k], p2 = kv[k + 1];
		double p3 = kv[k + 2 < nk ? k + 2 : nk - 1];

		for (size_t f = kt[k]; f <= kt[k + 1]; f++) {
			double t = (double)(f - kt[k]) / (double)(kt[k + 1] - kt[k]);

			x[f] = 0.5 * (2 * p1 + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t * t +
				      (-p0 + 3 * p1 - 3 * p2 + p3) * t * t * t);
		}
	}
	free(kt);
	free(kv);
}

/* Every joint with three rotations: its channels replaced by the rotation vector (in
 * degrees, x into the X channel...) about ref's rotation of that joint at ref's mean, so
 * that result, truth and data are compared in one continuous representation: Euler
 * curves of the same motion can wind through turns near gimbal lock (the Bandai spine
 * and arms in the dance), and a channel-by-channel comparison of those says nothing. */
static void to_vectors(struct mo_motion *m, const struct mo_motion *ref_motion)
{
	const double deg = M_PI / 180.0;

	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];
		int ch[3], axes[3], k = 0;
		double sum[4] = { 0 }, q0[4], ref[9], rt[9];

		for (int i = 0; i < jt->n_channels; i++)
			if (jt->channels[i] >= MO_XROT && k < 3) {
				axes[k] = jt->channels[i] - MO_XROT;
				ch[k++] = jt->first_channel + i;
			}
		if (k != 3)
			continue;
		int order = mo_rot_order_from_axes(axes[0], axes[1], axes[2]);
		for (size_t f = 0; f < ref_motion->n_frames; f++) {
			double a[3], r[9], q[4], dot = 0;

			for (int i = 0; i < 3; i++)
				a[i] = mo_frame(ref_motion, f)[ch[i]] * deg;
			mo_euler_to_mat(order, a, r);
			mo_quat_from_mat(r, q);
			if (!f)
				memcpy(q0, q, sizeof(q0));
			for (int i = 0; i < 4; i++)
				dot += q[i] * q0[i];
			for (int i = 0; i < 4; i++)
				sum[i] += dot < 0 ? -q[i] : q[i];
		}
		double len = sqrt(sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2] + sum[3] * sum[3]);
		for (int i = 0; i < 4; i++)
			sum[i] /= len;
		mo_quat_to_mat(sum, ref);
		mo_mat_transpose(ref, rt);
		for (size_t f = 0; f < m->n_frames; f++) {
			double a[3], r[9], rel[9], v[3];

			for (int i = 0; i < 3; i++)
				a[i] = mo_frame(m, f)[ch[i]] * deg;
			mo_euler_to_mat(order, a, r);
			mo_mat_mul(rt, r, rel);
			mo_mat_to_rotvec(rel, v);
			for (int i = 0; i < 3; i++)
				mo_frame(m, f)[ch[i]] = v[axes[i]] / deg;
		}
	}
}

struct scores {
	double coord[NB + 1];  /* mean correlation per band */
	double coord_all, realism, glitch_med, glitch_max, rms;
	int n;
};

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return x < y ? -1 : x > y;
}

static void score(const struct mo_motion *res_e, const struct mo_motion *truth_e,
		  const struct mo_motion *data_e, const int *ch, int n_ch, struct scores *s)
{
	struct mo_motion *res = mo_motion_clone(res_e), *truth = mo_motion_clone(truth_e);
	struct mo_motion *data = mo_motion_clone(data_e);

	to_vectors(res, truth_e);
	to_vectors(truth, truth_e);
	to_vectors(data, truth_e);
	size_t n = truth->n_frames;
	int nb = tex_band_count(n, NB);
	double *br = malloc(NB * n * sizeof(double)), *bt = malloc(NB * n * sizeof(double));
	double *scratch = malloc(2 * (n > data->n_frames ? n : data->n_frames) * sizeof(double));
	double *gl = malloc(n_ch * sizeof(double));

	memset(s, 0, sizeof(*s));
	for (int i = 0; i < n_ch; i++) {
		double *r = col(res, ch[i]), *t = col(truth, ch[i]), *d = col(data, ch[i]);
		double mt = 0, sd = 0, er = 0, et = 0, k;

		for (size_t f = 0; f < n; f++)
			mt += t[f] / n;
		for (size_t f = 0; f < n; f++)
			sd += (t[f] - mt) * (t[f] - mt) / n;
		if (sqrt(sd) < 1.0) {    /* a channel that does not move in the truth */
			free(r), free(t), free(d);
			continue;
		}
		if (getenv("TEXTURE_EVAL_DEBUG")) {
			int j = mo_channel_joint(truth, ch[i]);

			fprintf(stderr, "    %s ch %d: truth std %.1f\n", truth->joints[j].name, ch[i],
				sqrt(sd));
		}
		/* Same turn as the truth (results may sit a whole turn away). */
		k = 0;
		for (size_t f = 0; f < n; f++)
			k += (r[f] - t[f]) / n;
		k = 360.0 * round(k / 360.0);
		for (size_t f = 0; f < n; f++)
			r[f] -= k;
		tex_pyramid(r, n, nb, br, scratch);
		tex_pyramid(t, n, nb, bt, scratch);
		for (int b = 2; b <= nb; b++)
			s->coord[b] += corr(br + (b - 1) * n, bt + (b - 1) * n, n);
		s->coord_all += corr(r, t, n);
		for (int b = 2; b <= 4 && b < nb; b++)
			er += energy(br + (b - 1) * n, n), et += energy(bt + (b - 1) * n, n);
		s->realism += et > 0 ? er / et : 0;
		for (size_t f = 0; f < n; f++)
			s->rms += (r[f] - t[f]) * (r[f] - t[f]) / n;
		gl[s->n] = max_d2(r, n) / fmax(max_d2(d, data->n_frames), 1e-9);
		s->n++;
		free(r), free(t), free(d);
	}
	for (int b = 2; b <= nb; b++)
		s->coord[b] /= s->n;
	s->coord_all /= s->n;
	s->realism /= s->n;
	s->rms = sqrt(s->rms / s->n);
	qsort(gl, s->n, sizeof(double), cmp_double);
	s->glitch_med = gl[s->n / 2];
	s->glitch_max = gl[s->n - 1];
	free(br), free(bt), free(scratch), free(gl);
	mo_motion_destroy(res), mo_motion_destroy(truth), mo_motion_destroy(data);
}

static void print_scores(const char *method, const struct scores *s, int nb)
{
	printf("  %-22s %6.2f ", method, s->coord_all);
	for (int b = 2; b <= 6 && b <= nb; b++)
		printf(" %5.2f", s->coord[b]);
	printf("  %7.2f  %5.2f %6.2f  %7.2f\n", s->realism, s->glitch_med, s->glitch_max, s->rms);
}

/* Linear least squares y = w0 + sum w_i x_i (Gaussian elimination, m + 1 <= 8). */
static void regress(const double *const *x, int m, const double *y, size_t n, double *w)
{
	double a[8][9] = { { 0 } };
	int d = m + 1;

	for (size_t f = 0; f < n; f++) {
		double v[8] = { 1 };

		for (int i = 0; i < m; i++)
			v[i + 1] = x[i][f];
		for (int i = 0; i < d; i++) {
			for (int j = 0; j < d; j++)
				a[i][j] += v[i] * v[j];
			a[i][d] += v[i] * y[f];
		}
	}
	for (int i = 0; i < d; i++)
		a[i][i] += 1e-9 * (a[i][i] + 1);   /* keeps a flat input solvable */
	for (int i = 0; i < d; i++) {
		for (int r = i + 1; r < d; r++) {
			double q = a[r][i] / a[i][i];

			for (int j = i; j <= d; j++)
				a[r][j] -= q * a[i][j];
		}
	}
	for (int i = d - 1; i >= 0; i--) {
		double v = a[i][d];

		for (int j = i + 1; j < d; j++)
			v -= a[i][j] * w[j];
		w[i] = v / a[i][i];
	}
}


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
			double *x = col(d, c), m = 0, v = 0;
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
			double *x = col(data, c), *y = col(res, c), m = 0, v = 0;
			for (size_t f = 0; f < data->n_frames; f++)
				m += x[f] / (double)data->n_frames;
			for (size_t f = 0; f < data->n_frames; f++)
				v += (x[f] - m) * (x[f] - m) / (double)data->n_frames;
			if (sqrt(v) >= 1.0)
				r[n++] = max_d2(y, res->n_frames) / fmax(max_d2(x, data->n_frames), 1e-9);
			free(x);
			free(y);
		}
	}
	qsort(r, (size_t)n, sizeof(double), cmp_double);
	*med = n ? r[n / 2] : NAN;
	*worst = n ? r[n - 1] : NAN;
	free(r);
}

static void kernel_case(const char *dir, const char *file, double cm_per_unit, bool timing,
			double seconds)
{
	struct mo_motion *dfile = load(dir, file);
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
	struct mo_motion *dfile = load(dir, c->data), *tfile = c->truth ? load(dir, c->truth) : NULL;
	size_t step = (size_t)fmax(1, round(1.0 / 30.0 / dfile->frame_time));
	size_t d0 = tex_has_reference_frame(dfile), half = dfile->n_frames / 2;
	struct mo_motion *data, *truth, *sketch;
	int n_match, n_legs, n_up, n_root, *match, *legs, *up, *root;

	if (tfile) {
		data = cut(dfile, d0, dfile->n_frames, step);
		truth = cut(tfile, tex_has_reference_frame(tfile), tfile->n_frames, step);
	} else {
		data = cut(dfile, d0, half, step);
		truth = cut(dfile, half, dfile->n_frames, step);
	}
	match = sel(truth, c->match, &n_match);
	legs = sel(truth, c->legs, &n_legs);
	up = sel(truth, c->upper, &n_up);
	root = sel(truth, "Hips", &n_root);
	sketch = mo_motion_clone(truth);
	size_t n = truth->n_frames;
	bool *keyed = calloc(truth->n_channels, sizeof(bool));
	for (int i = 0; i < n_legs; i++)
		keyed[legs[i]] = true;
	for (int i = 0; i < n_root; i++)
		keyed[root[i]] = true;
	for (int ch = 0; ch < truth->n_channels; ch++) {
		double *x = col(truth, ch);
		if (keyed[ch])
			keyframe(x, n, 10);
		for (size_t f = 0; f < n; f++)
			mo_frame(sketch, f)[ch] = keyed[ch] ? x[f] : x[0];
		free(x);
	}
	enum tex_role *role = calloc(truth->n_channels, sizeof(*role));
	int *map = malloc(truth->n_channels * sizeof(int));
	for (int i = 0; i < n_up; i++)
		role[up[i]] = TEX_SYNTHESIZED;
	for (int i = 0; i < n_legs; i++)
		role[legs[i]] = TEX_TEXTURED;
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
	printf("\n%s: data %s%s (%zu frames), truth %s (%zu frames); %d synthesized, %d textured\n",
	       c->name, c->data, c->truth ? "" : " 1st half", data->n_frames,
	       c->truth ? c->truth : "2nd half", n, n_up, n_legs);
	printf("  %-22s %6s ", "method", "coord");
	for (int b = 2; b <= 6 && b <= nb; b++)
		printf("   b%d ", b);
	printf(" realism  glitch med/max    RMS deg\n");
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
		score(r, truth, data, up, n_up, &s);
		print_scores(names[k], &s, nb);
		mo_motion_destroy(r);
	}
	/* texture_eval's stand-in: least squares of each channel on the matching angles. */
	struct mo_motion *base = mo_motion_clone(sketch);
	const double *xs[8], *xk[8];
	double w[8];
	for (int i = 0; i < n_match && i < 7; i++) {
		xs[i] = col(data, match[i]);
		xk[i] = col(sketch, match[i]);
	}
	for (int i = 0; i < n_up; i++) {
		double *y = col(data, up[i]);
		regress(xs, n_match, y, data->n_frames, w);
		for (size_t f = 0; f < n; f++) {
			double v = w[0];
			for (int j = 0; j < n_match; j++)
				v += w[j + 1] * xk[j][f];
			mo_frame(base, f)[up[i]] = v;
		}
		free(y);
	}
	for (int i = 0; i < n_match; i++)
		free((void *)xs[i]), free((void *)xk[i]);
	score(base, truth, data, up, n_up, &s);
	print_scores("linear regression", &s, nb);
	score(truth, truth, data, up, n_up, &s);
	print_scores("(truth)", &s, nb);
	mo_motion_destroy(base), mo_motion_destroy(sketch), mo_motion_destroy(data);
	mo_motion_destroy(truth), mo_motion_destroy(dfile), mo_motion_destroy(tfile);
	free(match), free(legs), free(up), free(root), free(keyed), free(role), free(map);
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

	static const char bandai_legs[] = "UpperLeg_?.?rotation,LowerLeg_?.?rotation,Foot_?.?rotation";
	static const char bandai_up[] = "Spine.?rotation,Chest.?rotation,Neck.?rotation,"
		"Head.?rotation,Shoulder_?.?rotation,UpperArm_?.?rotation,LowerArm_?.?rotation,"
		"Hand_?.?rotation";
	static const struct eval_case cases[] = {
		{ "walk, CMU subject 131 (same performer and style)", "cmu_131_01_mj_start-walk-stop.bvh",
		  "cmu_131_02_mj_start-walk-stop.bvh", "LeftHip.Xrotation,LeftKnee.Xrotation",
		  "*Hip.?rotation,*Knee.?rotation,*Ankle.?rotation",
		  "lowerback,Chest,Chest2,lowerneck,Neck,Head,*Collar,*Shoulder,*Elbow,*Wrist", 4 },
		{ "walk, Bandai 'sad' (two halves of one take)", "bandai1_walk_sad_001.bvh", NULL,
		  "UpperLeg_L.Yrotation,LowerLeg_L.Yrotation", bandai_legs, bandai_up, 4 },
		{ "dance, Bandai (two halves of one take)", "bandai1_dance-short_normal_001.bvh", NULL,
		  "UpperLeg_L.Yrotation,LowerLeg_L.Yrotation", bandai_legs, bandai_up, 6 },
		{ "dance, CMU 05_02 (two halves of one take)",
		  "cmu_05_02_dance-expressive-arms-pirouette.bvh", NULL,
		  "LeftUpLeg.Xrotation,LeftLeg.Xrotation", "*UpLeg,LeftLeg,RightLeg,*Foot",
		  "LowerBack,Spine,Spine1,Neck,Neck1,Head,*Shoulder,LeftArm,RightArm,*ForeArm,*Hand", 6 },
	};
	printf("\nsynth_eval: PCA synthesis on texture_eval's pairs (coord = correlation with the "
	       "truth, overall and per band b2..b6)\n");
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++)
		pca_case(dir, &cases[i]);
	return 0;
}
