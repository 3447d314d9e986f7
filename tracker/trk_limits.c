/* SPDX-License-Identifier: MIT */
/* trk_limits: a body with some channels held fixed (joint limits of zero range), built as the
 * skeleton without those channels, so the tracker never sees them; and, for the rest, joint
 * ranges from CMU joint names and each DOF's twist share (for per-DOF priors).
 *
 * Mocap skeletons carry channels a monocular tracker should not estimate: CMU's LHipJoint and
 * LeftShoulder have three rotations that are zero in every take and sit a few centimetres
 * from the next joint, so their twists nearly repeat the thigh's and the upper arm's and
 * take whatever noise the image leaves; a planar figure's out-of-plane root rotations are
 * unobservable. Held in the normal equations (a strong prior) they still cost a column each;
 * removed from the skeleton they are exact: a held position channel becomes its OFFSET
 * component (the value replaces it, as in mo_fk), a held rotation must be 0 (a rotation in
 * the middle of a joint's order cannot be folded away). */
#include "tracker/tracker.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"

int trk_body_create_held(const struct mo_motion *skel, const char *patterns, const double *values,
			 struct trk_body **out, int *map, int *n_free)
{
	int nc = skel->n_channels, n = 0, rc;
	int *sel = xcalloc((size_t)nc + 1, sizeof(int));
	uint8_t *held = xcalloc((size_t)nc + 1, 1);
	struct mo_motion *r = NULL;

	*out = NULL;
	rc = patterns && *patterns ? mo_select_channels(skel, patterns, sel, nc) : 0;
	if (rc < 0 || (patterns && *patterns && rc == 0)) {
		log_error("channel pattern '%s' %s", patterns, rc < 0 ? "is malformed" : "matches no channel");
		rc = -EINVAL;
		goto done;
	}
	for (int i = 0; i < rc && i < nc; i++)
		held[sel[i]] = 1;
	r = mo_motion_create();
	for (int j = 0; j < skel->n_joints; j++) {
		const struct mo_joint *jt = &skel->joints[j];
		uint8_t ch[MO_MAX_CHANNELS_PER_JOINT];
		double off[3] = { jt->offset[0], jt->offset[1], jt->offset[2] };
		int m = 0;

		for (int c = 0; c < jt->n_channels; c++) {
			int k = jt->first_channel + c;

			if (!held[k]) {
				ch[m++] = jt->channels[c];
				map[n++] = k;
				continue;
			}
			if (jt->channels[c] <= MO_ZPOS) {
				off[jt->channels[c] - MO_XPOS] = values[k];
			} else if (values[k] != 0) {
				log_error("%s %s is %g: only a zero rotation can be held", jt->name,
					  mo_channel_name(jt->channels[c]), values[k]);
				rc = -EINVAL;
				goto done;
			}
		}
		mo_motion_add_joint(r, jt->name, jt->parent, off, ch, m, jt->end_site);
	}
	*n_free = n;
	rc = trk_body_create(r, out);
done:
	mo_motion_destroy(r);
	free(sel);
	free(held);
	return rc < 0 ? rc : 0;
}

/* The skeleton joint (or -1) and channel type of skeleton channel `channel`. */
static int dof_channel(const struct mo_motion *skel, int channel, int *type)
{
	for (int j = 0; j < skel->n_joints; j++) {
		const struct mo_joint *jt = &skel->joints[j];

		if (channel >= jt->first_channel && channel < jt->first_channel + jt->n_channels) {
			*type = jt->channels[channel - jt->first_channel];
			return j;
		}
	}
	*type = MO_XPOS;
	return -1;
}

void trk_twist_share(const struct mo_motion *skel, const int *map, int n_free, double *share)
{
	for (int k = 0; k < n_free; k++) {
		int type, j = dof_channel(skel, map[k], &type);
		double best = 0;

		share[k] = 0;
		if (j < 0 || type < MO_XROT)
			continue;
		/* The rest axis: every joint frame is aligned with the world at rest (trk_body.c);
		 * the segment: the first child with a non-zero offset. */
		for (int c = j + 1; c < skel->n_joints; c++) {
			const double *o = skel->joints[c].offset;
			double len = sqrt(o[0] * o[0] + o[1] * o[1] + o[2] * o[2]);

			if (skel->joints[c].parent != j || !(len > 0))
				continue;
			best = fabs(o[type - MO_XROT]) / len;
			break;
		}
		share[k] = best;
	}
}

/* Ranges in degrees per CMU joint name, Z, Y, X rotation (the CMU BVH order). Knees and
 * elbows are hinges in a tilted frame (in the takes their Z and Y follow X at about a quarter
 * of it), hence one-signed ranges on all three. Signs and sizes checked against every frame of
 * cmu_07_01_walk and cmu_05_02_dance (tests/unit/test_tracker_limits.c), with margins of
 * 5 degrees on the hinges' straight side and 10-30 elsewhere. */
static const struct {
	const char *name;
	double z[2], y[2], x[2];
} cmu_ranges[] = {
	{ "LeftUpLeg", { -70, 45 }, { -60, 60 }, { -120, 45 } },
	{ "RightUpLeg", { -45, 70 }, { -60, 60 }, { -120, 45 } },
	{ "LeftLeg", { -5, 40 }, { -5, 50 }, { -5, 150 } },
	{ "RightLeg", { -40, 5 }, { -50, 5 }, { -5, 150 } },
	{ "LeftFoot", { -40, 40 }, { -45, 75 }, { -80, 70 } },
	{ "RightFoot", { -40, 40 }, { -75, 45 }, { -80, 70 } },
	{ "LeftToeBase", { -30, 30 }, { -40, 40 }, { -70, 75 } },
	{ "RightToeBase", { -30, 30 }, { -40, 40 }, { -70, 75 } },
	{ "LowerBack", { -40, 40 }, { -40, 40 }, { -45, 45 } },
	{ "Spine", { -40, 40 }, { -40, 40 }, { -45, 45 } },
	{ "Spine1", { -40, 40 }, { -40, 40 }, { -45, 45 } },
	{ "Neck", { -45, 45 }, { -50, 50 }, { -60, 45 } },
	{ "Neck1", { -45, 45 }, { -60, 60 }, { -45, 70 } },
	{ "Head", { -40, 40 }, { -50, 50 }, { -45, 50 } },
	{ "LeftForeArm", { -5, 165 }, { -80, 5 }, { -130, 5 } },
	{ "RightForeArm", { -165, 5 }, { -5, 80 }, { -130, 5 } },
};

int trk_cmu_limits(const struct mo_motion *skel, const int *map, int n_free, double *lo, double *hi)
{
	int n = 0;

	for (int k = 0; k < n_free; k++) {
		int type, j = dof_channel(skel, map[k], &type);

		lo[k] = -INFINITY;
		hi[k] = INFINITY;
		if (j < 0 || type < MO_XROT)
			continue;
		for (size_t i = 0; i < sizeof(cmu_ranges) / sizeof(cmu_ranges[0]); i++) {
			const double *r;

			if (strcmp(skel->joints[j].name, cmu_ranges[i].name))
				continue;
			r = type == MO_ZROT ? cmu_ranges[i].z : type == MO_YROT ? cmu_ranges[i].y : cmu_ranges[i].x;
			lo[k] = r[0];
			hi[k] = r[1];
			n++;
			break;
		}
	}
	return n;
}
