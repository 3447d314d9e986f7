/* SPDX-License-Identifier: MIT */
/* BVH reader: every real file in ../shared/data/bvh, hand-made quirks, and every error
 * path with the line it must name. */
#include "motion/motion.h"

#include <errno.h>
#include <locale.h>
#include <string.h>

#include "common/file.h"
#include "tests/check.h"

/* From ../shared/data/README.md section 1.2 (counted there by other tools). */
static const struct {
	const char *file;
	int joints, end_sites, channels;
	size_t frames;
	double frame_time;
	const char *root;
} real_files[] = {
	{ "bandai1_dance-short_normal_001.bvh", 22, 5, 132, 1901, 0.0333333, "joint_Root" },
	{ "bandai1_run_normal_001.bvh", 22, 5, 132, 24, 0.0333333, "joint_Root" },
	{ "bandai1_walk_angry_001.bvh", 22, 5, 132, 143, 0.0333333, "joint_Root" },
	{ "bandai1_walk_childish_001.bvh", 22, 5, 132, 235, 0.0333333, "joint_Root" },
	{ "bandai1_walk_feminine_001.bvh", 22, 5, 132, 277, 0.0333333, "joint_Root" },
	{ "bandai1_walk_happy_001.bvh", 22, 5, 132, 213, 0.0333333, "joint_Root" },
	{ "bandai1_walk_masculinity_001.bvh", 22, 5, 132, 165, 0.0333333, "joint_Root" },
	{ "bandai1_walk_normal_001.bvh", 22, 5, 132, 195, 0.0333333, "joint_Root" },
	{ "bandai1_walk_old_001.bvh", 22, 5, 132, 285, 0.0333333, "joint_Root" },
	{ "bandai1_walk_proud_001.bvh", 22, 5, 132, 331, 0.0333333, "joint_Root" },
	{ "bandai1_walk_sad_001.bvh", 22, 5, 132, 347, 0.0333333, "joint_Root" },
	{ "bandai1_walk_tired_001.bvh", 22, 5, 132, 247, 0.0333333, "joint_Root" },
	{ "cmu-ccrig_005_02_dance-expressive-arms-pirouette.bvh", 100, 41, 303, 562, 0.016667, "CC_Base_Hip" },
	{ "cmu-ccrig_007_01_walk.bvh", 101, 41, 306, 157, 0.016667, "RL_BoneRoot" },
	{ "cmu_05_02_dance-expressive-arms-pirouette.bvh", 31, 7, 96, 1124, 0.0083333, "Hips" },
	{ "cmu_07_01_walk.bvh", 31, 7, 96, 317, 0.0083333, "Hips" },
	{ "cmu_08_01_walk.bvh", 31, 7, 96, 278, 0.0083333, "Hips" },
	{ "cmu_131_01_mj_start-walk-stop.bvh", 31, 7, 96, 994, 0.0083333, "Hips" },
	{ "cmu_131_02_mj_start-walk-stop.bvh", 31, 7, 96, 1247, 0.0083333, "Hips" },
};

/* An independent reading of the MOTION numbers: every token after "Frame Time:"'s line,
 * through strtod in the C locale. Both must give the same correctly rounded doubles. */
static void check_values_independently(const struct mo_motion *m, const char *text)
{
	const char *p = strstr(text, "Frame Time:");
	size_t i = 0;

	CHECK(p);
	p = strchr(p, '\n');
	CHECK(p);
	while (*p) {
		char *end;
		double v = strtod(p, &end);

		if (end == p) {
			CHECK(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n');
			p++;
			continue;
		}
		CHECK(i < m->n_frames * (size_t)m->n_channels);
		if (m->values[i] != v) {
			fprintf(stderr, "value %zu: ours %.17g, strtod %.17g\n", i, m->values[i], v);
			CHECK(0);
		}
		i++;
		p = end;
	}
	CHECK(i == m->n_frames * (size_t)m->n_channels);
}

static void check_real_files(void)
{
	for (size_t k = 0; k < sizeof(real_files) / sizeof(real_files[0]); k++) {
		char rel[256];
		const char *path;
		struct mo_motion *m;
		uint8_t *text;
		size_t len;
		int joints = 0, ends = 0;

		snprintf(rel, sizeof(rel), "bvh/%s", real_files[k].file);
		path = test_data_path(rel);
		CHECK(mo_bvh_read(path, NULL, &m) == 0);
		for (int i = 0; i < m->n_joints; i++) {
			joints += !m->joints[i].end_site;
			ends += m->joints[i].end_site;
			CHECK(m->joints[i].parent < i);
			CHECK(mo_find_joint(m, m->joints[i].name) == i); /* unique names */
		}
		if (joints != real_files[k].joints || ends != real_files[k].end_sites) {
			fprintf(stderr, "%s: %d joints %d end sites\n", path, joints, ends);
			CHECK(0);
		}
		CHECK(m->n_channels == real_files[k].channels);
		CHECK(m->n_frames == real_files[k].frames);
		CHECK(m->frame_time == real_files[k].frame_time);
		CHECK(!strcmp(m->joints[0].name, real_files[k].root));
		CHECK(file_read_all(path, &text, &len) == 0);
		check_values_independently(m, (const char *)text);
		free(text);
		mo_motion_destroy(m);
	}
}

/* Bandai's position channels replace the OFFSET: Spine Xposition equals its OFFSET x. */
static void check_bandai_positions(void)
{
	const char *path = test_data_path("bvh/bandai1_walk_normal_001.bvh");
	struct mo_motion *m;
	struct mo_bvh_options add = { .pos_mode = MO_POS_ADD };
	int spine;
	double v_replace, v_add;

	CHECK(mo_bvh_read(path, NULL, &m) == 0);
	spine = mo_find_joint(m, "Spine");
	CHECK(spine >= 0);
	CHECK(m->joints[spine].channels[0] == MO_XPOS);
	v_replace = mo_frame(m, 10)[m->joints[spine].first_channel];
	CHECK_NEAR(v_replace, m->joints[spine].offset[0], 1e-9);
	mo_motion_destroy(m);
	/* Reading as three.js does doubles the bone: value + offset. */
	CHECK(mo_bvh_read(path, &add, &m) == 0);
	v_add = mo_frame(m, 10)[m->joints[spine].first_channel];
	CHECK_NEAR(v_add, 2 * v_replace, 1e-9);
	mo_motion_destroy(m);
}

static struct mo_motion *parse_ok(const char *text)
{
	struct mo_motion *m = NULL;
	struct mo_error e;

	if (mo_bvh_parse((const uint8_t *)text, strlen(text), NULL, &m, &e) != 0) {
		fprintf(stderr, "unexpected error at line %d: %s\n", e.line, e.msg);
		CHECK(0);
	}
	return m;
}

static void check_quirks(void)
{
	/* CR-only, CRLF and LF mixed; tabs; trailing spaces; glued "Frames:2"; lower-case
	 * keywords; a name with a space; a brace on the name line; a leading-dot number;
	 * two roots; channels in odd orders; an End Site. */
	const char *text =
		"HIERARCHY\r\nROOT Hips\r{\n\tOFFSET 0 0 0 \r\n"
		"\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation  \n"
		"\tjoint Left Leg {\n\t\toffset 1 -2 .5\n\t\tchannels 2 Yrotation Xrotation\n"
		"\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -3 0\n\t\t}\n\t}\n}\n"
		"ROOT Prop\n{\nOFFSET 5 0 0\nCHANNELS 3 Xrotation Zposition Yrotation\n}\n"
		"MOTION\nFrames:2\nFrame Time: .0083333\n"
		"1 2 3 4 5 6 7 8 9 10 11\r\n"
		"\n"
		"-1e-05 -0.0000 +3 4. 5.5E+1 6 7 8 9 10 11   \n";
	struct mo_motion *m = parse_ok(text);

	CHECK(m->n_joints == 4);
	CHECK(!strcmp(m->joints[1].name, "Left Leg"));
	CHECK(!strcmp(m->joints[2].name, "Left Leg_End") && m->joints[2].end_site);
	CHECK(m->joints[2].parent == 1);
	CHECK(m->joints[3].parent == -1 && !strcmp(m->joints[3].name, "Prop"));
	CHECK(m->joints[1].n_channels == 2 && m->joints[1].channels[0] == MO_YROT);
	CHECK(m->joints[3].channels[1] == MO_ZPOS && m->joints[3].first_channel == 8);
	CHECK(m->joints[1].offset[2] == 0.5);
	CHECK(m->n_channels == 11 && m->n_frames == 2);
	CHECK(m->frame_time == 0.0083333);
	CHECK(mo_frame(m, 0)[10] == 11);
	CHECK(mo_frame(m, 1)[0] == -1e-05 && mo_frame(m, 1)[4] == 55 && mo_frame(m, 1)[3] == 4);
	mo_motion_destroy(m);

	/* Duplicate names are made unique rather than silently shadowed. */
	m = parse_ok("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\nJOINT A\n{\nOFFSET 0 0 0\n"
		     "CHANNELS 0\n}\n}\nMOTION\nFrames: 0\nFrame Time: 0.1\n");
	CHECK(!strcmp(m->joints[1].name, "A_2") && m->n_frames == 0);
	mo_motion_destroy(m);
}

static const char *const good_head =
	"HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
	"MOTION\nFrames: 2\nFrame Time: 0.04\n";

struct bad_case {
	const char *text;
	int line;
	const char *words;
};

static void check_errors(void)
{
	char buf[1024];
	static const struct bad_case cases[] = {
		{ "", 1, "expected 'HIERARCHY'" },
		{ "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0\n\tCHANNELS 3", 5, "OFFSET value" },
		{ "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Zrotation Xrotation Wrotation\n",
		  5, "unknown channel 'Wrotation'" },
		{ "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 7 Zrotation\n", 5, "channel count" },
		{ "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 2 Zrotation Zrotation\n", 5, "twice" },
		{ "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 nan 0\n", 4, "'nan'" },
		{ "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 0\nMOTION\n", 6, "missing '}'" },
		{ "HIERARCHY\nROOT\n{\n", 2, "has no name" },
		{ "HIERARCHY\nJOINT A\n{\n", 2, "outside any ROOT" },
		{ "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 0 0 0\nJOINT B\n", 9,
		  "End Site cannot have children" },
		{ "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\n}\n", 7, "without a matching" },
		{ "HIERARCHY\nMOTION\n", 2, "before any ROOT" },
		{ "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: -1\n", 8, "whole number" },
		{ "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 1\nFrame Time: 0\n", 9,
		  "positive" },
		{ "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\nMOTION\nFrames: 1\nFrame Rate: 3\n", 9,
		  "Frame Time:" },
	};
	/* Frame lines: the header above is 9 lines, so frame 0 is line 10. */
	static const struct bad_case frame_cases[] = {
		{ "1 2 3\n4 5\n", 11, "frame 1 has 2 values, expected 3" },
		{ "1 2 3 4\n4 5 6\n", 10, "frame 0 has 4 values, expected 3" },
		{ "1 2 3\n", 11, "only 1 frame lines follow" },
		{ "1 2 3\n4 5 6\n7 8 9\n", 12, "more frame lines" },
		{ "1 2 3\n4 inf 6\n", 11, "'inf'" },
		{ "1 2 3\n4 1e999 6\n", 11, "'1e999'" },
		{ "1 2 3\n4 0x10 6\n", 11, "'0x10'" },
		{ "1 2 3\n4 5,5 6\n", 11, "'5,5'" },
		{ "1 2 3\n4 NaN 6\n", 11, "'NaN'" },
	};

	for (size_t k = 0; k < sizeof(cases) / sizeof(cases[0]) + sizeof(frame_cases) / sizeof(frame_cases[0]); k++) {
		const struct bad_case *c;
		struct mo_motion *m = NULL;
		struct mo_error e;

		if (k < sizeof(cases) / sizeof(cases[0])) {
			c = &cases[k];
			snprintf(buf, sizeof(buf), "%s", c->text);
		} else {
			c = &frame_cases[k - sizeof(cases) / sizeof(cases[0])];
			snprintf(buf, sizeof(buf), "%s%s", good_head, c->text);
		}
		if (mo_bvh_parse((const uint8_t *)buf, strlen(buf), NULL, &m, &e) != -EINVAL) {
			fprintf(stderr, "case %zu parsed but should not have\n", k);
			CHECK(0);
		}
		CHECK(m == NULL);
		if (e.line != c->line || !strstr(e.msg, c->words)) {
			fprintf(stderr, "case %zu: got line %d '%s', want line %d '%s'\n", k, e.line, e.msg,
				c->line, c->words);
			CHECK(0);
		}
	}
	/* A truncated MOTION section is kept only on request. */
	{
		struct mo_bvh_options opt = { .allow_truncated = true };
		struct mo_motion *m = NULL;
		struct mo_error e;

		snprintf(buf, sizeof(buf), "%s1 2 3\n", good_head);
		CHECK(mo_bvh_parse((const uint8_t *)buf, strlen(buf), &opt, &m, &e) == 0);
		CHECK(m->n_frames == 1 && mo_frame(m, 0)[2] == 3);
		mo_motion_destroy(m);
	}
}

/* The reader must not depend on the process locale (a German desktop uses ','). */
static void check_locale(void)
{
	static const char *const locales[] = { "de_DE.UTF-8", "de_DE.utf8", "fr_FR.UTF-8", "ru_RU.UTF-8" };
	struct mo_motion *m;
	char buf[512];

	for (size_t i = 0; i < sizeof(locales) / sizeof(locales[0]); i++) {
		if (!setlocale(LC_NUMERIC, locales[i]))
			continue;
		snprintf(buf, sizeof(buf), "%s0.5 1.25 1234567.1234567890123\n2 3 4\n", good_head);
		m = parse_ok(buf);
		CHECK(mo_frame(m, 0)[0] == 0.5 && mo_frame(m, 0)[1] == 1.25);
		CHECK(mo_frame(m, 0)[2] == 1234567.1234567890123);
		mo_motion_destroy(m);
		setlocale(LC_NUMERIC, "C");
		return;
	}
	fprintf(stderr, "note: no comma-decimal locale installed; locale case not exercised\n");
}

int main(void)
{
	check_quirks();
	check_errors();
	check_locale();
	check_bandai_positions();
	check_real_files();
	return 0;
}
