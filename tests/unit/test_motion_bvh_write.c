/* SPDX-License-Identifier: MIT */
/* BVH writer: read -> write -> read keeps every real file (hierarchy exactly, values
 * within 1e-6), and the safe form holds for awkward in-memory skeletons. */
#include "motion/motion.h"

#include <errno.h>
#include <string.h>
#include <sys/stat.h>

#include "common/file.h"
#include "tests/check.h"

static const char *const real_files[] = {
	"bandai1_dance-short_normal_001.bvh", "bandai1_run_normal_001.bvh",
	"bandai1_walk_sad_001.bvh", "cmu-ccrig_005_02_dance-expressive-arms-pirouette.bvh",
	"cmu-ccrig_007_01_walk.bvh", "cmu_05_02_dance-expressive-arms-pirouette.bvh",
	"cmu_07_01_walk.bvh", "cmu_08_01_walk.bvh", "cmu_131_01_mj_start-walk-stop.bvh",
	"cmu_131_02_mj_start-walk-stop.bvh",
};

static struct mo_motion *reparse(const struct mo_motion *m)
{
	size_t len;
	char *text = mo_bvh_format(m, &len);
	struct mo_motion *back = NULL;
	struct mo_error e;

	CHECK(text);
	if (mo_bvh_parse((const uint8_t *)text, len, NULL, &back, &e) != 0) {
		fprintf(stderr, "written BVH does not parse: line %d: %s\n", e.line, e.msg);
		CHECK(0);
	}
	free(text);
	return back;
}

static void check_round_trip(const char *file)
{
	char rel[256];
	struct mo_motion *m, *back;
	double max_err = 0;

	snprintf(rel, sizeof(rel), "bvh/%s", file);
	CHECK(mo_bvh_read(test_data_path(rel), NULL, &m) == 0);
	back = reparse(m);
	/* These files already have one root, three rotations per joint and End Sites on
	 * every leaf, so the hierarchy must come back exactly. */
	CHECK(back->n_joints == m->n_joints && back->n_channels == m->n_channels);
	CHECK(back->n_frames == m->n_frames && back->frame_time == m->frame_time);
	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *a = &m->joints[i], *b = &back->joints[i];

		CHECK(!strcmp(a->name, b->name) && a->parent == b->parent);
		CHECK(a->end_site == b->end_site && a->n_channels == b->n_channels);
		CHECK(!memcmp(a->channels, b->channels, (size_t)a->n_channels));
		for (int k = 0; k < 3; k++) {
			bool positioned = false;

			for (int c = 0; c < a->n_channels; c++)
				positioned |= a->channels[c] == (uint8_t)k;
			/* An axis with a position channel is written as OFFSET 0 so that
			 * replace and add readers agree; the channel carries the value. */
			CHECK_NEAR(b->offset[k], positioned ? 0 : a->offset[k], 1e-10);
		}
	}
	for (size_t i = 0; i < m->n_frames * (size_t)m->n_channels; i++) {
		double d = fabs(m->values[i] - back->values[i]);

		max_err = d > max_err ? d : max_err;
	}
	/* 6 decimals: at most half a unit in the 6th place, plus binary rounding. */
	CHECK(max_err <= 5.0000001e-7);
	mo_motion_destroy(back);
	mo_motion_destroy(m);
}

/* Two roots, a joint with two rotation channels and positions after rotations, a leaf
 * without an End Site, a name with a space, a duplicate after sanitising. */
static void check_safe_form(void)
{
	struct mo_motion *m = mo_motion_create();
	const double zero[3] = { 0, 0, 0 }, off[3] = { 1, 2, 3 };
	const uint8_t rot2_pos[] = { MO_ZROT, MO_XROT, MO_YPOS };
	const uint8_t rot3[] = { MO_YROT, MO_XROT, MO_ZROT };
	struct mo_motion *back;
	char *text;
	int a, b;

	a = mo_motion_add_joint(m, "Body Root", -1, zero, rot3, 3, false);
	b = mo_motion_add_joint(m, "Arm", a, off, rot2_pos, 3, false);
	(void)b;
	mo_motion_add_joint(m, "Body_Root", -1, off, rot3, 3, false);
	mo_motion_set_frames(m, 2);
	for (int c = 0; c < m->n_channels; c++) {
		mo_frame(m, 0)[c] = c + 0.25;
		mo_frame(m, 1)[c] = -c - 1e-7;
	}
	text = mo_bvh_format(m, NULL);
	CHECK(text);
	CHECK(strstr(text, "HIERARCHY\nROOT Root\n{\n\tOFFSET 0 0 0\n\tCHANNELS 0\n"));
	CHECK(strstr(text, "\tJOINT Body_Root\n"));
	CHECK(strstr(text, "\tJOINT Body_Root_2\n"));
	/* positions first, offset zeroed on Y, the missing Y rotation padded */
	CHECK(strstr(text, "\t\tJOINT Arm\n\t\t{\n\t\t\tOFFSET 1 0 3\n"
			   "\t\t\tCHANNELS 4 Yposition Zrotation Xrotation Yrotation\n"
			   "\t\t\tEnd Site\n"));
	CHECK(strstr(text, "MOTION\nFrames: 2\nFrame Time: 0.0333333333\n"));
	back = reparse(m);
	CHECK(back->n_channels == m->n_channels + 1);
	/* Arm's values follow the written order: Ypos, Zrot, Xrot, pad */
	{
		int arm = mo_find_joint(back, "Arm");
		const double *f = mo_frame(back, 0) + back->joints[arm].first_channel;

		CHECK(f[0] == 5.25 && f[1] == 3.25 && f[2] == 4.25 && f[3] == 0);
	}
	CHECK(!strcmp(back->joints[back->n_joints - 1].name, "Body_Root_2_End"));
	free(text);
	mo_motion_destroy(back);
	/* NaN cannot be written, and nothing is left behind. */
	{
		char path[4096];
		struct stat st;

		mo_frame(m, 1)[2] = NAN;
		snprintf(path, sizeof(path), "%s/nan.bvh", test_tmpdir());
		CHECK(mo_bvh_write(m, path) == -EINVAL);
		CHECK(stat(path, &st) != 0);
	}
	mo_motion_destroy(m);
}

/* Numbers near the formatter's edges come back within the contract. */
static void check_numbers(void)
{
	static const double vals[] = { 0, -0.0, 1e-7, -4.9999e-7, 5e-7, 0.1, -0.5, 123456.789012345,
				       -999999.9999999, 1e9 + 0.5, -3e12, 1.5e20, -2.5e-300, 179.9999996 };
	struct mo_motion *m = mo_motion_create(), *back;
	const uint8_t ch[] = { MO_XPOS };
	const double zero[3] = { 0, 0, 0 };
	size_t n = sizeof(vals) / sizeof(vals[0]);

	mo_motion_add_joint(m, "J", -1, zero, ch, 1, false);
	mo_motion_set_frames(m, n);
	for (size_t i = 0; i < n; i++)
		mo_frame(m, i)[0] = vals[i];
	back = reparse(m);
	for (size_t i = 0; i < n; i++) {
		double tol = fabs(vals[i]) < 1e9 ? 5.0000001e-7 : fabs(vals[i]) * 1e-10;

		CHECK_NEAR(mo_frame(back, i)[0], vals[i], tol);
	}
	mo_motion_destroy(back);
	mo_motion_destroy(m);
}

int main(void)
{
	check_numbers();
	check_safe_form();
	for (size_t i = 0; i < sizeof(real_files) / sizeof(real_files[0]); i++)
		check_round_trip(real_files[i]);
	return 0;
}
