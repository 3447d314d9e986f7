/* SPDX-License-Identifier: MIT */
/* display: the preview: 3D figures from BVH, the live camera frame with the tracker's
 * overlay, and headless snapshots/movies rendered exactly as the window shows them.
 *
 * Two parts:
 *  - struct disp_live: a thread-safe hand-over from the pipeline (latest camera frame,
 *    latest pose + 2D overlay, status line), written by the daemon's threads and read by
 *    the view. Producers never wait for the view: each side owns its own buffer and they
 *    only swap pointers under a mutex (triple buffering), so a producer is held for the
 *    length of a pointer swap at most. No GL here: it can be created before any window.
 *  - struct disp_view: the OpenGL renderer with its context: a GLFW window, or offscreen
 *    (EGL surfaceless when Mesa offers it, else a hidden GLFW window). Every frame is drawn
 *    into the same multisampled framebuffer in both modes, so a snapshot is what the window
 *    shows at that size. Thread: the thread that opened it, and for a window that must be
 *    the main thread (GLFW requires it). */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "common/frame.h"
#include "motion/motion.h"

/* ---- live hand-over (no GL; Thread: any unless noted) --------------------------------- */

#define DISP_MAX_OVERLAY 128     /* segments and joints of one 2D overlay */

/* A 2D primitive drawn over the camera frame, in camera-frame pixels (x right, y down). */
struct disp_segment {
	float a[2], b[2];
	float width_px;           /* outline width at the frame's scale; 0: 3 */
	float quality;            /* 0 lost .. 1 well tracked: coloured red -> yellow -> green */
};
struct disp_point {
	float p[2];
	float radius_px;          /* 0: 5 */
	float quality;
};
struct disp_overlay {
	int n_segments, n_points; /* up to DISP_MAX_OVERLAY each; more are dropped */
	struct disp_segment segments[DISP_MAX_OVERLAY];
	struct disp_point points[DISP_MAX_OVERLAY];
};

enum disp_state {
	DISP_IDLE, DISP_CALIBRATING, DISP_RECORDING, DISP_PROCESSING, DISP_PREVIEWING,
};
const char *disp_state_name(enum disp_state s);

struct disp_status {
	enum disp_state state;
	char take[64];            /* take name, "" none */
	double take_s;            /* duration of the take so far */
	double quality;           /* overall track quality 0..1, < 0 unknown */
	int result;               /* textured result shown (0-based), -1 none */
	int n_results;            /* P */
	char message[96];         /* one line of extra text, "" none */
};

/* What the view asks the daemon to do (keys pressed in the window). */
enum disp_event {
	DISP_EV_NONE,
	DISP_EV_TAKE_TOGGLE,      /* Enter: start a take, or stop the one recording */
	DISP_EV_RESULT_NEXT,      /* Tab / N: show the next of the P textured results */
	DISP_EV_RESULT_PREV,      /* Shift+Tab / P */
	DISP_EV_QUIT,             /* window closed */
};

struct disp_live_config {
	unsigned max_width, max_height;   /* largest camera frame; 0: 1920x1080 */
	int max_joints;                   /* largest skeleton; 0: 128 */
	int max_channels;                 /* channels of one pose; 0: 6 * max_joints */
};

struct disp_live;
/* Preallocates every buffer: the per-frame calls below never allocate. */
int disp_live_create(const struct disp_live_config *cfg, struct disp_live **out);
void disp_live_destroy(struct disp_live *l);   /* NULL is fine; no thread may still use it */

/* Copies the frame (luma, and chroma when present) into the producer's buffer and
 * publishes it, replacing any frame the view has not shown yet. Also counts the fps from
 * timestamps and the dropped frames. Returns 0, or -EINVAL if larger than max_*.
 * Thread: one producer at a time (the capture thread). */
int disp_live_put_frame(struct disp_live *l, const struct frame *f);

/* Publishes a pose: skeleton is a motion used for its joints only (n_joints <= max_joints;
 * copied when its joints differ from the last one's, which allocates: one skeleton a take),
 * values one frame of its channels; overlay may be NULL. image_ts_ns is the timestamp of
 * the frame the pose was tracked on. Returns 0 or -EINVAL.
 * Thread: one producer at a time (the tracker thread). */
int disp_live_put_pose(struct disp_live *l, const struct mo_motion *skeleton,
		       const double *values, const struct disp_overlay *overlay,
		       int64_t image_ts_ns);

/* Replaces the status line. Thread: any. */
void disp_live_set_status(struct disp_live *l, const struct disp_status *st);

/* Takes the oldest key event the view queued (up to 16 are kept), or DISP_EV_NONE.
 * Thread: any (the daemon polls it). */
enum disp_event disp_live_next_event(struct disp_live *l);
/* Queues an event (the view calls this; tests may too). Thread: any. */
void disp_live_push_event(struct disp_live *l, enum disp_event ev);

/* Counters, for the status line and tests. */
struct disp_live_stats {
	uint64_t frames_in;       /* put_frame calls accepted */
	uint64_t poses_in;
	uint64_t frames_shown;    /* distinct frames the view took */
	uint64_t dropped;         /* sum of frame->dropped */
	double fps;               /* from the last second of frame timestamps, 0 unknown */
};
void disp_live_get_stats(struct disp_live *l, struct disp_live_stats *out);

/* View side: the latest published frame and pose, swapped in if newer. The returned
 * pointers stay valid until the next disp_live_latest call; the producers never touch
 * them meanwhile. *frame and *pose are NULL until one was published. Thread: one consumer
 * (the view). */
struct disp_live_pose {
	const struct mo_motion *skeleton;  /* joints only, no frames */
	uint64_t skeleton_id;              /* changes when the producer's skeleton changes */
	const double *values;
	struct disp_overlay overlay;
	int64_t image_ts_ns;
	uint64_t serial;                   /* 1, 2, ... per put_pose */
};
struct disp_live_frame {
	struct frame frame;                /* planes point into the hand-over's buffers */
	uint64_t serial;
};
void disp_live_latest(struct disp_live *l, const struct disp_live_frame **frame,
		      const struct disp_live_pose **pose, struct disp_status *status);

/* ---- the view (OpenGL) ----------------------------------------------------------------- */

enum disp_mode {
	DISP_WINDOW,              /* a GLFW window; needs a display */
	DISP_OFFSCREEN,           /* no window: render into images */
};

struct disp_config {
	enum disp_mode mode;
	unsigned width, height;   /* window or image size in pixels; 0: 1280x720 */
	const char *title;        /* window title; NULL: "mocap view" */
	bool fullscreen;
	int samples;              /* multisampling; 1: off; 0: 4, except off for a window on a
				   * software renderer (llvmpipe), where it costs ~3x the time */
	struct disp_live *live;   /* show the live view from this hand-over (kept, not owned), or NULL */
};

struct disp_view;
/* Creates the GL context and resources. Without a display in DISP_WINDOW mode, or with no
 * working offscreen path, returns -ENODEV after one log line saying why. */
int disp_open(const struct disp_config *cfg, struct disp_view **out);
void disp_close(struct disp_view *v);    /* NULL is fine */

/* Adds a figure: the motion is kept (borrowed) until disp_close. rgb NULL picks the next
 * palette colour: sketch blue, enhanced purple (thesis fig 5.16), then orange, green, ...
 * name is copied. Returns the figure's index or a negative errno. */
int disp_add_figure(struct disp_view *v, const struct mo_motion *m, const char *name,
		    const float rgb[3]);
int disp_figure_count(const struct disp_view *v);
/* The figure's colour as it is drawn before lighting (0..1). */
void disp_figure_color(const struct disp_view *v, int figure, float rgb[3]);

enum disp_layout { DISP_SIDE_BY_SIDE, DISP_OVERLAID };
void disp_set_layout(struct disp_view *v, enum disp_layout layout);

/* Playback time. Every figure shows its frame nearest to time_s (clamped to its last
 * frame), so frame N of the first figure is at N * its frame_time. */
void disp_seek(struct disp_view *v, double time_s);
double disp_time(const struct disp_view *v);
/* Window playback rate: 1 real time, 2 twice as fast (0.125..4). */
void disp_set_speed(struct disp_view *v, double speed);
double disp_duration(const struct disp_view *v);   /* of the longest figure */
/* Frame index figure shows at the current time. */
size_t disp_figure_frame(const struct disp_view *v, int figure);

/* Renders the current state (3D view, or live view when configured) at the view's size
 * and reads it back: rgb holds width*height*3 bytes, top row first (NULL: render and wait
 * for the GPU only, what a window frame costs). Returns 0 or a negative errno. */
int disp_render_rgb(struct disp_view *v, uint8_t *rgb);
void disp_size(const struct disp_view *v, unsigned *width, unsigned *height);

/* Where a figure's joint is drawn at the current time, in pixels of the rendered image
 * (x right, y down from the top-left corner). Returns 0, or -ERANGE if it is behind the
 * camera. Also writes the joint's depth from the camera in world units (metres). */
int disp_project_joint(struct disp_view *v, int figure, int joint, double px[2],
		       double *depth);

/* Runs the window until it is closed (Esc, Q or the close button), playing from the
 * current time. Keys: Space play/pause, Left/Right step, Up/Down speed, L loop, O overlay /
 * side by side, R reset camera, F fullscreen, H help; mouse drag orbits, scroll zooms, a
 * click on the timeline seeks. With a live hand-over, Enter and Tab queue
 * DISP_EV_TAKE_TOGGLE / DISP_EV_RESULT_NEXT, and closing queues DISP_EV_QUIT.
 * Returns 0, or a negative errno (-EINVAL for an offscreen view). Thread: main. */
int disp_run(struct disp_view *v);
/* One turn of that loop, for callers with a loop of their own: handles pending events
 * (waiting up to 0.25 s for one if wait and nothing moves), advances playback, draws and
 * presents. Returns 0, 1 when the window was asked to close, or a negative errno.
 * Thread: main. */
int disp_step(struct disp_view *v, bool wait);
void disp_play(struct disp_view *v, bool playing);

/* ---- images ---------------------------------------------------------------------------- */

/* Writes an 8-bit RGB PNG through a temporary file and rename. Returns 0 or a negative
 * errno (logged). */
int disp_write_png(const char *path, const uint8_t *rgb, unsigned width, unsigned height);
/* Reads an 8-bit RGB or RGBA PNG (alpha dropped) into a malloc'ed buffer, for tests.
 * Returns 0 or a negative errno (logged). */
int disp_read_png(const char *path, uint8_t **rgb, unsigned *width, unsigned *height);
