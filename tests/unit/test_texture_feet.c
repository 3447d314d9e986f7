/* SPDX-License-Identifier: MIT */
/* Feet planting on real walks: contacts found in the sketch, the textured result's feet
 * kept on the sketch's planted points (drift measured again here by FK on the written
 * and re-read file), every other channel and every frame away from contacts unchanged,
 * no step where the correction fades in or out, and clear errors for bad foot joints. */
#include "texture/texture.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "tests/lib/texlib.h"


static double dist3(const double *a, const double *b)
{
	return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
		    (a[2] - b[2]) * (a[2] - b[2]));
}

/* Largest distance of the foot from each contact's mean position, by FK on m. */
static double drift(const struct mo_motion *m, int foot, const bool *contact)
{
	struct mo_xform *w = malloc(m->n_joints * sizeof(*w));
	double (*p)[3] = malloc(m->n_frames * sizeof(*p)), worst = 0;

	for (size_t f = 0; f < m->n_frames; f++) {
		mo_fk(m, mo_frame(m, f), w);
		memcpy(p[f], w[foot].t, sizeof(p[f]));
	}
	for (size_t i = 0; i < m->n_frames; ) {
		size_t k = i;
		double c[3] = { 0, 0, 0 };

		if (!contact[i]) {
			i++;
			continue;
		}
		while (k < m->n_frames && contact[k])
			k++;
		for (size_t g = i; g < k; g++)
			for (int a = 0; a < 3; a++)
				c[a] += p[g][a] / (k - i);
		for (size_t g = i; g < k; g++)
			worst = fmax(worst, dist3(p[g], c));
		i = k;
	}
	free(w), free(p);
	return worst;
}

/* Largest second difference of an angle channel (wraps by 360 taken out). */
static double max_d2(const struct mo_motion *m, int ch)
{
	double worst = 0;

	for (size_t f = 1; f + 1 < m->n_frames; f++)
		worst = fmax(worst, fabs(remainder(mo_frame(m, f + 1)[ch] - 2 * mo_frame(m, f)[ch] +
						   mo_frame(m, f - 1)[ch], 360.0)));
	return worst;
}

static void walk_case(const char *data_file, const char *sketch_file)
{
	struct mo_motion *data, *sketch, *back;
	int feet[4], n_feet;
	struct test_tex_case tc;
	struct tex_options o;
	struct tex_result *plain, *planted;
	struct tex_path_info info;
	bool *changed;
	char err[200];

	CHECK(mo_bvh_read(test_data_path(data_file), NULL, &data) == 0);
	CHECK(mo_bvh_read(test_data_path(sketch_file), NULL, &sketch) == 0);
	test_tex_case_init(&tc, sketch, data, "UpperLeg_L.Yrotation,LowerLeg_L.Yrotation",
			   "UpperArm_?.?rotation,LowerArm_?.?rotation",
			   "UpperLeg_?.?rotation,LowerLeg_?.?rotation,Foot_?.?rotation");
	tex_options_default(&o);
	o.paths = 2;
	CHECK(tex_run(&tc.pb, &o, &plain) == 0);
	o.plant_feet = "auto";
	CHECK(tex_run(&tc.pb, &o, &planted) == 0);
	CHECK(tex_result_count(planted) == tex_result_count(plain));

	n_feet = tex_find_feet(sketch, NULL, feet, 4, err, sizeof(err));
	CHECK(n_feet == 2);
	CHECK(!strcmp(sketch->joints[feet[0]].name, "Foot_L"));
	CHECK(!strcmp(sketch->joints[feet[1]].name, "Foot_R"));

	/* The channels the IK may touch: the hip and knee rotations of both legs. */
	changed = calloc(sketch->n_channels, sizeof(*changed));
	for (int i = 0; i < n_feet; i++) {
		int knee = sketch->joints[feet[i]].parent, hip = sketch->joints[knee].parent;

		for (int c = 0; c < sketch->n_channels; c++) {
			int j = mo_channel_joint(sketch, c);

			if ((j == knee || j == hip) && tex_channel_is_rotation(sketch, c))
				changed[c] = true;
		}
	}

	for (int r = 0; r < tex_result_count(planted); r++) {
		const struct mo_motion *a = tex_result_motion(plain, r);
		const struct mo_motion *b = tex_result_motion(planted, r);
		size_t len;
		char *text = mo_bvh_format(b, &len);
		struct mo_error perr;

		/* The file parses and keeps its shape. */
		CHECK(mo_bvh_parse((const uint8_t *)text, len, NULL, &back, &perr) == 0);
		free(text);
		CHECK(back->n_frames == sketch->n_frames && back->n_channels == sketch->n_channels);
		tex_result_info(planted, r, &info);
		CHECK(info.planted_feet == 2);

		bool *near = calloc(sketch->n_frames, sizeof(*near));
		double worst_before = 0, worst_after = 0;
		for (int i = 0; i < n_feet; i++) {
			bool *contact = malloc(sketch->n_frames * sizeof(*contact));
			size_t nc = tex_foot_contacts(sketch, 0, feet[i], &o.plant, contact);
			int knee = sketch->joints[feet[i]].parent;
			double leg = 0;
			struct mo_xform *w = malloc(sketch->n_joints * sizeof(*w));

			mo_fk(sketch, mo_frame(sketch, 0), w);
			leg = dist3(w[knee].t, w[sketch->joints[knee].parent].t) +
			      dist3(w[knee].t, w[feet[i]].t);
			free(w);
			/* A walk stands on each foot for a good part of its frames. */
			printf("%s %s: %zu of %zu frames in contact\n", sketch_file,
			       sketch->joints[feet[i]].name, nc, sketch->n_frames);
			CHECK(nc > sketch->n_frames / 10);
			double before = drift(a, feet[i], contact), after = drift(back, feet[i], contact);
			printf("  drift during contacts %.3f -> %.3f (leg %.1f)\n", before, after, leg);
			/* The IK is exact where the target is in reach; where the hip has moved too
			 * far the leg stops just short of straight: allow 1% of the leg. */
			CHECK(after < 0.02 * leg);
			CHECK(before > 5 * after);
			worst_before = fmax(worst_before, before);
			worst_after = fmax(worst_after, after);
			for (size_t f = 0; f < sketch->n_frames; f++)
				for (int d = -o.plant.blend; d <= o.plant.blend; d++)
					if ((long)f + d >= 0 && f + d < sketch->n_frames && contact[f + d])
						near[f] = true;
			free(contact);
		}
		/* The engine's own account agrees (it measures before writing: 6 decimals). */
		CHECK_NEAR(info.plant.drift_before, worst_before, 1e-9);
		CHECK_NEAR(info.plant.drift_after, worst_after, 1e-3);

		/* Nothing else moved: other channels bit for bit, and the legs away from
		 * contacts and their fades. */
		for (size_t f = 0; f < sketch->n_frames; f++)
			for (int c = 0; c < sketch->n_channels; c++)
				if (!changed[c] || !near[f])
					CHECK(mo_frame(a, f)[c] == mo_frame(b, f)[c]);
		/* No glitch: the legs' roughest step stays of the order of the unplanted
		 * result's (the IK follows the hip's own motion, the fades are smooth). */
		for (int c = 0; c < sketch->n_channels; c++) {
			if (!changed[c])
				continue;
			double d2a = max_d2(a, c), d2b = max_d2(b, c), d2d = max_d2(data, tc.map[c]);

			printf("  channel %d: max second difference %.2f -> %.2f deg (data %.2f)\n", c,
			       d2a, d2b, d2d);
			CHECK(d2b <= 1.5 * fmax(d2a, d2d));
		}
		free(near);
		mo_motion_destroy(back);
	}
	tex_result_destroy(plain);
	tex_result_destroy(planted);
	mo_motion_destroy(data);
	mo_motion_destroy(sketch);
	test_tex_case_free(&tc);
	free(changed);
}

static void errors(void)
{
	struct mo_motion *m;
	int feet[4];
	char err[200];

	CHECK(mo_bvh_read(test_data_path("bvh/bandai1_walk_happy_001.bvh"), NULL, &m) == 0);
	CHECK(tex_find_feet(m, "Nope_*", feet, 4, err, sizeof(err)) == -EINVAL);
	CHECK(strstr(err, "Nope_*") != NULL);
	/* Hips: its parent is the root, its grandparent does not exist. */
	CHECK(tex_find_feet(m, "Hips", feet, 4, err, sizeof(err)) == -EINVAL);
	CHECK(strstr(err, "Hips") != NULL);
	CHECK(tex_find_feet(m, "Foot_?", feet, 4, err, sizeof(err)) == 2);
	mo_motion_destroy(m);

	/* CMU names: LeftAnkle / LeftFoot, not the toes. */
	CHECK(mo_bvh_read(test_data_path("bvh/cmu_131_01_mj_start-walk-stop.bvh"), NULL, &m) == 0);
	CHECK(tex_find_feet(m, NULL, feet, 4, err, sizeof(err)) == 2);
	CHECK(!strcmp(m->joints[feet[0]].name, "LeftAnkle"));
	mo_motion_destroy(m);
	CHECK(mo_bvh_read(test_data_path("bvh/cmu_07_01_walk.bvh"), NULL, &m) == 0);
	CHECK(tex_find_feet(m, "auto", feet, 4, err, sizeof(err)) == 2);
	CHECK(!strcmp(m->joints[feet[1]].name, "RightFoot"));
	mo_motion_destroy(m);
}

int main(void)
{
	errors();
	walk_case("bvh/bandai1_walk_normal_001.bvh", "bvh/bandai1_walk_sad_001.bvh");
	walk_case("bvh/bandai1_walk_normal_001.bvh", "bvh/bandai1_walk_proud_001.bvh");
	return 0;
}
