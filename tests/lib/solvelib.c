/* SPDX-License-Identifier: MIT */
/* solvelib: the skeleton_solve tests' rendered hop figure (see solvelib.h). */
#include "tests/lib/solvelib.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "skeleton_solve/body_setup.h"

void test_hop_create(struct test_hop *h, int n, size_t first, unsigned scale)
{
	const char *root = getenv("MOCAP_ROOT");
	char bvh[1024], shape[1024], truth_path[1024];
	struct rnd_truth *truth;

	memset(h, 0, sizeof(*h));
	CHECK(n >= 1 && n <= TEST_HOP_MAX_FRAMES && scale >= 1);
	snprintf(bvh, sizeof(bvh), "%s/tests/fixtures/planar_hop.bvh", root ? root : ".");
	snprintf(shape, sizeof(shape), "%s/tests/fixtures/planar_hop.shape", root ? root : ".");
	snprintf(truth_path, sizeof(truth_path), "%s/tests/fixtures/planar_hop_320x240.truth.json",
		 root ? root : ".");
	CHECK(mo_bvh_read(bvh, NULL, &h->m) == 0);
	CHECK(rnd_truth_read(truth_path, &truth) == 0);
	CHECK(truth->camera.width == 320 && truth->camera.height == 240);
	h->rcam = truth->camera;
	rnd_truth_destroy(truth);
	h->w = h->rcam.width * scale;
	h->h = h->rcam.height * scale;
	h->rcam.width = h->w;
	h->rcam.height = h->h;
	h->rcam.scale_px *= scale;
	h->rcam.cx = (h->rcam.cx + 0.5) * scale - 0.5;
	h->rcam.cy = (h->rcam.cy + 0.5) * scale - 0.5;
	rnd_camera_scaled_ortho(&h->rcam, h->rcam.pos, h->cam.r, h->cam.t, &h->cam.scale); /* exact */
	h->cam.cx = h->rcam.cx;
	h->cam.cy = h->rcam.cy;

	CHECK(rnd_body_create(h->m, 0, shape, &h->rb) == 0);
	rnd_look_default(&h->look);
	h->look.texture = RND_TEX_NOISE;
	h->look.contrast = 0.6;
	h->look.seed = 3;
	CHECK(rnd_renderer_create(h->rb, &h->look, h->w, h->h, &h->rr) == 0);

	int nj = h->m->n_joints;
	struct mo_xform *world = calloc((size_t)nj, sizeof(*world));
	h->first = first;
	h->n = n;
	for (int f = 0; f < n; f++) {
		struct rnd_sample smp = { .world = world };
		struct rnd_exposure ex = { .gain = 1, .frame_key = (uint64_t)f };
		h->img[f] = calloc((size_t)h->w * h->h, 1);
		mo_fk(h->m, mo_frame(h->m, first + (size_t)f), world);
		rnd_render_image(h->rr, &h->rcam, &smp, 1, &ex, h->img[f]);
		h->fr[f] = (struct frame){ .luma = h->img[f], .width = h->w, .height = h->h, .stride = h->w };
		h->fp[f] = &h->fr[f];
	}
	free(world);

	h->prior = mo_motion_clone(h->m);
	for (int k = 1, s = 0; k < nj; k++) {
		if (h->prior->joints[k].end_site)
			continue;
		double f = (s++ & 1) ? 0.8 : 1.2;
		for (int i = 0; i < 3; i++)
			h->prior->joints[k].offset[i] *= f;
	}
	CHECK(rnd_body_create(h->prior, first, shape, &h->prior_body) == 0);
	h->n_caps = h->prior_body->n_segments;
	h->caps = calloc((size_t)h->n_caps, sizeof(*h->caps));
	body_capsules(h->prior_body, 1, h->caps, h->n_caps);
}

void test_hop_destroy(struct test_hop *h)
{
	for (int f = 0; f < TEST_HOP_MAX_FRAMES; f++)
		free(h->img[f]);
	free(h->caps);
	rnd_body_destroy(h->prior_body);
	rnd_renderer_destroy(h->rr);
	rnd_body_destroy(h->rb);
	mo_motion_destroy(h->prior);
	mo_motion_destroy(h->m);
	memset(h, 0, sizeof(*h));
}
