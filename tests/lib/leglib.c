/* SPDX-License-Identifier: MIT */
/* leglib: the tracker tests' rendered leg and its camera (see leglib.h). */
#include "tests/lib/leglib.h"

#include <string.h>

#include "tests/check.h"

struct mo_motion *test_leg_skeleton(bool hips_position, size_t n_frames)
{
	static const uint8_t pos_xyz[3] = { MO_XPOS, MO_YPOS, MO_ZPOS };
	static const uint8_t rot_zxy[3] = { MO_ZROT, MO_XROT, MO_YROT };
	static const uint8_t rot_x[1] = { MO_XROT };
	struct mo_motion *m = mo_motion_create();
	double o0[3] = { 0, 0, 0 }, hip[3] = { 1.0, -2.0, 0 }, thigh[3] = { 0, -8.0, 0 };
	double shin[3] = { 0, -7.5, 0 };
	int h = mo_motion_add_joint(m, "Hips", -1, o0, hips_position ? pos_xyz : NULL,
				    hips_position ? 3 : 0, false);
	int u = mo_motion_add_joint(m, "LeftUpLeg", h, hip, rot_zxy, 3, false);
	int l = mo_motion_add_joint(m, "LeftLeg", u, thigh, rot_x, 1, false);

	mo_motion_add_joint(m, "LeftFoot", l, shin, NULL, 0, true);
	mo_motion_set_frames(m, n_frames);
	return m;
}

void test_leg_camera(unsigned width, unsigned height, struct rnd_camera *rc, struct trk_camera *tc)
{
	double eye[3] = { 60, -8, 0 }, target[3] = { 0, -8, 0 }, up[3] = { 0, 1, 0 };

	memset(rc, 0, sizeof(*rc));
	memset(tc, 0, sizeof(*tc)); /* fields it does not set (focal) mean scaled orthographic */
	rc->proj = RND_ORTHO;
	rc->width = width;
	rc->height = height;
	rc->scale_px = 11;
	rc->cx = width / 2.0;
	rc->cy = height / 2.0 - 10;
	CHECK(rnd_camera_look_at(rc, eye, target, up) == 0);
	rnd_camera_scaled_ortho(rc, target, tc->r, tc->t, &tc->scale);
	tc->cx = rc->cx;
	tc->cy = rc->cy;
}
