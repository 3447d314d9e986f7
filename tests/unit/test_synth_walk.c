/* SPDX-License-Identifier: MIT */
/* Kernel synthesis: the leg IK meets a reachable target and reports an unreachable one;
 * on a real walk the phases alternate, the same seed gives the same motion, another
 * seed another, the k-d tree changes nothing but the work, footsteps are met, steps no
 * pose can reach are reported, and the
 * footstep JSON is read with line numbers in its errors. */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"
#include "texture/synth.h"

/* A leg: root (6 channels) > hip > knee > ankle > toe, bones of length 1 down -Y. */
static struct mo_motion *leg_skeleton(void)
{
	struct mo_motion *m = mo_motion_create();
	const uint8_t root_ch[6] = { MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_XROT, MO_YROT };
	const uint8_t rot[3] = { MO_ZROT, MO_XROT, MO_YROT };
	const double z[3] = { 0, 0, 0 }, down[3] = { 0, -1, 0 }, fwd[3] = { 0, 0, 0.3 };
	mo_motion_add_joint(m, "Hips", -1, z, root_ch, 6, false);
	mo_motion_add_joint(m, "LeftUpLeg", 0, z, rot, 3, false);
	mo_motion_add_joint(m, "LeftLeg", 1, down, rot, 3, false);
	mo_motion_add_joint(m, "LeftFoot", 2, down, rot, 3, false);
	mo_motion_add_joint(m, "LeftToeBase", 3, fwd, NULL, 0, true);
	mo_motion_set_frames(m, 1);
	return m;
}

static void check_ik(void)
{
	struct mo_motion *m = leg_skeleton();
	struct syn_leg leg = { 1, 2, 3, 4, -1, 0, 0 };
	struct mo_xform w[5];
	double *v = mo_frame(m, 0);
	v[7] = 10;   /* knee slightly bent so the first Jacobian is full rank */
	const double reach[3] = { 0.3, -1.6, 0.4 };   /* 1.68 from the hip, legs reach 2 */
	double e = syn_leg_ik(m, &leg, v, reach, 20, w);
	CHECK(e < 1e-6);   /* 20 damped Gauss-Newton steps converge far below this */
	mo_fk(m, v, w);
	CHECK_NEAR(w[3].t[0], 0.3, 1e-6);
	CHECK_NEAR(w[3].t[1], -1.6, 1e-6);
	CHECK_NEAR(w[3].t[2], 0.4, 1e-6);
	const double far[3] = { 0, -2.5, 0 };   /* 2.5 away: 0.5 beyond full extension */
	memset(v, 0, sizeof(double) * (size_t)m->n_channels);
	v[7] = 10;
	e = syn_leg_ik(m, &leg, v, far, 20, w);
	CHECK_NEAR(e, 0.5, 0.01);   /* the closest a straight leg gets, to 1% */
	mo_motion_destroy(m);
}

static double max_diff(const struct mo_motion *a, const struct mo_motion *b)
{
	double d = 0;
	for (size_t i = 0; i < a->n_frames * (size_t)a->n_channels; i++)
		d = fmax(d, fabs(a->values[i] - b->values[i]));
	return d;
}

static void check_json(void)
{
	struct syn_step st[4];
	char err[120];
	const char ok[] = "{\"steps\": [\n {\"foot\": \"left\", \"pos\": [1, 2, 3], \"start\": 0.5,"
			  " \"duration\": 0.25},\n {\"foot\": \"right\", \"pos\": [-1e1, 0, 4.5],"
			  " \"start\": 1, \"duration\": 0.5}\n]}\n";
	CHECK(syn_parse_steps(ok, strlen(ok), 0.05, st, 4, err, sizeof(err)) == 2);
	CHECK(st[0].foot == 0 && st[0].start == 10 && st[0].end == 15 && st[0].pos[2] == 3);
	CHECK(st[1].foot == 1 && st[1].start == 20 && st[1].end == 30 && st[1].pos[0] == -10);
	const char bad[] = "{\"steps\": [\n {\"foot\": \"left\", \"pos\": [1, 2, 3], \"start\": 0},\n]}";
	CHECK(syn_parse_steps(bad, strlen(bad), 0.05, st, 4, err, sizeof(err)) == -EINVAL);
	CHECK(strncmp(err, "line 2:", 7) == 0);
	const char order[] = "{\"steps\": [{\"foot\": \"left\", \"pos\": [0,0,0], \"start\": 1, \"duration\": 1},\n"
			     "{\"foot\": \"right\", \"pos\": [0,0,0], \"start\": 0, \"duration\": 1}]}";
	CHECK(syn_parse_steps(order, strlen(order), 0.05, st, 4, err, sizeof(err)) == -EINVAL);
	CHECK(strstr(err, "line 2:") && strstr(err, "time order"));
}

int main(void)
{
	check_ik();
	check_json();

	struct mo_motion *data;
	if (mo_bvh_read(test_data_path("bvh/bandai1_walk_normal_001.bvh"), NULL, &data))
		SKIP("no bandai1_walk_normal_001.bvh in the shared data");
	struct syn_options o;
	syn_options_default(&o);
	o.rounds = 2;   /* keeps the test short; the bench runs the default */
	struct syn_model *m;
	CHECK(syn_model_create(data, &o, &m) == 0);

	/* Phases: a 30 fps walk alternates left and right flat contacts; every foot down
	 * for 0.3-0.8 s (a stance), ten or more of them in 6.5 s. */
	struct syn_step ds[64];
	int nds = syn_model_steps(m, ds, 64);
	CHECK(nds >= 10 && nds <= 64);
	for (int i = 1; i + 1 < nds; i++) {
		CHECK(ds[i].foot != ds[i - 1].foot);
		double len = (double)(ds[i].end - ds[i].start) * data->frame_time;
		CHECK(len > 0.3 && len < 0.8);
	}

	size_t n = (size_t)(4.0 / data->frame_time);
	struct syn_step st[64];
	int ns = syn_continue_steps(m, n, st, 64);
	CHECK(ns >= 6 && ns <= 64);
	struct mo_motion *a, *b, *c;
	struct syn_report ra, rb, rc;
	CHECK(syn_synthesize(m, st, ns, n, 7, &a, &ra) == 0);
	CHECK(syn_synthesize(m, st, ns, n, 7, &b, &rb) == 0);
	CHECK(syn_synthesize(m, st, ns, n, 8, &c, &rc) == 0);
	CHECK(a->n_frames == n && a->n_channels == data->n_channels);
	CHECK(max_diff(a, b) == 0);   /* same seed: bit for bit */
	CHECK(max_diff(a, c) > 1);    /* another seed: degrees apart somewhere */
	CHECK(ra.constrained_frames > n / 2);
	CHECK(ra.unmet_frames == 0);
	CHECK(ra.max_foot_error < 0.5);   /* cm (Bandai units); hard_tol is size/400 ~ 0.5 */

	/* The hips follow the steps, so a lone step out of place is reached by moving the
	 * body; two feet held 3 m apart at the same time cannot be: reported, not hidden. */
	st[3].start = st[2].start;
	st[3].end = st[2].end;
	memcpy(st[3].pos, st[2].pos, sizeof(st[3].pos));
	st[3].pos[0] += 300;
	mo_motion_destroy(b);
	CHECK(syn_synthesize(m, st, ns, n, 7, &b, &rb) == 0);
	CHECK(rb.unmet_frames > 0 && rb.unmet_frames <= 2 * (st[3].end - st[3].start));
	CHECK(rb.max_foot_error > 100);   /* 300 cm apart, legs of ~75 cm: over 1 m short */

	mo_motion_destroy(a);
	mo_motion_destroy(b);
	mo_motion_destroy(c);

	/* The k-d tree leaves out only kernels under 1e-12 of the nearest and picks in the
	 * same order, so with and without it the same seed gives the same motion. */
	struct syn_options on = o;
	on.use_index = false;
	struct syn_model *mn;
	CHECK(syn_model_create(data, &on, &mn) == 0);
	size_t n2 = (size_t)(2.0 / data->frame_time);
	ns = syn_continue_steps(m, n2, st, 64);
	CHECK(syn_synthesize(m, st, ns, n2, 3, &a, &ra) == 0);
	CHECK(syn_synthesize(mn, st, ns, n2, 3, &b, &rb) == 0);
	CHECK(max_diff(a, b) < 1e-6);   /* degrees; pruned weights shift sums by ~1e-12 */
	CHECK(ra.kernel_evaluations < rb.kernel_evaluations);
	mo_motion_destroy(a);
	mo_motion_destroy(b);
	syn_model_destroy(mn);
	syn_model_destroy(m);
	mo_motion_destroy(data);
	return 0;
}
