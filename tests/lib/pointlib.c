/* SPDX-License-Identifier: MIT */
/* pointlib: the chain tracker tests' point scenes and their random generator (see pointlib.h). */
#include "tests/lib/pointlib.h"

#include <stdlib.h>

#include "motion/rot.h"

double test_uniform(struct test_rng *rng, double lo, double hi)
{
	rng->state ^= rng->state >> 12;
	rng->state ^= rng->state << 25;
	rng->state ^= rng->state >> 27;
	return lo + (hi - lo) * (double)((rng->state * 2685821657736338717ULL) >> 11) * 0x1.0p-53;
}

/* Points on the segment from joint j towards its child (offset), thickened by radius. */
static void add_segment(struct test_rng *rng, struct test_point_scene *sc, int j, const double offset[3],
			double radius, int count)
{
	for (int i = 0; i < count && sc->n < TEST_MAX_POINTS; i++) {
		double t = test_uniform(rng, 0, 1);

		sc->joint[sc->n] = j;
		for (int a = 0; a < 3; a++)
			sc->local[sc->n][a] = t * offset[a] + test_uniform(rng, -radius, radius);
		sc->grad[sc->n][0] = test_uniform(rng, -20, 20);
		sc->grad[sc->n][1] = test_uniform(rng, -20, 20);
		sc->n++;
	}
}

struct test_point_scene *test_point_scene_create(struct test_rng *rng, bool two_joints, bool root_channels)
{
	static const uint8_t rot_zxy[3] = { MO_ZROT, MO_XROT, MO_YROT };
	static const uint8_t rot_xz[2] = { MO_XROT, MO_ZROT };
	static const uint8_t root6[6] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_YROT, MO_XROT };
	struct test_point_scene *sc = calloc(1, sizeof(*sc));
	double o0[3] = { 0, 0, 0 }, hip[3] = { 1.5, -1.0, 0.3 }, thigh[3] = { 0.2, -8.0, 0.5 };
	double shin[3] = { -0.3, -7.5, -0.8 };
	struct mo_motion *m = mo_motion_create();
	int h = mo_motion_add_joint(m, "Hips", -1, o0, root_channels ? root6 : NULL, root_channels ? 6 : 0, false);
	int u = mo_motion_add_joint(m, "LeftUpLeg", h, hip, rot_zxy, 3, false);
	int l = u;

	if (two_joints)
		l = mo_motion_add_joint(m, "LeftLeg", u, thigh, rot_xz, 2, false);
	mo_motion_add_joint(m, "LeftLeg_End", l, two_joints ? shin : thigh, NULL, 0, true);
	mo_motion_set_frames(m, 1);
	sc->skel = m;
	add_segment(rng, sc, h, hip, 1.2, 150);
	add_segment(rng, sc, u, thigh, 0.8, 200);
	if (two_joints)
		add_segment(rng, sc, l, shin, 0.6, 200);
	return sc;
}

void test_point_world(const struct test_point_scene *sc, const struct mo_xform *world, int i, double p[3])
{
	const struct mo_xform *w = &world[sc->joint[i]];

	mo_mat_vec(w->r, sc->local[i], p);
	for (int a = 0; a < 3; a++)
		p[a] += w->t[a];
}

void test_point_scene_destroy(struct test_point_scene *sc)
{
	if (!sc)
		return;
	mo_motion_destroy(sc->skel);
	free(sc);
}
