/* SPDX-License-Identifier: MIT */
/* stage_chain: the body-tracking stage, tracker/'s kinematic-chain tracker on every frame the
 * tracking thread pops, on the body's free channels, with the silhouette of a background
 * (calibrate's model or a flat level) when there is one. Everything is made in create (per
 * take); frame() only calls trk_track_start/step, which do not allocate. */
#include "daemon/stages.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"
#include "skeleton_solve/body_setup.h"
#include "tracker/tracker.h"

struct chain_state {
	const struct body_model *bm;
	struct trk_track *tt;
	struct trk_bg *bg;        /* NULL: no silhouette rows */
	struct trk_camera cam;
	double *values;           /* every skeleton channel; held ones keep the start pose's */
	double *free_values;      /* the tracked body's DOFs (bm->map) */
	double *lo, *hi;          /* joint limits per DOF (trk_cmu_limits), borrowed by tt */
	struct mo_xform *world;
	float (*uv)[2];           /* joints in frame pixels, for the window */
	uint8_t *fg;              /* no configured camera: the start frame's foreground, which
				   * the camera is fitted to (the calibration pose) */
	unsigned width, height;
	bool started;
};

/* Reads a binary PGM of w x h (calibrate's files) into px. Returns 0 or a negative errno. */
static int read_pgm(const char *path, unsigned w, unsigned h, uint8_t *px)
{
	FILE *fp = fopen(path, "rbe");
	unsigned fw, fh, maxv;
	int rc = 0;

	if (!fp)
		return -errno;
	if (fscanf(fp, "P5 %u %u %u", &fw, &fh, &maxv) != 3 || maxv != 255 || fgetc(fp) == EOF)
		rc = -EINVAL;
	else if (fw != w || fh != h)
		rc = -ERANGE;
	else if (fread(px, 1, (size_t)w * h, fp) != (size_t)w * h)
		rc = -EIO;
	fclose(fp);
	return rc;
}

/* calibrate's background model as a trk_bg: its files keep the mean (rounded) and the
 * standard deviation x 4; two frames mean - sd and mean + sd have exactly that mean and
 * (population) deviation, up to the 8-bit rounding of each frame (half a grey level). */
int stage_chain_load_background(const char *dir, unsigned w, unsigned h, struct trk_bg *bg)
{
	char path[1200];
	size_t n = (size_t)w * h;
	uint8_t *mean = xmalloc(n), *sd = xmalloc(n), *lo = xmalloc(n), *hi = xmalloc(n);
	int err;

	snprintf(path, sizeof(path), "%s/background.pgm", dir);
	if (!(err = read_pgm(path, w, h, mean))) {
		snprintf(path, sizeof(path), "%s/background-sd.pgm", dir);
		err = read_pgm(path, w, h, sd);
	}
	if (!err) {
		for (size_t i = 0; i < n; i++) {
			int s = (sd[i] + 2) / 4;

			lo[i] = (uint8_t)(mean[i] > s ? mean[i] - s : 0);
			hi[i] = (uint8_t)(mean[i] + s < 255 ? mean[i] + s : 255);
		}
		struct frame f = { .width = w, .height = h, .stride = w, .luma = lo };

		if (!(err = trk_bg_add(bg, &f))) {
			f.luma = hi;
			err = trk_bg_add(bg, &f);
		}
	}
	free(mean);
	free(sd);
	free(lo);
	free(hi);
	return err;
}

static int chain_create(const struct stage_config *cfg, void **state)
{
	struct chain_state *s;
	/* The settings `mocap track` defaults to: 8 iterations a level, a light pull towards the
	 * previous pose, the camera scale held (a dancer at a constant distance); with a
	 * background its drift control: silhouette rows weight 1, coverage 0.3, foreground
	 * 10 grey levels (the tracker's defaults for lost_iou 0.5 and good_iou 0.7); CMU joint
	 * limits. */
	struct trk_track_config tc = { .width = cfg->width, .height = cfg->height, .iterations = 8,
				       .prior = 1e-3, .scale_prior = 1e6, .fg_threshold = 10 };
	int err;

	if (!cfg->model)
		return -ENOENT;
	s = xcalloc(1, sizeof(*s));
	s->bm = cfg->model;
	s->width = cfg->width, s->height = cfg->height;
	if ((cfg->bg_dir || cfg->bg_flat >= 0) && (err = trk_bg_create(cfg->width, cfg->height, &s->bg))) {
		free(s);
		return err;
	}
	if (cfg->bg_dir && (err = stage_chain_load_background(cfg->bg_dir, cfg->width, cfg->height, s->bg))) {
		if (cfg->note)
			snprintf(cfg->note, cfg->note_len, "none: the calibration in %s does not fit %ux%u "
				 "frames (%s)", cfg->bg_dir, cfg->width, cfg->height, strerror(-err));
		trk_bg_destroy(s->bg);
		s->bg = NULL;
	} else if (cfg->bg_dir) {
		if (cfg->note)
			snprintf(cfg->note, cfg->note_len, "calibration %s", cfg->bg_dir);
	} else if (s->bg) {
		trk_bg_set_flat(s->bg, cfg->bg_flat);
		if (cfg->note)
			snprintf(cfg->note, cfg->note_len, "flat:%g", cfg->bg_flat);
	} else if (cfg->note) {
		snprintf(cfg->note, cfg->note_len, "none");
	}
	if (s->bg)
		tc.silhouette = 1, tc.coverage = 0.3;
	if (!s->bm->camera && !s->bg) {
		/* Nothing to fit the camera to: the calibration pose is seen against the
		 * background model. */
		if (cfg->note)
			snprintf(cfg->note, cfg->note_len, "none: no camera configured and no background to see "
				 "the calibration pose against (calibrate first)");
		free(s);
		return -ENOENT;
	}
	if (!s->bm->camera)
		s->fg = xcalloc((size_t)cfg->width * cfg->height, 1);
	/* Anatomical limits of CMU joint names, as mocap track uses by default. */
	s->lo = xcalloc((size_t)s->bm->n_free + 1, sizeof(double));
	s->hi = xcalloc((size_t)s->bm->n_free + 1, sizeof(double));
	if (trk_cmu_limits(s->bm->skel, s->bm->map, s->bm->n_free, s->lo, s->hi) > 0)
		tc.lo = s->lo, tc.hi = s->hi;
	if ((err = trk_track_create(&tc, s->bm->body, s->bm->caps, s->bm->n_caps, &s->tt)) ||
	    (err = trk_track_set_background(s->tt, s->bg))) {
		trk_track_destroy(s->tt);
		trk_bg_destroy(s->bg);
		free(s->lo);
		free(s->hi);
		free(s->fg);
		free(s);
		return err;
	}
	s->values = xcalloc((size_t)s->bm->skel->n_channels + 1, sizeof(double));
	s->free_values = xcalloc((size_t)s->bm->skel->n_channels + 1, sizeof(double));
	s->world = xcalloc((size_t)s->bm->skel->n_joints, sizeof(*s->world));
	s->uv = xcalloc((size_t)s->bm->skel->n_joints, sizeof(*s->uv));
	*state = s;
	return 0;
}

static void chain_reset(void *state)
{
	((struct chain_state *)state)->started = false;
}

static int chain_frame(void *state, const struct frame *f, struct stage_result *res)
{
	struct chain_state *s = state;
	struct trk_track_result tr;
	int err;

	if (f->width != s->width || f->height != s->height)
		return -EINVAL;
	if (f->flags & FRAME_GAP)
		s->started = false;
	if (!s->started) {
		/* The known pose of this frame (a replay clip's truth at its sequence number, or
		 * the configured skeleton frame: the calibration pose). */
		body_model_start_pose(s->bm, f->sequence, s->values);
		mo_fk(s->bm->skel, s->values, s->world);
		if (s->bm->camera) {
			body_model_camera(s->bm, s->world[0].t, f->width, f->height, 0, &s->cam);
		} else {
			/* The dancer stands in the calibration pose: the camera that puts the body's
			 * box on the foreground's (mocap track --calibrate). No dancer yet: no pose,
			 * and the next frame tries again. */
			int nfg = trk_bg_foreground(s->bg, f, 10, s->fg);

			if (nfg < 0 || body_fit_camera(s->bm->caps, s->bm->n_caps, s->world, s->fg, f->width,
						       f->height, &s->cam))
				return -EAGAIN;
		}
		for (int k = 0; k < s->bm->n_free; k++)
			s->free_values[k] = s->values[s->bm->map[k]];
		if ((err = trk_track_start(s->tt, f, s->free_values, &s->cam)))
			return err;
		s->started = true;
		res->pose_status = "start";
		res->quality = 1;
	} else {
		if ((err = trk_track_step(s->tt, f, s->free_values, &s->cam, &tr)))
			return err;
		/* Held channels keep the start pose's value (0 for the held rotations). */
		for (int k = 0; k < s->bm->n_free; k++)
			s->values[s->bm->map[k]] = s->free_values[k];
		if (s->bg) {
			res->have_iou = true;
			res->iou = tr.iou;
			res->lost = tr.lost;
			res->recovered = tr.recovered;
		}
		res->pose_status = trk_status_name(tr.status);
		res->quality = tr.quality;
		res->iterations = tr.iterations;
		res->pose_rms = tr.rms_residual;
	}
	res->have_pose = true;
	res->pose = s->values;
	/* Where the model's joints are in the picture: the same camera the tracker used. */
	mo_fk(s->bm->skel, s->values, s->world);
	for (int j = 0; j < s->bm->skel->n_joints; j++) {
		double uv[2];

		trk_camera_project(&s->cam, s->world[j].t, uv, NULL);
		s->uv[j][0] = (float)uv[0], s->uv[j][1] = (float)uv[1];
	}
	res->joints_2d = (const float (*)[2])s->uv;
	res->camera = &s->cam;
	return 0;
}

static const struct mo_motion *chain_skeleton(void *state)
{
	return ((struct chain_state *)state)->bm->skel;
}

static void chain_destroy(void *state)
{
	struct chain_state *s = state;

	if (!s)
		return;
	trk_track_destroy(s->tt);
	trk_bg_destroy(s->bg);
	free(s->values);
	free(s->free_values);
	free(s->lo);
	free(s->hi);
	free(s->world);
	free(s->uv);
	free(s->fg);
	free(s);
}

const struct tracking_stage stage_kinematic_chain = {
	.name = "kinematic-chain",
	.body = true,
	.create = chain_create,
	.reset = chain_reset,
	.frame = chain_frame,
	.skeleton = chain_skeleton,
	.destroy = chain_destroy,
};
