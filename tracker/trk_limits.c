/* SPDX-License-Identifier: MIT */
/* trk_limits: a body with some channels held fixed (joint limits of zero range), built as the
 * skeleton without those channels, so the tracker never sees them.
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
