/* SPDX-License-Identifier: MIT */
/* skel_take: a solved skeleton put to use: its offsets copied by joint name into the tracker's
 * skeleton, and the appliance's one call (solve on a take's first frames, then the body and
 * capsules to track the take with). */
#include "skeleton_solve/skeleton_solve.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "common/log.h"
#include "common/xalloc.h"

#define TAG "skeleton_solve"

static const char *parent_name(const struct mo_motion *m, int k)
{
	int p = m->joints[k].parent;

	return p < 0 ? "" : m->joints[p].name;
}

int skel_offsets_by_name(struct mo_motion *dst, const struct mo_motion *src, const char *src_name)
{
	const char *what = src_name ? src_name : "solved skeleton";

	if (!dst || !src)
		return -EINVAL;
	/* Check everything first: a mismatch leaves dst as it was. */
	for (int k = 0; k < dst->n_joints; k++) {
		const struct mo_joint *jd = &dst->joints[k];
		int s = mo_find_joint(src, jd->name);

		if (s < 0) {
			log_write(LOG_LEVEL_ERROR, TAG, "%s: no joint %s (another hierarchy?)", what, jd->name);
			return -EINVAL;
		}
		if (src->joints[s].end_site != jd->end_site || strcmp(parent_name(src, s), parent_name(dst, k))) {
			log_write(LOG_LEVEL_ERROR, TAG, "%s: joint %s hangs from %s, expected %s", what, jd->name,
				  src->joints[s].parent < 0 ? "nothing (a root)" : parent_name(src, s),
				  jd->parent < 0 ? "nothing (a root)" : parent_name(dst, k));
			return -EINVAL;
		}
	}
	for (int k = 0; k < dst->n_joints; k++)
		memcpy(dst->joints[k].offset, src->joints[mo_find_joint(src, dst->joints[k].name)].offset,
		       sizeof(dst->joints[k].offset));
	return dst->n_joints;
}

int skel_offsets_from_bvh(const char *path, struct mo_motion *dst)
{
	struct mo_motion *src = NULL;
	int r;

	if (!path || !dst)
		return -EINVAL;
	r = mo_bvh_read(path, NULL, &src);
	if (r)
		return r < 0 ? r : -EINVAL;
	r = skel_offsets_by_name(dst, src, path);
	mo_motion_destroy(src);
	return r < 0 ? r : 0;
}

void skel_take_release(struct skel_take *take)
{
	if (!take)
		return;
	mo_motion_destroy(take->skel);
	trk_body_destroy(take->body);
	free(take->map);
	free(take->caps);
	free(take->fits);
	memset(take, 0, sizeof(*take));
}

/* The rest of a take once out->skel (or NULL: the prior) and out->fits are there: one frame of
 * values0, the solved count, the capsules moved with the offsets and the held body. Releases
 * out and returns the error on failure. */
static int finish_take(const struct mo_motion *prior, const double *values0, const struct trk_capsule *caps,
		       int n_caps, const char *hold, struct skel_take *out)
{
	int r;

	if (!out->skel)
		out->skel = mo_motion_clone(prior);
	/* One frame, the starting pose: a skeleton that can be written or posed as it is. */
	mo_motion_set_frames(out->skel, 1);
	memcpy(mo_frame(out->skel, 0), values0, (size_t)prior->n_channels * sizeof(double));
	for (int k = 0; k < prior->n_joints; k++)
		out->n_solved += out->fits[k].status == SKEL_SOLVED;
	out->caps = xcalloc((size_t)n_caps, sizeof(*out->caps));
	memcpy(out->caps, caps, (size_t)n_caps * sizeof(*caps));
	out->n_caps = n_caps;
	r = skel_capsules_follow(prior, out->skel, out->caps, n_caps);
	if (r >= 0) {
		out->map = xcalloc((size_t)prior->n_channels + 1, sizeof(int));
		r = trk_body_create_held(out->skel, hold, values0, &out->body, out->map, &out->n_free);
	}
	if (r) {
		skel_take_release(out);
		return r;
	}
	return 0;
}

int skel_solve_take(struct skel_planar *sp, const struct frame *const *frames, int n_frames,
		    const struct mo_motion *prior, const double *values0, const struct trk_camera *cam,
		    const struct trk_capsule *caps, int n_caps, const char *hold, struct skel_take *out)
{
	int r, rs;

	if (!out)
		return -EINVAL;
	memset(out, 0, sizeof(*out));
	if (!sp || !prior || !values0 || !cam || n_caps < 1 || !caps) {
		log_write(LOG_LEVEL_ERROR, TAG, "solve take: missing input");
		return -EINVAL;
	}
	out->fits = xcalloc((size_t)prior->n_joints, sizeof(*out->fits));
	rs = skel_planar_solve(sp, frames, n_frames, prior, values0, cam, caps, n_caps, out->fits, &out->skel);
	if (rs && rs != -ENODATA)
		goto fail;
	r = finish_take(prior, values0, caps, n_caps, hold, out);
	return r ? r : rs;
fail:
	skel_take_release(out);
	return rs;
}

int skel_solve_take_chain(const struct skel_chain_config *cfg, const struct frame *const *frames, int n_frames,
			  const struct mo_motion *prior, const double *values0, const struct trk_camera *cam,
			  const struct trk_capsule *caps, int n_caps, struct skel_take *out)
{
	struct skel_chain_fit *cf;
	struct mo_xform *ws, *wp;
	int r, rs;

	if (!out)
		return -EINVAL;
	memset(out, 0, sizeof(*out));
	if (!cfg || !prior || !values0 || !cam || n_caps < 1 || !caps) {
		log_write(LOG_LEVEL_ERROR, TAG, "solve take: missing input");
		return -EINVAL;
	}
	cf = xcalloc((size_t)prior->n_joints, sizeof(*cf));
	rs = skel_chain_solve(cfg, frames, n_frames, prior, values0, cam, caps, n_caps, cf, NULL, &out->skel);
	if (rs && rs != -ENODATA) {
		free(cf);
		return rs;
	}
	/* the take's per-joint report in the planar side's terms: status, pixels and where the
	 * solved and the prior skeleton put the joint in frame 0's image */
	out->fits = xcalloc((size_t)prior->n_joints, sizeof(*out->fits));
	ws = xcalloc((size_t)prior->n_joints, sizeof(*ws));
	wp = xcalloc((size_t)prior->n_joints, sizeof(*wp));
	mo_fk(out->skel, values0, ws);
	mo_fk(prior, values0, wp);
	for (int k = 0; k < prior->n_joints; k++) {
		struct skel_joint_fit *f = &out->fits[k];
		f->joint = k;
		f->parent_segment = prior->joints[k].parent;
		f->status = cf[k].status;
		f->pixels = cf[k].pixels;
		f->rms_residual = cf[k].rms_residual;
		trk_camera_project(cam, ws[k].t, f->uv, NULL);
		trk_camera_project(cam, wp[k].t, f->prior_uv, NULL);
	}
	free(ws);
	free(wp);
	free(cf);
	r = finish_take(prior, values0, caps, n_caps, cfg->hold, out);
	return r ? r : rs;
}
