/* SPDX-License-Identifier: MIT */
/* texture engine: a sketch made from a hidden take, enhanced with another take of the same
 * synthetic "walk": synthesized channels follow the hidden truth, textured channels keep
 * their low bands and gain the data's detail, untouched channels stay bit for bit. */
#include "texture/texture.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

enum { HIP_X = 3, KNEE_X = 6, SPINE_X = 9, ARM_Z = 12, ARM_X = 13 };

/* Hips (6), LeftUpLeg, LeftLeg, Spine, LeftArm (3 each: Z X Y). A walk whose phase runs
 * at a varying speed; the spine and arm follow the legs, with detail of their own. */
static struct mo_motion *walk(size_t frames, double speed, double wobble, unsigned seed,
			      bool detail)
{
	struct mo_motion *m = mo_motion_create();
	const uint8_t six[] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_XROT, MO_YROT };
	const uint8_t rot[] = { MO_ZROT, MO_XROT, MO_YROT };
	const double off[3] = { 0, 1, 0 };
	double phase = 0;

	mo_motion_add_joint(m, "Hips", -1, off, six, 6, false);
	mo_motion_add_joint(m, "LeftUpLeg", 0, off, rot, 3, false);
	mo_motion_add_joint(m, "LeftLeg", 1, off, rot, 3, false);
	mo_motion_add_joint(m, "Spine", 0, off, rot, 3, false);
	mo_motion_add_joint(m, "LeftArm", 3, off, rot, 3, false);
	mo_motion_set_frames(m, frames);
	m->frame_time = 1.0 / 30;
	for (size_t f = 0; f < frames; f++) {
		double *v = mo_frame(m, f);

		seed = seed * 1103515245u + 12345u;
		phase += speed * (1 + wobble * sin(0.013 * f + seed % 7)) * 2 * M_PI / 32;
		v[0] = 0.01 * f;
		v[1] = 90 + 2 * sin(2 * phase);
		v[HIP_X + 1] = 170 + 30 * sin(phase);          /* Hips X: runs over 180, wraps */
		v[HIP_X] = 25 * sin(phase);                     /* LeftUpLeg Z: matching hip */
		v[KNEE_X] = 30 + 25 * sin(phase + 1.2);         /* LeftLeg Z */
		v[SPINE_X] = 4 * sin(2 * phase + 0.5) + 1.2 * sin(2.7 * phase);
		v[ARM_Z] = -60 + 20 * sin(phase + M_PI) + 2 * sin(5 * phase);
		v[ARM_X] = 10 * sin(2 * phase);
		/* Detail 8-13 frames a period (bands 2-3), tied to the gait: what texturing adds. */
		if (!detail)
			continue;
		v[KNEE_X] += 4.0 * sin(2.6 * phase) + 3.0 * sin(4.1 * phase + 0.3);
		v[HIP_X] += 3.0 * sin(3.1 * phase + 0.7);
	}
	for (size_t f = 0; f < frames; f++)
		mo_frame(m, f)[HIP_X + 1] -= 360.0 * floor((mo_frame(m, f)[HIP_X + 1] + 180) / 360);
	return m;
}

static double band_energy(const struct mo_motion *m, int ch, int lo, int hi, size_t skip)
{
	size_t n = m->n_frames;
	double *x = malloc(n * sizeof(*x)), *r = malloc(n * sizeof(*r));
	double *scratch = malloc(2 * n * sizeof(*scratch)), e = 0;

	for (size_t f = 0; f < n; f++)
		x[f] = mo_frame(m, f)[ch];
	tex_band_range(x, n, tex_band_count(n, 8), lo, hi, r, scratch);
	for (size_t f = skip; f + skip < n; f++)
		e += r[f] * r[f];
	free(x), free(r), free(scratch);
	return e / (double)(n - 2 * skip);
}

static double correlation(const struct mo_motion *a, const struct mo_motion *b, int ch)
{
	double ma = 0, mb = 0, sab = 0, saa = 0, sbb = 0;
	size_t n = a->n_frames;

	for (size_t f = 0; f < n; f++)
		ma += mo_frame(a, f)[ch], mb += mo_frame(b, f)[ch];
	ma /= (double)n, mb /= (double)n;
	for (size_t f = 0; f < n; f++) {
		double x = mo_frame(a, f)[ch] - ma, y = mo_frame(b, f)[ch] - mb;

		sab += x * y, saa += x * x, sbb += y * y;
	}
	return sab / sqrt(saa * sbb);
}

int main(void)
{
	struct mo_motion *data = walk(900, 1.0, 0.25, 1, true);
	struct mo_motion *truth = walk(300, 0.95, 0.35, 99, true);
	struct mo_motion *sketch = walk(300, 0.95, 0.35, 99, false);
	size_t n = sketch->n_frames;
	int ch = sketch->n_channels;
	double *scratch = malloc(2 * n * sizeof(*scratch)), *x = malloc(n * sizeof(*x));
	double *low = malloc(n * sizeof(*low));

	/* The sketch: the truth's legs without their fine detail (smooth, as keyframes
	 * are), the upper body held still. */
	for (size_t f = 0; f < n; f++)
		for (int c = SPINE_X; c < ch; c++)
			mo_frame(sketch, f)[c] = mo_frame(truth, 0)[c];

	enum tex_role *role = calloc(ch, sizeof(*role));
	bool *needed = calloc(ch, sizeof(*needed));
	int *map = malloc(ch * sizeof(int)), match[2] = { HIP_X, KNEE_X };
	char err[200];
	for (int c = SPINE_X; c < ch; c++)
		role[c] = TEX_SYNTHESIZED;
	role[HIP_X] = role[KNEE_X] = TEX_TEXTURED;
	for (int c = 0; c < ch; c++)
		needed[c] = role[c] != TEX_UNTOUCHED || c == HIP_X || c == KNEE_X;
	CHECK(tex_map_channels(sketch, data, NULL, needed, map, err, sizeof(err)) == 0);
	CHECK(map[SPINE_X] == SPINE_X && map[0] == -1);

	const struct mo_motion *takes[1] = { data };
	const int *maps[1] = { map };
	struct tex_problem pb = { .sketch = sketch, .n_data = 1, .data = takes, .map = maps,
				  .match = match, .n_match = 2, .role = role };
	struct tex_options o;
	struct tex_result *res, *again;
	tex_options_default(&o);
	o.paths = 3;
	CHECK(tex_run(&pb, &o, &res) == 0);
	CHECK(tex_result_count(res) == 3);
	const struct mo_motion *best = tex_result_motion(res, 0);
	CHECK(best->n_frames == n && best->n_channels == ch);

	/* Untouched channels are the sketch's, bit for bit. */
	for (size_t f = 0; f < n; f++)
		for (int c = 0; c < HIP_X; c++)
			CHECK(mo_frame(best, f)[c] == mo_frame(sketch, f)[c]);
	/* Synthesized channels follow the hidden truth (a held pose has no correlation). */
	for (int c = SPINE_X; c <= ARM_X; c++) {
		double r;

		if (c != SPINE_X && c != ARM_Z && c != ARM_X)
			continue;   /* held at zero in every take */
		r = correlation(best, truth, c);

		fprintf(stderr, "synthesized channel %d: correlation with truth %.3f\n", c, r);
		CHECK(r > (c == SPINE_X ? 0.6 : 0.85));
	}
	/* The paths differ, and are all consecutive runs for the most part. */
	for (int i = 0; i < 3; i++) {
		struct tex_path_info info;

		tex_result_info(res, i, &info);
		fprintf(stderr, "path %d: %d fragments, %d consecutive joins, %.2f of frames in runs\n",
			i + 1, info.n_frags, info.consecutive_joins, info.consecutive_frac);
		CHECK(info.n_frags > 10);
		if (i == 0)
			CHECK(info.consecutive_frac > 0.5);
	}
	/* Textured channels gain detail (bands 2-3) in about the truth's amount, and keep
	 * the sketch's low bands: bands 4.. move by a small part of the sketch's swing (the
	 * joined data fragments leak a little into band 4 at their joins). */
	for (int i = 0; i < 2; i++) {
		int c = match[i];
		/* The detail added: what the result and the truth add to the smooth sketch
		 * (the sketch was made as the truth without its detail). Band energies of the
		 * result itself would mislead: Laplacian bands are not projections, so a
		 * signal rebuilt from bands 2-3 does not give the same bands 2-3 back. */
		double e_res = 0, e_tr = 0, e_data = band_energy(data, c, 1, 3, 10);
		double swing = band_energy(sketch, c, 4, 8, 0), moved = 0;

		for (size_t f = 10; f + 10 < n; f++) {
			double s = mo_frame(sketch, f)[c];

			e_res += pow(mo_frame(best, f)[c] - s, 2);
			e_tr += pow(mo_frame(truth, f)[c] - s, 2);
		}
		e_res /= (double)(n - 20), e_tr /= (double)(n - 20);
		fprintf(stderr, "textured channel %d: detail added, mean square %.3f (truth %.3f; "
			"data bands 1-3 %.3f)\n", c, e_res, e_tr, e_data);
		CHECK(e_res > 0.5 * e_tr && e_res < 1.5 * e_tr);
		for (size_t f = 0; f < n; f++)
			x[f] = mo_frame(best, f)[c] - mo_frame(sketch, f)[c];
		tex_band_range(x, n, tex_band_count(n, 8), 4, 8, low, scratch);
		for (size_t f = 0; f < n; f++)
			moved += low[f] * low[f];
		moved /= (double)n;
		fprintf(stderr, "textured channel %d: low bands moved rms %.3f of swing rms %.3f\n",
			c, sqrt(moved), sqrt(swing));
		CHECK(sqrt(moved) < 0.1 * sqrt(swing));
	}
	CHECK(memcmp(best->values, tex_result_motion(res, 1)->values,
		     n * ch * sizeof(double)) != 0);
	/* Deterministic. */
	CHECK(tex_run(&pb, &o, &again) == 0);
	for (int i = 0; i < 3; i++)
		CHECK(!memcmp(tex_result_motion(res, i)->values, tex_result_motion(again, i)->values,
			      n * ch * sizeof(double)));
	tex_result_destroy(again);

	/* Scaling, the distance cost and several takes run too, and still follow the truth. */
	{
		struct mo_motion *data2 = walk(500, 0.7, 0.3, 5, true);
		const struct mo_motion *two[2] = { data, data2 };
		const int *maps2[2] = { map, map };
		struct tex_problem pb2 = pb;

		pb2.n_data = 2, pb2.data = two, pb2.map = maps2;
		o.scale = true;
		o.cost = TEX_COST_DISTANCE;
		CHECK(tex_run(&pb2, &o, &again) == 0);
		CHECK(correlation(tex_result_motion(again, 0), truth, ARM_Z) > 0.8);
		tex_result_destroy(again);
		mo_motion_destroy(data2);
		tex_options_default(&o);
	}

	/* A rotation the sketch file keeps within +-180 comes back within +-180. */
	role[HIP_X + 1] = TEX_SYNTHESIZED;
	needed[HIP_X + 1] = true;
	CHECK(tex_map_channels(sketch, data, NULL, needed, map, err, sizeof(err)) == 0);
	CHECK(tex_run(&pb, &o, &again) == 0);
	for (size_t f = 0; f < n; f++)
		CHECK(fabs(mo_frame(tex_result_motion(again, 0), f)[HIP_X + 1]) <= 180);
	tex_result_destroy(again);

	/* Clear errors: a data skeleton without a needed joint, a bad map line, bad options. */
	{
		struct mo_motion *other = mo_motion_create();
		const uint8_t rot[] = { MO_ZROT, MO_XROT, MO_YROT };
		const double off[3] = { 0 };

		mo_motion_add_joint(other, "Hips", -1, off, rot, 3, false);
		mo_motion_add_joint(other, "L_Thigh", 0, off, rot, 3, false);
		CHECK(tex_map_channels(sketch, other, NULL, needed, map, err, sizeof(err)) == -EINVAL);
		fprintf(stderr, "error: %s\n", err);
		CHECK(strstr(err, "LeftUpLeg.Zrotation"));
		CHECK(tex_map_channels(sketch, other, "LeftUpLeg L_Thigh\nHips.Zrotation Hips\n",
				       needed, map, err, sizeof(err)) == -EINVAL);
		fprintf(stderr, "error: %s\n", err);
		CHECK(strstr(err, "line 2"));
		CHECK(tex_map_channels(sketch, other, "LeftUpLeg L_Thigh extra\n", needed, map, err,
				       sizeof(err)) == -EINVAL);
		CHECK(strstr(err, "line 1"));
		CHECK(tex_map_channels(sketch, other, "# legs\nLeftUpLeg L_Thigh\n", needed, map, err,
				       sizeof(err)) == -EINVAL);
		CHECK(strstr(err, "LeftLeg"));      /* the next unpaired joint */
		mo_motion_destroy(other);
	}
	CHECK(tex_map_channels(sketch, data, NULL, needed, map, err, sizeof(err)) == 0);
	o.match_band = 9;      /* 300 frames give 8 bands */
	CHECK(tex_run(&pb, &o, &again) == -EINVAL);
	o.match_band = 8;      /* the last band is the offset: nothing to break at */
	CHECK(tex_run(&pb, &o, &again) == -EINVAL);
	tex_options_default(&o);
	struct mo_motion *tiny = walk(5, 1.0, 0.0, 3, true);
	takes[0] = tiny;
	CHECK(tex_run(&pb, &o, &again) == -EINVAL);

	mo_motion_destroy(tiny);
	tex_result_destroy(res);
	mo_motion_destroy(data);
	mo_motion_destroy(truth);
	mo_motion_destroy(sketch);
	free(role), free(needed), free(map), free(scratch), free(x), free(low);
	return 0;
}
