/* SPDX-License-Identifier: MIT */
/* test_render_truth: on real mocap (CMU, Bandai, Character Creator rigs) the rendered
 * segments are where the ground truth says (each one's silhouette centres on its
 * projected bone, and occlusion only removes pixels of it), and the visibility flags
 * of the truth agree with the z-buffer. */
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

struct stats {
	int limbs_checked;
	int joints_checked, joints_visible;
};

static bool touches(const struct rnd_segment *s, int joint)
{
	return s->joint == joint || s->child == joint;
}

static void check_file(const char *rel, size_t first, size_t step, enum rnd_projection proj,
		       double az, struct stats *st)
{
	struct mo_motion *m;
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_look look;
	struct rnd_camera cam = {.proj = proj, .width = 320, .height = 240, .focal_px = 290};
	struct mo_xform *world;
	double lo[3], hi[3];
	uint8_t *labels = malloc(320 * 240);
	float *depth = malloc(320 * 240 * sizeof(float));
	struct rnd_body solo;
	struct rnd_renderer *r_solo;
	uint8_t *solo_labels = malloc(320 * 240);

	CHECK(mo_bvh_read(test_data_path(rel), NULL, &m) == 0);
	CHECK(rnd_body_create(m, first, NULL, &body) == 0);
	/* Every rig gets a body: at least legs, arms, torso and a head (Bandai's head End
	 * Site sits on the head joint and CC's head has only face bones: both get a cap). */
	CHECK(body->n_segments >= 14);
	{
		int heads = 0, thighs = 0, forearms = 0;

		for (int s = 0; s < body->n_segments; s++) {
			heads += !strcmp(body->seg[s].part, "head");
			thighs += !strcmp(body->seg[s].part, "thigh");
			forearms += !strcmp(body->seg[s].part, "forearm");
		}
		CHECK(heads == 1 && thighs == 2 && forearms == 2);
	}
	rnd_look_default(&look);
	CHECK(rnd_renderer_create(body, &look, 320, 240, &r) == 0);
	solo = *body;
	solo.n_segments = 1;
	CHECK(rnd_renderer_create(&solo, &look, 320, 240, &r_solo) == 0);
	rnd_body_bounds(body, m, first, m->n_frames, 1, lo, hi);
	rnd_camera_frame_box(&cam, az, 10, lo, hi, 0.05);
	world = calloc((size_t)m->n_joints, sizeof(*world));

	for (size_t f = first; f < m->n_frames; f += step) {
		mo_fk(m, mo_frame(m, f), world);
		rnd_render_labels(r, &cam, world, labels, NULL);
		/* Each segment drawn alone: its silhouette centres on the projected bone
		 * midpoint (orthographic: by symmetry, to the pixel lattice; perspective: the
		 * near end looks larger, within 1 px here), and in the whole body its pixels
		 * are a subset of that silhouette (occlusion only removes pixels). Wrong truth
		 * (a mirrored, shifted or swapped limb, a wrong camera model) fails both. */
		for (int s = 0; s < body->n_segments; s++) {
			const struct rnd_segment *sg = &body->seg[s];
			double a[3], b[3], mid[3], ua[2], ub[2], um[2], rad_px, len_px, d, tol;
			double su = 0, sv = 0, n = 0;

			if (sg->child < 0)
				continue;
			rnd_segment_world(sg, world, a, b);
			for (int i = 0; i < 3; i++)
				mid[i] = 0.5 * (a[i] + b[i]);
			CHECK(rnd_project(&cam, a, ua, NULL) && rnd_project(&cam, b, ub, NULL));
			CHECK(rnd_project(&cam, mid, um, &d));
			len_px = hypot(ub[0] - ua[0], ub[1] - ua[1]);
			rad_px = sg->radius * (proj == RND_ORTHO ? cam.scale_px : cam.focal_px / d);
			solo.seg = (struct rnd_segment *)sg;
			rnd_render_labels(r_solo, &cam, world, solo_labels, NULL);
			for (int y = 0; y < 240; y++)
				for (int x = 0; x < 320; x++) {
					int in = solo_labels[y * 320 + x] != 0;

					CHECK(labels[y * 320 + x] != s + 1 || in);
					if (in) {
						su += x;
						sv += y;
						n++;
					}
				}
			/* The silhouette must be whole in the image and a few pixels big. */
			if (n < 30 || fmin(ua[0], ub[0]) - rad_px < 1 ||
			    fmax(ua[0], ub[0]) + rad_px > 318 || fmin(ua[1], ub[1]) - rad_px < 1 ||
			    fmax(ua[1], ub[1]) + rad_px > 238)
				continue;
			/* Pixel lattice: the about P boundary pixels (P = perimeter in px) are each
			 * in or out by less than a pixel's area, moving the centroid by under
			 * P / n px; 0.35 px at least. Perspective: the nearer end is drawn larger,
			 * which pulls the centroid towards it by about len * (za - zb) / (za + zb)
			 * (first order in the depth difference). */
			tol = fmax(0.35, (2 * len_px + 2 * M_PI * rad_px) / n);
			if (proj == RND_PERSP) {
				double za, zb;

				rnd_project(&cam, a, ua, &za);
				rnd_project(&cam, b, ub, &zb);
				tol += len_px * fabs(za - zb) / (za + zb) + rad_px * sg->radius / d;
			}
			CHECK_NEAR(su / n, um[0], tol);
			CHECK_NEAR(sv / n, um[1], tol);
			st->limbs_checked++;
		}
		/* The visibility flag agrees with the z-buffer: shift the principal point so
		 * the joint falls exactly on a pixel centre (its ray is then that pixel's
		 * ray), render labels and depth, and read the flag off them: visible if the
		 * nearest surface there belongs to a segment touching the joint, lies behind
		 * the joint, or there is none. Every other frame: it renders once a joint. */
		if ((f - first) % (2 * step))
			continue;
		for (int j = 0; j < m->n_joints; j++) {
			struct rnd_camera c2 = cam;
			double uv[2], o[3], d[3], w[3], tj;
			int x, y, l;
			bool expect, vis = rnd_joint_visible(body, &cam, world, j);

			CHECK(rnd_project(&cam, world[j].t, uv, NULL));
			if (!(uv[0] >= -0.5 && uv[0] < 319.5 && uv[1] >= -0.5 && uv[1] < 239.5)) {
				CHECK(!vis);
				continue;
			}
			x = (int)lrint(uv[0]);
			y = (int)lrint(uv[1]);
			c2.cx += x - uv[0];
			c2.cy += y - uv[1];
			rnd_render_labels(r, &c2, world, labels, depth);
			rnd_pixel_ray(&c2, x, y, o, d);
			for (int i = 0; i < 3; i++)
				w[i] = world[j].t[i] - o[i];
			tj = w[0] * d[0] + w[1] * d[1] + w[2] * d[2];
			l = labels[y * 320 + x];
			expect =
			    l == 0 || depth[y * 320 + x] >= tj || touches(&body->seg[l - 1], j);
			if (!expect) {
				/* Surfaces that meet on this ray (two capsules from one joint with
				 * one radius, or crossing limbs) tie to the float precision of the
				 * depth buffer: either answer is right then. */
				for (int s = 0; s < body->n_segments; s++) {
					double a[3], b[3], t;

					if (!touches(&body->seg[s], j))
						continue;
					rnd_segment_world(&body->seg[s], world, a, b);
					t = rnd_ray_capsule(o, d, a, b, body->seg[s].radius);
					if (t > 0 && fabs(t - depth[y * 320 + x]) <= 1e-6 * t)
						expect = vis;
				}
			}
			CHECK(vis == expect);
			st->joints_checked++;
			st->joints_visible += vis;
		}
	}
	free(world);
	free(labels);
	free(depth);
	free(solo_labels);
	rnd_renderer_destroy(r_solo);
	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
}

int main(void)
{
	struct stats st = {0};

	/* CMU frame 0 is a reference T-pose: start at 1. */
	check_file("bvh/cmu_07_01_walk.bvh", 1, 20, RND_ORTHO, 0, &st);
	check_file("bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh", 1, 60, RND_PERSP, 40, &st);
	check_file("bvh/bandai1_walk_normal_001.bvh", 0, 15, RND_ORTHO, 90, &st);
	check_file("bvh/cmu-ccrig_007_01_walk.bvh", 0, 15, RND_PERSP, -30, &st);
	check_file("bvh/cmu_131_01_mj_start-walk-stop.bvh", 1, 80, RND_ORTHO, 20, &st);
	fprintf(stderr, "segments checked %d, joints checked %d, of them visible %d\n",
		st.limbs_checked, st.joints_checked, st.joints_visible);
	/* Enough evidence of both kinds, and occlusion did happen (the CC rig hides its
	 * face, finger and toe joints inside the head, hands and feet). */
	CHECK(st.limbs_checked > 300);
	CHECK(st.joints_checked > 300);
	CHECK(st.joints_visible < st.joints_checked && st.joints_visible > st.joints_checked / 4);
	return 0;
}
