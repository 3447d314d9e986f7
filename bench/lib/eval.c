/* SPDX-License-Identifier: MIT */
/* eval: the helpers shared by bench/texture_eval.c and bench/synth_eval.c. */
#include "bench/lib/eval.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "texture/pca.h"
#include "texture/texture.h"

/* The pairs both benchmarks score: texture_eval's methods and synth_eval's PCA synthesis
 * are compared on the same cases. */
static const char bandai_legs[] = "UpperLeg_?.?rotation,LowerLeg_?.?rotation,Foot_?.?rotation";
static const char bandai_up[] = "Spine.?rotation,Chest.?rotation,Neck.?rotation,"
	"Head.?rotation,Shoulder_?.?rotation,UpperArm_?.?rotation,LowerArm_?.?rotation,"
	"Hand_?.?rotation";
const struct eval_case ev_cases[] = {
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
const size_t ev_n_cases = sizeof(ev_cases) / sizeof(ev_cases[0]);

struct mo_motion *ev_load(const char *dir, const char *file)
{
	char path[4096];
	struct mo_motion *m;

	snprintf(path, sizeof(path), "%s/bvh/%s", dir, file);
	if (mo_bvh_read(path, NULL, &m))
		exit(1);
	return m;
}

/* Frames [a, b) of m, every step-th, as a new continuous motion. */
struct mo_motion *ev_cut(const struct mo_motion *m, size_t a, size_t b, size_t step)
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

int *ev_sel(const struct mo_motion *m, const char *globs, int *n)
{
	int got = mo_select_channels(m, globs, NULL, 0), *out;

	if (got <= 0) {
		fprintf(stderr, "eval: '%s' selects nothing\n", globs);
		exit(1);
	}
	out = malloc(got * sizeof(int));
	*n = mo_select_channels(m, globs, out, got);
	return out;
}

double *ev_col(const struct mo_motion *m, int ch)
{
	double *x = malloc(m->n_frames * sizeof(double));

	for (size_t f = 0; f < m->n_frames; f++)
		x[f] = mo_frame(m, f)[ch];
	return x;
}

double ev_corr(const double *a, const double *b, size_t n)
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

double ev_energy(const double *x, size_t n)
{
	double e = 0;

	for (size_t i = 0; i < n; i++)
		e += x[i] * x[i];
	return e / n;
}

double ev_max_d2(const double *x, size_t n)
{
	double w = 0;

	for (size_t i = 1; i + 1 < n; i++)
		w = fmax(w, fabs(x[i + 1] - 2 * x[i] + x[i - 1]));
	return w;
}

/* Catmull-Rom through keys every `every` frames (and the last frame). */
void ev_keyframe(double *x, size_t n, size_t every)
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
void ev_to_vectors(struct mo_motion *m, const struct mo_motion *ref_motion)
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


int ev_cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return x < y ? -1 : x > y;
}

void ev_score(const struct mo_motion *res_e, const struct mo_motion *truth_e,
		  const struct mo_motion *data_e, const int *ch, int n_ch, struct scores *s)
{
	struct mo_motion *res = mo_motion_clone(res_e), *truth = mo_motion_clone(truth_e);
	struct mo_motion *data = mo_motion_clone(data_e);

	ev_to_vectors(res, truth_e);
	ev_to_vectors(truth, truth_e);
	ev_to_vectors(data, truth_e);
	size_t n = truth->n_frames;
	int nb = tex_band_count(n, NB);
	double *br = malloc(NB * n * sizeof(double)), *bt = malloc(NB * n * sizeof(double));
	double *scratch = malloc(2 * (n > data->n_frames ? n : data->n_frames) * sizeof(double));
	double *gl = malloc(n_ch * sizeof(double));

	memset(s, 0, sizeof(*s));
	for (int i = 0; i < n_ch; i++) {
		double *r = ev_col(res, ch[i]), *t = ev_col(truth, ch[i]), *d = ev_col(data, ch[i]);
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
			s->coord[b] += ev_corr(br + (b - 1) * n, bt + (b - 1) * n, n);
		s->coord_all += ev_corr(r, t, n);
		for (int b = 2; b <= 4 && b < nb; b++)
			er += ev_energy(br + (b - 1) * n, n), et += ev_energy(bt + (b - 1) * n, n);
		s->realism += et > 0 ? er / et : 0;
		for (size_t f = 0; f < n; f++)
			s->rms += (r[f] - t[f]) * (r[f] - t[f]) / n;
		gl[s->n] = ev_max_d2(r, n) / fmax(ev_max_d2(d, data->n_frames), 1e-9);
		s->n++;
		free(r), free(t), free(d);
	}
	for (int b = 2; b <= nb; b++)
		s->coord[b] /= s->n;
	s->coord_all /= s->n;
	s->realism /= s->n;
	s->rms = sqrt(s->rms / s->n);
	qsort(gl, s->n, sizeof(double), ev_cmp_double);
	s->glitch_med = gl[s->n / 2];
	s->glitch_max = gl[s->n - 1];
	free(br), free(bt), free(scratch), free(gl);
	mo_motion_destroy(res), mo_motion_destroy(truth), mo_motion_destroy(data);
}

void ev_print_scores(const char *method, const struct scores *s, int nb)
{
	printf("  %-22s %6.2f ", method, s->coord_all);
	for (int b = 2; b <= 6 && b <= nb; b++)
		printf(" %5.2f", s->coord[b]);
	printf("  %7.2f  %5.2f %6.2f  %7.2f\n", s->realism, s->glitch_med, s->glitch_max, s->rms);
}

/* Linear least squares y = w0 + sum w_i x_i (Gaussian elimination, m + 1 <= 8). */
void ev_regress(const double *const *x, int m, const double *y, size_t n, double *w)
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

void ev_setup_make(const char *dir, const struct eval_case *c, struct ev_setup *s)
{
	memset(s, 0, sizeof(*s));
	s->dfile = ev_load(dir, c->data);
	s->tfile = c->truth ? ev_load(dir, c->truth) : NULL;
	size_t step = (size_t)fmax(1, round(1.0 / 30.0 / s->dfile->frame_time));
	size_t d0 = tex_has_reference_frame(s->dfile), half = s->dfile->n_frames / 2;

	if (s->tfile) {
		s->data = ev_cut(s->dfile, d0, s->dfile->n_frames, step);
		s->truth = ev_cut(s->tfile, tex_has_reference_frame(s->tfile), s->tfile->n_frames, step);
	} else {
		s->data = ev_cut(s->dfile, d0, half, step);
		s->truth = ev_cut(s->dfile, half, s->dfile->n_frames, step);
	}
	s->match = ev_sel(s->truth, c->match, &s->n_match);
	s->legs = ev_sel(s->truth, c->legs, &s->n_legs);
	s->up = ev_sel(s->truth, c->upper, &s->n_up);
	s->root = ev_sel(s->truth, "Hips", &s->n_root);

	/* The sketch: keyed root and legs, everything else held. */
	s->sketch = mo_motion_clone(s->truth);
	size_t n = s->truth->n_frames;
	s->keyed = calloc(s->truth->n_channels, sizeof(bool));
	for (int i = 0; i < s->n_legs; i++)
		s->keyed[s->legs[i]] = true;
	for (int i = 0; i < s->n_root; i++)
		s->keyed[s->root[i]] = true;
	for (int ch = 0; ch < s->truth->n_channels; ch++) {
		double *x = ev_col(s->truth, ch);

		if (s->keyed[ch])
			ev_keyframe(x, n, 10);
		for (size_t f = 0; f < n; f++)
			mo_frame(s->sketch, f)[ch] = s->keyed[ch] ? x[f] : x[0];
		free(x);
	}
}

void ev_setup_free(struct ev_setup *s)
{
	mo_motion_destroy(s->sketch), mo_motion_destroy(s->data), mo_motion_destroy(s->truth);
	mo_motion_destroy(s->dfile), mo_motion_destroy(s->tfile);
	free(s->match), free(s->legs), free(s->up), free(s->root), free(s->keyed);
	memset(s, 0, sizeof(*s));
}

void ev_regression_fill(const struct ev_setup *s, struct mo_motion *base)
{
	const double *xs[8], *xk[8];
	double w[8];
	size_t n = s->sketch->n_frames;

	for (int i = 0; i < s->n_match && i < 7; i++) {
		xs[i] = ev_col(s->data, s->match[i]);
		xk[i] = ev_col(s->sketch, s->match[i]);
	}
	for (int i = 0; i < s->n_up; i++) {
		double *y = ev_col(s->data, s->up[i]);

		ev_regress(xs, s->n_match, y, s->data->n_frames, w);
		for (size_t f = 0; f < n; f++) {
			double v = w[0];

			for (int j = 0; j < s->n_match; j++)
				v += w[j + 1] * xk[j][f];
			mo_frame(base, f)[s->up[i]] = v;
		}
		free(y);
	}
	for (int i = 0; i < s->n_match; i++)
		free((void *)xs[i]), free((void *)xk[i]);
}

enum tex_role *ev_roles(const struct ev_setup *s)
{
	enum tex_role *role = calloc((size_t)s->truth->n_channels, sizeof(*role));

	for (int i = 0; i < s->n_up; i++)
		role[s->up[i]] = TEX_SYNTHESIZED;
	for (int i = 0; i < s->n_legs; i++)
		role[s->legs[i]] = TEX_TEXTURED;
	return role;
}

void ev_print_case(const struct eval_case *c, const struct ev_setup *s, int nb)
{
	printf("\n%s: data %s%s (%zu frames), truth %s (%zu frames) at %.0f fps; %d synthesized, "
	       "%d textured, match band %d\n", c->name, c->data, c->truth ? "" : " 1st half",
	       s->data->n_frames, c->truth ? c->truth : "2nd half", s->truth->n_frames,
	       1.0 / s->truth->frame_time, s->n_up, s->n_legs, c->match_band);
	printf("  %-22s %6s ", "method", "coord");
	for (int b = 2; b <= 6 && b <= nb; b++)
		printf("   b%d ", b);
	printf(" realism  glitch med/max    RMS deg\n");
}

void ev_print_regression(const struct ev_setup *s, struct mo_motion *base, int nb)
{
	struct scores sc;

	ev_regression_fill(s, base);
	ev_score(base, s->truth, s->data, s->up, s->n_up, &sc);
	ev_print_scores("linear regression", &sc, nb);
}

void ev_print_truth(const struct ev_setup *s, int nb)
{
	struct scores sc;

	ev_score(s->truth, s->truth, s->data, s->up, s->n_up, &sc);
	ev_print_scores("(truth)", &sc, nb);
}
