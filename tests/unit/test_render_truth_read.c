/* SPDX-License-Identifier: MIT */
/* test_render_truth_read: truth files read back agree with what was written and with
 * their own camera; damaged files are refused with a message, never crash. */
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/file.h"
#include "tests/check.h"

/* Writes a truth for a two-joint swinging bar and reads it back. */
static void test_round_trip(enum rnd_projection proj)
{
	static const uint8_t six[6] = {MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_XROT, MO_YROT};
	struct mo_motion *m = mo_motion_create();
	double zero[3] = {0, 0, 0}, end[3] = {3, 0, 0};
	struct rnd_body *body;
	struct rnd_camera cam = {.proj = proj, .width = 120, .height = 90, .focal_px = 100};
	struct rnd_truth *t;
	struct mo_xform world[2];
	struct rnd_truth_info info = {.source = "bar \"q\".bvh",
				      .video = "bar.y4m",
				      .fps_num = 30,
				      .fps_den = 1,
				      .frame_time = 1.0 / 30,
				      .n_frames = 5};
	double lo[3], hi[3];
	char path[600];
	FILE *fp;

	mo_motion_add_joint(m, "Rod", -1, zero, six, 6, false);
	mo_motion_add_joint(m, "Rod_End", 0, end, NULL, 0, true);
	mo_motion_set_frames(m, 5);
	m->frame_time = 1.0 / 30;
	for (size_t f = 0; f < 5; f++) {
		mo_frame(m, f)[0] = 0.5 * f - 1;
		mo_frame(m, f)[3] = 20.0 * f;
		mo_frame(m, f)[5] = 7.5;
	}
	CHECK(rnd_body_create(m, 0, NULL, &body) == 0);
	rnd_body_bounds(body, m, 0, 5, 1, lo, hi);
	rnd_camera_frame_box(&cam, 25, 10, lo, hi, 0.1);
	snprintf(path, sizeof(path), "%s/t.json", test_tmpdir());
	fp = fopen(path, "w");
	CHECK(fp);
	rnd_truth_begin(fp, &info, m, body, &cam);
	for (size_t f = 0; f < 5; f++) {
		mo_fk(m, mo_frame(m, f), world);
		rnd_truth_frame(fp, m, body, &cam, world, f, f, f * m->frame_time, f == 0);
	}
	rnd_truth_end(fp);
	CHECK(fclose(fp) == 0);

	CHECK(rnd_truth_read(path, &t) == 0);
	CHECK(t->camera.proj == proj && t->camera.width == 120 && t->camera.height == 90);
	/* R, position, focal/scale and principal point are written with 15 digits. */
	for (int i = 0; i < 9; i++)
		CHECK_NEAR(t->camera.r[i], cam.r[i], 1e-14);
	for (int i = 0; i < 3; i++)
		CHECK_NEAR(t->camera.pos[i], cam.pos[i], 1e-13 * fabs(cam.pos[i]) + 1e-14);
	CHECK_NEAR(proj == RND_PERSP ? t->camera.focal_px : t->camera.scale_px,
		   proj == RND_PERSP ? cam.focal_px : cam.scale_px, 1e-12);
	CHECK(t->n_joints == 2 && t->parent[0] == -1 && t->parent[1] == 0);
	CHECK(!strcmp(t->names[0], "Rod") && !strcmp(t->names[1], "Rod_End"));
	CHECK(t->n_frames == 5 && t->n_channels == 6);
	CHECK_NEAR(t->frame_time, 1.0 / 30, 1e-15);
	for (size_t f = 0; f < 5; f++) {
		mo_fk(m, mo_frame(m, f), world);
		CHECK(t->source_frame[f] == f);
		for (int c = 0; c < 6; c++)
			CHECK_NEAR(t->channels[f * 6 + c], mo_frame(m, f)[c], 1e-5);
		for (int j = 0; j < 2; j++) {
			double uv[2];

			CHECK(rnd_project(&cam, world[j].t, uv, NULL));
			/* uv has 4 decimals, xyz 6 significant digits. */
			CHECK_NEAR(t->uv[(f * 2 + j) * 2], uv[0], 5e-5);
			CHECK_NEAR(t->uv[(f * 2 + j) * 2 + 1], uv[1], 5e-5);
			for (int k = 0; k < 3; k++)
				CHECK_NEAR(t->xyz[(f * 2 + j) * 3 + k], world[j].t[k],
					   1e-5 * (1 + fabs(world[j].t[k])));
			CHECK(t->visible[f * 2 + j] == rnd_joint_visible(body, &cam, world, j));
		}
	}
	rnd_truth_destroy(t);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
}

/* The committed fixtures: their uv is their xyz through their own camera. */
static void test_fixtures(void)
{
	static const char *const names[] = {"walk_cmu07_320x240", "dance_cmu05_320x240",
					    "planar_hop_320x240"};
	const char *root = getenv("MOCAP_ROOT");

	for (int k = 0; k < 3; k++) {
		char path[1024];
		struct rnd_truth *t;
		double worst = 0;

		snprintf(path, sizeof(path), "%s/tests/fixtures/%s.truth.json", root ? root : ".",
			 names[k]);
		CHECK(rnd_truth_read(path, &t) == 0);
		CHECK(t->n_frames >= 60 && t->n_joints >= 14);
		for (size_t f = 0; f < t->n_frames; f++)
			for (int j = 0; j < t->n_joints; j++) {
				double uv[2];
				const double *x =
				    t->xyz + (f * (size_t)t->n_joints + (size_t)j) * 3;
				const double *u = t->uv + (f * (size_t)t->n_joints + (size_t)j) * 2;

				CHECK(rnd_project(&t->camera, x, uv, NULL));
				worst = fmax(worst, fmax(fabs(uv[0] - u[0]), fabs(uv[1] - u[1])));
			}
		/* xyz has 6 significant digits: 5e-6 relative of ~100 units at ~1.5 px/unit
		 * (planar) or ~30 units at ~6 px/unit (CMU); 2e-3 px covers both. */
		CHECK(worst < 2e-3);
		rnd_truth_destroy(t);
	}
}

/* Every prefix of a real truth file is refused cleanly (ASan checks the memory); so
 * are a few broken shapes. */
static void test_damaged(void)
{
	const char *root = getenv("MOCAP_ROOT");
	char path[1024], err[200];
	uint8_t *data;
	size_t len;
	struct rnd_truth *t;
	static const char *const bad[] = {
	    "",
	    "{",
	    "[1,2",
	    "{\"format\":\"other\",\"version\":1}",
	    "{\"a\":tru}",
	    "{\"format\":\"mocap-render-truth\",\"version\":2}",
	    "\"unterminated",
	    "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[1]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]",
	    "{\"format\":\"mocap-render-truth\",\"version\":1} x",
	};

	for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
		err[0] = 0;
		CHECK(rnd_truth_parse((const uint8_t *)bad[i], strlen(bad[i]), &t, err,
				      sizeof(err)) < 0);
		CHECK(!t && err[0]);
	}
	snprintf(path, sizeof(path), "%s/tests/fixtures/planar_hop_320x240.truth.json",
		 root ? root : ".");
	CHECK(file_read_all(path, &data, &len) == 0);
	/* Every length up to 16 bytes, then steps of a 16th: cuts everywhere, quickly. */
	for (size_t n = 0; n < len; n += 1 + n / 16) {
		CHECK(rnd_truth_parse(data, n, &t, err, sizeof(err)) < 0);
		CHECK(!t);
	}
	CHECK(rnd_truth_parse(data, len, &t, err, sizeof(err)) == 0);
	rnd_truth_destroy(t);
	free(data);
}

int main(void)
{
	test_round_trip(RND_ORTHO);
	test_round_trip(RND_PERSP);
	test_fixtures();
	test_damaged();
	return 0;
}
