/* SPDX-License-Identifier: MIT */
/* disp_live: the hand-over from the pipeline's threads to the view.
 *
 * Frames and poses each go through a triple buffer: the producer fills its own slot
 * without any lock, then swaps it with the "ready" slot under the mutex; the view swaps
 * "ready" with its own slot when the ready one is newer. Nobody ever waits for the other
 * side's work, only for a few pointer assignments, and a producer that outruns the view
 * simply overwrites the frame nobody looked at (fresh matters more than complete). */
#include "display/display.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "display"
#include "common/log.h"
#include "common/xalloc.h"

#define EVENT_QUEUE 16
#define FPS_WINDOW 64             /* timestamps kept to measure the frame rate */

struct frame_slot {
	struct disp_live_frame pub;
	uint8_t *luma, *cb, *cr;
};

struct pose_slot {
	struct disp_live_pose pub;
	struct mo_motion *skeleton;   /* joints only; NULL until the first pose */
	uint64_t skeleton_id;         /* which of the producer's skeletons it copies */
	double *values;
};

struct disp_live {
	struct disp_live_config cfg;
	pthread_mutex_t lock;

	struct frame_slot frames[3];
	int f_back, f_ready, f_front;  /* slot indices; f_ready_new: ready is unseen */
	bool f_ready_new;

	struct pose_slot poses[3];
	int p_back, p_ready, p_front;
	bool p_ready_new;

	struct disp_status status;
	enum disp_event events[EVENT_QUEUE];
	int ev_head, ev_count;

	struct disp_live_stats stats;
	int64_t ts[FPS_WINDOW];        /* ring of recent frame timestamps (producer side) */
	int ts_n, ts_head;
	uint64_t frame_serial, pose_serial;
	struct mo_motion *skeleton;    /* the producer's current skeleton (producer side) */
	uint64_t skeleton_id;          /* 1, 2, ... each time it changes */
};

const char *disp_state_name(enum disp_state s)
{
	switch (s) {
	case DISP_IDLE: return "idle";
	case DISP_CALIBRATING: return "calibrating";
	case DISP_RECORDING: return "recording";
	case DISP_PROCESSING: return "processing";
	case DISP_PREVIEWING: return "previewing";
	}
	return "?";
}

int disp_live_create(const struct disp_live_config *cfg, struct disp_live **out)
{
	struct disp_live *l = xcalloc(1, sizeof(*l));

	l->cfg = *cfg;
	if (!l->cfg.max_width || !l->cfg.max_height) {
		l->cfg.max_width = 1920;
		l->cfg.max_height = 1080;
	}
	if (l->cfg.max_joints <= 0)
		l->cfg.max_joints = 128;
	if (l->cfg.max_channels <= 0)
		l->cfg.max_channels = 6 * l->cfg.max_joints;
	size_t luma = (size_t)l->cfg.max_width * l->cfg.max_height;
	size_t chroma = (size_t)((l->cfg.max_width + 1) / 2) * ((l->cfg.max_height + 1) / 2);
	for (int i = 0; i < 3; i++) {
		l->frames[i].luma = xmalloc(luma);
		l->frames[i].cb = xmalloc(chroma);
		l->frames[i].cr = xmalloc(chroma);
		l->poses[i].values = xcalloc((size_t)l->cfg.max_channels, sizeof(double));
	}
	l->f_back = 0, l->f_ready = 1, l->f_front = 2;
	l->p_back = 0, l->p_ready = 1, l->p_front = 2;
	l->status.result = -1;
	l->status.quality = -1;
	pthread_mutex_init(&l->lock, NULL);
	*out = l;
	return 0;
}

void disp_live_destroy(struct disp_live *l)
{
	if (!l)
		return;
	for (int i = 0; i < 3; i++) {
		free(l->frames[i].luma);
		free(l->frames[i].cb);
		free(l->frames[i].cr);
		free(l->poses[i].values);
		mo_motion_destroy(l->poses[i].skeleton);
	}
	mo_motion_destroy(l->skeleton);
	pthread_mutex_destroy(&l->lock);
	free(l);
}

static void copy_plane(uint8_t *dst, size_t dst_stride, const uint8_t *src, size_t src_stride,
		       unsigned w, unsigned h)
{
	for (unsigned y = 0; y < h; y++)
		memcpy(dst + y * dst_stride, src + y * src_stride, w);
}

/* Frames per second over the timestamps kept, producer side (no lock needed). */
static double measure_fps(struct disp_live *l, int64_t ts_ns)
{
	int oldest;

	l->ts[l->ts_head] = ts_ns;
	l->ts_head = (l->ts_head + 1) % FPS_WINDOW;
	if (l->ts_n < FPS_WINDOW)
		l->ts_n++;
	if (l->ts_n < 2)
		return 0;
	oldest = (l->ts_head - l->ts_n + FPS_WINDOW) % FPS_WINDOW;
	int64_t span = ts_ns - l->ts[oldest];
	return span > 0 ? (double)(l->ts_n - 1) * 1e9 / (double)span : 0;
}

int disp_live_put_frame(struct disp_live *l, const struct frame *f)
{
	if (!f->luma || f->width > l->cfg.max_width || f->height > l->cfg.max_height ||
	    f->width == 0 || f->height == 0)
		return -EINVAL;
	/* The back slot belongs to the producer alone: fill it without the lock. */
	struct frame_slot *s = &l->frames[l->f_back];
	unsigned cw = (f->width + 1) / 2, ch = (f->height + 1) / 2;
	bool chroma = f->cb && f->cr && f->chroma_stride;

	copy_plane(s->luma, f->width, f->luma, f->stride, f->width, f->height);
	if (chroma) {
		copy_plane(s->cb, cw, f->cb, f->chroma_stride, cw, ch);
		copy_plane(s->cr, cw, f->cr, f->chroma_stride, cw, ch);
	}
	s->pub.frame = *f;
	s->pub.frame.luma = s->luma;
	s->pub.frame.stride = f->width;
	s->pub.frame.cb = chroma ? s->cb : NULL;
	s->pub.frame.cr = chroma ? s->cr : NULL;
	s->pub.frame.chroma_stride = chroma ? cw : 0;
	if (f->flags & FRAME_GAP)
		l->ts_n = 0;
	double fps = measure_fps(l, f->timestamp_ns);

	pthread_mutex_lock(&l->lock);
	s->pub.serial = ++l->frame_serial;
	int t = l->f_ready;
	l->f_ready = l->f_back;
	l->f_back = t;
	l->f_ready_new = true;
	l->stats.frames_in++;
	l->stats.dropped += f->dropped;
	l->stats.fps = fps;
	pthread_mutex_unlock(&l->lock);
	return 0;
}

static bool same_skeleton(const struct mo_motion *a, const struct mo_motion *b)
{
	if (!a || a->n_joints != b->n_joints || a->n_channels != b->n_channels)
		return false;
	for (int j = 0; j < a->n_joints; j++) {
		const struct mo_joint *x = &a->joints[j], *y = &b->joints[j];
		if (x->parent != y->parent || x->n_channels != y->n_channels ||
		    memcmp(x->offset, y->offset, sizeof(x->offset)) ||
		    memcmp(x->channels, y->channels, (size_t)x->n_channels))
			return false;
	}
	return true;
}

static struct mo_motion *copy_skeleton(const struct mo_motion *m)
{
	struct mo_motion *c = mo_motion_create();

	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];
		mo_motion_add_joint(c, jt->name, jt->parent, jt->offset, jt->channels,
				    jt->n_channels, jt->end_site);
	}
	c->frame_time = m->frame_time;
	return c;
}

int disp_live_put_pose(struct disp_live *l, const struct mo_motion *skeleton,
		       const double *values, const struct disp_overlay *overlay,
		       int64_t image_ts_ns)
{
	if (!skeleton || skeleton->n_joints > l->cfg.max_joints ||
	    skeleton->n_channels > l->cfg.max_channels || (skeleton->n_channels && !values))
		return -EINVAL;
	struct pose_slot *s = &l->poses[l->p_back];

	if (!same_skeleton(l->skeleton, skeleton)) {
		mo_motion_destroy(l->skeleton);
		l->skeleton = copy_skeleton(skeleton);
		l->skeleton_id++;
	}
	if (s->skeleton_id != l->skeleton_id) {
		mo_motion_destroy(s->skeleton);
		s->skeleton = copy_skeleton(skeleton);
		s->skeleton_id = l->skeleton_id;
	}
	s->pub.skeleton_id = s->skeleton_id;
	memcpy(s->values, values, (size_t)skeleton->n_channels * sizeof(double));
	s->pub.skeleton = s->skeleton;
	s->pub.values = s->values;
	s->pub.image_ts_ns = image_ts_ns;
	if (overlay) {
		s->pub.overlay.n_segments = overlay->n_segments < DISP_MAX_OVERLAY ?
						    overlay->n_segments : DISP_MAX_OVERLAY;
		s->pub.overlay.n_points = overlay->n_points < DISP_MAX_OVERLAY ?
						  overlay->n_points : DISP_MAX_OVERLAY;
		if (s->pub.overlay.n_segments < 0)
			s->pub.overlay.n_segments = 0;
		if (s->pub.overlay.n_points < 0)
			s->pub.overlay.n_points = 0;
		memcpy(s->pub.overlay.segments, overlay->segments,
		       (size_t)s->pub.overlay.n_segments * sizeof(struct disp_segment));
		memcpy(s->pub.overlay.points, overlay->points,
		       (size_t)s->pub.overlay.n_points * sizeof(struct disp_point));
	} else {
		s->pub.overlay.n_segments = s->pub.overlay.n_points = 0;
	}

	pthread_mutex_lock(&l->lock);
	s->pub.serial = ++l->pose_serial;
	int t = l->p_ready;
	l->p_ready = l->p_back;
	l->p_back = t;
	l->p_ready_new = true;
	l->stats.poses_in++;
	pthread_mutex_unlock(&l->lock);
	return 0;
}

void disp_live_set_status(struct disp_live *l, const struct disp_status *st)
{
	pthread_mutex_lock(&l->lock);
	l->status = *st;
	l->status.take[sizeof(l->status.take) - 1] = 0;
	l->status.message[sizeof(l->status.message) - 1] = 0;
	pthread_mutex_unlock(&l->lock);
}

void disp_live_push_event(struct disp_live *l, enum disp_event ev)
{
	pthread_mutex_lock(&l->lock);
	if (l->ev_count == EVENT_QUEUE) {   /* full: the oldest key press goes */
		l->ev_head = (l->ev_head + 1) % EVENT_QUEUE;
		l->ev_count--;
	}
	l->events[(l->ev_head + l->ev_count) % EVENT_QUEUE] = ev;
	l->ev_count++;
	pthread_mutex_unlock(&l->lock);
}

enum disp_event disp_live_next_event(struct disp_live *l)
{
	enum disp_event ev = DISP_EV_NONE;

	pthread_mutex_lock(&l->lock);
	if (l->ev_count) {
		ev = l->events[l->ev_head];
		l->ev_head = (l->ev_head + 1) % EVENT_QUEUE;
		l->ev_count--;
	}
	pthread_mutex_unlock(&l->lock);
	return ev;
}

void disp_live_get_stats(struct disp_live *l, struct disp_live_stats *out)
{
	pthread_mutex_lock(&l->lock);
	*out = l->stats;
	pthread_mutex_unlock(&l->lock);
}

void disp_live_latest(struct disp_live *l, const struct disp_live_frame **frame,
		      const struct disp_live_pose **pose, struct disp_status *status)
{
	pthread_mutex_lock(&l->lock);
	if (l->f_ready_new) {
		int t = l->f_front;
		l->f_front = l->f_ready;
		l->f_ready = t;
		l->f_ready_new = false;
		l->stats.frames_shown++;
	}
	if (l->p_ready_new) {
		int t = l->p_front;
		l->p_front = l->p_ready;
		l->p_ready = t;
		l->p_ready_new = false;
	}
	if (status)
		*status = l->status;
	const struct frame_slot *fs = &l->frames[l->f_front];
	const struct pose_slot *ps = &l->poses[l->p_front];
	pthread_mutex_unlock(&l->lock);
	if (frame)
		*frame = fs->pub.serial ? &fs->pub : NULL;
	if (pose)
		*pose = ps->pub.serial ? &ps->pub : NULL;
}
