/* SPDX-License-Identifier: MIT */
/* screen: the preview window on the main thread, when there is a screen. Live, it shows
 * the camera frames (put by the capture thread) with the tracked model (put by the
 * tracking thread) through display/'s hand-over, which never makes them wait; after a take
 * is textured it plays the sketch beside the P results twice, then goes back to live (or
 * at once when a take starts). The window is reopened for each mode: display/'s live view
 * and its playback view are two configurations of disp_open. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/log.h"
#include "display/display.h"
#include "motion/motion.h"

#define WIN_W 1280
#define WIN_H 720

static int open_live(struct daemon *d)
{
	struct disp_config cfg = { .mode = DISP_WINDOW, .width = WIN_W, .height = WIN_H,
				   .title = "mocapd", .live = d->live };
	int err = disp_open(&cfg, &d->view);

	d->playback = false;
	return err;
}

int screen_open(struct daemon *d)
{
	struct disp_live_config lc = { .max_width = d->cfg.max_width, .max_height = d->cfg.max_height };
	int err;

	if (!preview_jit_allowed()) {
		log_warn("preview window: memory that is written and executed is forbidden here "
			 "(MemoryDenyWriteExecute), and the software renderer's JIT needs it: headless");
		return -EPERM;
	}
	if ((err = disp_live_create(&lc, &d->live)))
		return err;
	if ((err = open_live(d))) {
		disp_live_destroy(d->live);
		d->live = NULL;
		d->view = NULL;
		return err;
	}
	log_info("preview window: open (live camera and tracked model; sketch vs results after each take)");
	return 0;
}

static void free_playback(struct daemon *d)
{
	for (int i = 0; i < SCREEN_MAX_FIGURES; i++) {
		mo_motion_destroy(d->pb_motion[i]);
		d->pb_motion[i] = NULL;
	}
}

/* Sketch vs the textured results of take_dir, played in the window. */
static void open_playback(struct daemon *d, const char *take_dir, const char *sketch)
{
	struct disp_config cfg = { .mode = DISP_WINDOW, .width = WIN_W, .height = WIN_H,
				   .title = "mocapd: sketch vs results" };
	char path[2200], name[32];
	int n = 0;

	free_playback(d);
	if (mo_bvh_read(sketch, NULL, &d->pb_motion[n]) == 0)
		n++;
	for (int i = 1; n < SCREEN_MAX_FIGURES; i++) {
		snprintf(path, sizeof(path), "%s/textured-%d.bvh", take_dir, i);
		if (access(path, R_OK) || mo_bvh_read(path, NULL, &d->pb_motion[n]))
			break;
		n++;
	}
	if (n < 2) {
		log_warn("preview window: %s has no textured results to play", take_dir);
		free_playback(d);
		return;
	}
	disp_close(d->view);
	d->view = NULL;
	if (disp_open(&cfg, &d->view)) {
		log_warn("preview window: cannot open the playback window; back to live");
		free_playback(d);
		open_live(d);
		return;
	}
	disp_add_figure(d->view, d->pb_motion[0], "sketch", NULL);
	for (int i = 1; i < n; i++) {
		snprintf(name, sizeof(name), "result %d", i);
		disp_add_figure(d->view, d->pb_motion[i], name, NULL);
	}
	disp_set_layout(d->view, DISP_SIDE_BY_SIDE);
	disp_seek(d->view, 0);
	disp_play(d->view, true);
	d->playback = true;
	d->playback_until = now_ns() + (int64_t)(2 * disp_duration(d->view) * 1e9) + 1000000000;
	atomic_fetch_add(&d->playbacks, 1);
	log_info("preview window: playing the sketch vs %d results of %s", n - 1, strrchr(take_dir, '/') + 1);
}

void screen_live(struct daemon *d)
{
	if (!d->view || !d->playback)
		return;
	disp_close(d->view);
	d->view = NULL;
	free_playback(d);
	if (open_live(d)) {
		log_warn("preview window: cannot reopen the live window: headless from now on");
		d->view = NULL;
	}
}

int screen_step(struct daemon *d)
{
	char dir[2048] = "", sketch[1024] = "";

	if (!d->view)
		return 0;
	/* At most about 60 draws a second, however often socket traffic wakes the loop. */
	int64_t now = now_ns();
	if (now - d->last_draw_ns < 15000000)
		return 0;
	d->last_draw_ns = now;
	pthread_mutex_lock(&d->mu);
	if (d->preview_pending) {
		snprintf(dir, sizeof(dir), "%s", d->preview_dir);
		snprintf(sketch, sizeof(sketch), "%s", d->preview_sketch);
		d->preview_pending = false;
	}
	pthread_mutex_unlock(&d->mu);
	if (*dir && !d->take)
		open_playback(d, dir, sketch);
	if (d->playback && (now_ns() > d->playback_until || d->take))
		screen_live(d);
	if (!d->view)
		return 0;
	if (!d->playback) {
		struct disp_status st = { .result = -1, .quality = atomic_load(&d->quality_milli) / 1000.0 };

		pthread_mutex_lock(&d->mu);
		st.state = d->take ? DISP_RECORDING : atomic_load(&d->jobs_pending) ? DISP_PROCESSING : DISP_IDLE;
		if (d->take) {
			snprintf(st.take, sizeof(st.take), "%s", d->take->name);
			st.take_s = (double)(now_ns() - d->take->start_ns) * 1e-9;
		}
		snprintf(st.message, sizeof(st.message), "%s", d->stage->body ? "kinematic-chain tracking"
			 : "no body tracker (see status)");
		pthread_mutex_unlock(&d->mu);
		disp_live_set_status(d->live, &st);
	}
	int rc = disp_step(d->view, false);
	if (rc == 1 && d->playback) {
		screen_live(d);   /* closing the playback window returns to live */
		return 0;
	}
	return rc;
}

void screen_take_textured(struct daemon *d, const char *take_dir, const char *sketch)
{
	if (!d->live)
		return;
	pthread_mutex_lock(&d->mu);
	snprintf(d->preview_dir, sizeof(d->preview_dir), "%s", take_dir);
	snprintf(d->preview_sketch, sizeof(d->preview_sketch), "%s", sketch);
	d->preview_pending = true;
	pthread_mutex_unlock(&d->mu);
}

void screen_close(struct daemon *d)
{
	disp_close(d->view);
	d->view = NULL;
	free_playback(d);
	/* The pipeline threads are joined by now: nobody puts frames any more. */
	disp_live_destroy(d->live);
	d->live = NULL;
}
