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
		fprintf(stderr, "texture_eval: '%s' selects nothing\n", globs);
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

static void run_case(const char *dir, const struct eval_case *c)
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

	/* The sketch: keyed root and legs, everything else held. */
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
	bool *needed = calloc(truth->n_channels, sizeof(bool));
	int *map = malloc(truth->n_channels * sizeof(int));
	char err[256];
	for (int i = 0; i < n_up; i++)
		role[up[i]] = TEX_SYNTHESIZED;
	for (int i = 0; i < n_legs; i++)
		role[legs[i]] = TEX_TEXTURED;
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
	printf("\n%s: data %s%s (%zu frames), truth %s (%zu frames) at %.0f fps; %d synthesized, "
	       "%d textured, match band %d\n", c->name, c->data, c->truth ? "" : " 1st half",
	       data->n_frames, c->truth ? c->truth : "2nd half", n, 1.0 / truth->frame_time,
	       n_up, n_legs, c->match_band);
	printf("  %-22s %6s ", "method", "coord");
	for (int b = 2; b <= 6 && b <= nb; b++)
		printf("   b%d ", b);
	printf(" realism  glitch med/max    RMS deg\n");

	struct scores s;
	score(frag, truth, data, up, n_up, &s);
	print_scores("fragments (ch. 5)", &s, nb);
	{   /* the same with every channel analysed as a continuous Euler curve */
		struct tex_result *re;
		struct tex_options oe = o;

		oe.rotations = TEX_ROT_EULER;
		if (tex_run(&pb, &oe, &re))
			exit(1);
		score(tex_result_motion(re, 0), truth, data, up, n_up, &s);
		print_scores("fragments, Euler", &s, nb);
		tex_result_destroy(re);
	}

	/* Baselines, written into copies of the sketch. */
	struct mo_motion *base = mo_motion_clone(sketch);
	for (int i = 0; i < n_up; i++) {
		double *d = col(data, up[i]), mean = 0;

		for (size_t f = 0; f < data->n_frames; f++)
			mean += d[f] / data->n_frames;
		for (size_t f = 0; f < n; f++)
			mo_frame(base, f)[up[i]] = mean;
		free(d);
	}
	score(base, truth, data, up, n_up, &s);
	print_scores("mean pose", &s, nb);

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
	score(base, truth, data, up, n_up, &s);
	print_scores("nearest frame", &s, nb);

	{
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
	}
	score(base, truth, data, up, n_up, &s);
	print_scores("linear regression", &s, nb);
	{
		struct mo_motion *pca;

		if (tex_pca_run(&pb, &o, NULL, &pca) == 0) {
			tex_make_continuous(pca, 0);
			score(pca, truth, data, up, n_up, &s);
			print_scores("PCA (ch. 4)", &s, nb);
			mo_motion_destroy(pca);
		} else {
			printf("  %-22s failed\n", "PCA (ch. 4)");
		}
	}
	/* The truth itself scores 1.0 on coordination and realism; its glitch ratio says
	 * how the truth's roughest step compares with the data's. */
	score(truth, truth, data, up, n_up, &s);
	print_scores("(truth)", &s, nb);

	/* Textured legs: how far bands 4.. moved from the sketch's, beside what analysing
	 * the sketch again moves by itself (Laplacian bands are not projections). */
	double moved = 0, leak = 0, swing = 0;
	double *scratch = malloc(2 * n * sizeof(double)), *b4 = malloc(n * sizeof(double));
	double *dd = malloc(n * sizeof(double));
	for (int i = 0; i < n_legs; i++) {
		double *r = col(frag, legs[i]), *sk = col(sketch, legs[i]), mean = 0, k = 0;

		for (size_t f = 0; f < n; f++)
			k += (r[f] - sk[f]) / n, mean += sk[f] / n;
		k = 360.0 * round(k / 360.0);
		for (size_t f = 0; f < n; f++)
			dd[f] = r[f] - k - sk[f], swing += pow(sk[f] - mean, 2);
		tex_band_range(dd, n, nb, 4, nb, b4, scratch);
		moved += energy(b4, n) * n;
		tex_band_range(sk, n, nb, 4, nb, b4, scratch);
		for (size_t f = 0; f < n; f++)
			dd[f] = b4[f] - sk[f];
		tex_band_range(dd, n, nb, 4, nb, b4, scratch);
		leak += energy(b4, n) * n;
		free(r), free(sk);
	}
	printf("  fragments: %.0f%% of frames in consecutive runs (%d of %d joins); textured legs' "
	       "bands 4.. moved %.2f deg rms (re-analysis alone %.2f) beside a sketch std of %.2f\n",
	       100 * info.consecutive_frac, info.consecutive_joins, info.n_frags - 1,
	       sqrt(moved / (n * n_legs)), sqrt(leak / (n * n_legs)), sqrt(swing / (n * n_legs)));
	free(scratch), free(b4), free(dd);

	tex_result_destroy(res);
	mo_motion_destroy(frag), mo_motion_destroy(base), mo_motion_destroy(sketch);
	mo_motion_destroy(data), mo_motion_destroy(truth), mo_motion_destroy(dfile);
	mo_motion_destroy(tfile);
	free(match), free(legs), free(up), free(root), free(keyed), free(role), free(needed);
	free(map);
}

int main(int argc, char **argv)
{
	const char *dir = argc > 1 ? argv[1] : getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "../shared/data";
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

	printf("texture_eval: fragment method vs baselines against a hidden truth "
	       "(coord = correlation with the truth, overall and per band b2..b6)\n");
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++)
		run_case(dir, &cases[i]);
	return 0;
}
