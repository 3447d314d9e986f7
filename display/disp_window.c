/* SPDX-License-Identifier: MIT */
/* disp_window: the interactive loop: GLFW events (keys, orbit drag, zoom, timeline
 * scrubbing), playback clock, and presenting the resolved frame. Thread: main. */
#include "display/disp_private.h"

#include <GLFW/glfw3.h>
#include <errno.h>
#include <stdlib.h>

#include "common/xalloc.h"

struct input {
	struct disp_view *v;
	bool dragging, scrubbing;
	double last_x, last_y;
	int win_x, win_y, win_w, win_h;   /* windowed geometry to return to from full screen */
	bool dirty;                       /* something changed: draw even when paused */
	double last_t;                    /* glfwGetTime() of the last step */
};

/* Cursor position in framebuffer pixels (differs from window units on HiDPI screens). */
static void cursor_fb(GLFWwindow *w, double x, double y, float *fx, float *fy)
{
	int ww, wh, fw, fh;

	glfwGetWindowSize(w, &ww, &wh);
	glfwGetFramebufferSize(w, &fw, &fh);
	*fx = (float)(ww > 0 ? x * fw / ww : x);
	*fy = (float)(wh > 0 ? y * fh / wh : y);
}

static bool on_timeline(const struct disp_view *v, float x, float y)
{
	float r[4];

	hud_timeline_rect(v, r);
	return !v->cfg.live && x >= r[0] - r[3] && x <= r[2] + r[3] && fabsf(y - r[1]) <= r[3];
}

static void scrub(struct disp_view *v, float x)
{
	float r[4];

	hud_timeline_rect(v, r);
	float f = (x - r[0]) / (r[2] - r[0]);
	view_seek_clamped(v, (f < 0 ? 0 : f > 1 ? 1 : f) * v->duration);
}

static double frame_time(const struct disp_view *v)
{
	return v->n_fig && v->fig[0].m->frame_time > 0 ? v->fig[0].m->frame_time : 1.0 / 30;
}

static void toggle_fullscreen(GLFWwindow *w, struct input *in)
{
	GLFWmonitor *mon = glfwGetWindowMonitor(w);

	if (mon) {
		glfwSetWindowMonitor(w, NULL, in->win_x, in->win_y, in->win_w, in->win_h, 0);
		return;
	}
	mon = glfwGetPrimaryMonitor();
	const GLFWvidmode *mode = mon ? glfwGetVideoMode(mon) : NULL;
	if (!mode)
		return;
	glfwGetWindowPos(w, &in->win_x, &in->win_y);
	glfwGetWindowSize(w, &in->win_w, &in->win_h);
	glfwSetWindowMonitor(w, mon, 0, 0, mode->width, mode->height, mode->refreshRate);
}

static void on_key(GLFWwindow *w, int key, int scancode, int action, int mods)
{
	struct input *in = glfwGetWindowUserPointer(w);
	struct disp_view *v = in->v;

	(void)scancode;
	if (action == GLFW_RELEASE)
		return;
	in->dirty = true;
	switch (key) {
	case GLFW_KEY_ESCAPE:
	case GLFW_KEY_Q:
		glfwSetWindowShouldClose(w, GLFW_TRUE);
		break;
	case GLFW_KEY_SPACE:
		if (!v->playing && v->time >= v->duration)
			v->time = 0;
		v->playing = !v->playing;
		break;
	case GLFW_KEY_RIGHT:
		v->playing = false;
		view_seek_clamped(v, v->time + frame_time(v) * ((mods & GLFW_MOD_SHIFT) ? 10 : 1));
		break;
	case GLFW_KEY_LEFT:
		v->playing = false;
		view_seek_clamped(v, v->time - frame_time(v) * ((mods & GLFW_MOD_SHIFT) ? 10 : 1));
		break;
	case GLFW_KEY_HOME:
		view_seek_clamped(v, 0);
		break;
	case GLFW_KEY_END:
		view_seek_clamped(v, v->duration);
		break;
	case GLFW_KEY_UP:
	case GLFW_KEY_EQUAL:
	case GLFW_KEY_KP_ADD:
		if (v->speed < 4)
			v->speed *= 2;
		break;
	case GLFW_KEY_DOWN:
	case GLFW_KEY_MINUS:
	case GLFW_KEY_KP_SUBTRACT:
		if (v->speed > 0.126)
			v->speed /= 2;
		break;
	case GLFW_KEY_L:
		v->loop = !v->loop;
		break;
	case GLFW_KEY_O:
		disp_set_layout(v, v->layout == DISP_OVERLAID ? DISP_SIDE_BY_SIDE : DISP_OVERLAID);
		break;
	case GLFW_KEY_R:
		view_reset_camera(v);
		break;
	case GLFW_KEY_F:
	case GLFW_KEY_F11:
		toggle_fullscreen(w, in);
		break;
	case GLFW_KEY_H:
	case GLFW_KEY_F1:
		v->help = !v->help;
		break;
	case GLFW_KEY_ENTER:
	case GLFW_KEY_KP_ENTER:
		if (v->cfg.live && action == GLFW_PRESS)
			disp_live_push_event(v->cfg.live, DISP_EV_TAKE_TOGGLE);
		break;
	case GLFW_KEY_TAB:
	case GLFW_KEY_N:
	case GLFW_KEY_P:
		if (v->cfg.live && action == GLFW_PRESS)
			disp_live_push_event(v->cfg.live,
					     key == GLFW_KEY_P || (mods & GLFW_MOD_SHIFT) ?
						     DISP_EV_RESULT_PREV : DISP_EV_RESULT_NEXT);
		break;
	default:
		in->dirty = false;
		break;
	}
}

static void on_button(GLFWwindow *w, int button, int action, int mods)
{
	struct input *in = glfwGetWindowUserPointer(w);
	double x, y;
	float fx, fy;

	(void)mods;
	if (button != GLFW_MOUSE_BUTTON_LEFT)
		return;
	glfwGetCursorPos(w, &x, &y);
	cursor_fb(w, x, y, &fx, &fy);
	if (action == GLFW_PRESS) {
		if (on_timeline(in->v, fx, fy)) {
			in->scrubbing = true;
			scrub(in->v, fx);
		} else {
			in->dragging = true;
		}
		in->last_x = x, in->last_y = y;
	} else {
		in->dragging = in->scrubbing = false;
	}
	in->dirty = true;
}

static void on_cursor(GLFWwindow *w, double x, double y)
{
	struct input *in = glfwGetWindowUserPointer(w);
	struct disp_view *v = in->v;

	if (in->scrubbing) {
		float fx, fy;
		cursor_fb(w, x, y, &fx, &fy);
		scrub(v, fx);
		in->dirty = true;
	} else if (in->dragging) {
		v->orbit.yaw -= (float)(x - in->last_x) * 0.008f;
		v->orbit.pitch += (float)(y - in->last_y) * 0.006f;
		/* Keep the eye above the floor and short of straight down. */
		if (v->orbit.pitch < -0.14f)
			v->orbit.pitch = -0.14f;
		if (v->orbit.pitch > 1.25f)
			v->orbit.pitch = 1.25f;
		in->dirty = true;
	}
	in->last_x = x, in->last_y = y;
}

static void on_scroll(GLFWwindow *w, double dx, double dy)
{
	struct input *in = glfwGetWindowUserPointer(w);

	(void)dx;
	in->v->orbit.zoom *= powf(0.9f, (float)dy);
	if (in->v->orbit.zoom < 0.2f)
		in->v->orbit.zoom = 0.2f;
	if (in->v->orbit.zoom > 6)
		in->v->orbit.zoom = 6;
	in->dirty = true;
}

static void on_resize(GLFWwindow *w, int width, int height)
{
	struct input *in = glfwGetWindowUserPointer(w);

	(void)width, (void)height;
	in->dirty = true;
}

static struct input *window_input(struct disp_view *v, GLFWwindow *w)
{
	struct input *in = v->input;

	if (in)
		return in;
	in = xcalloc(1, sizeof(*in));
	in->v = v;
	in->dirty = true;
	v->input = in;
	glfwSetWindowUserPointer(w, in);
	glfwSetKeyCallback(w, on_key);
	glfwSetMouseButtonCallback(w, on_button);
	glfwSetCursorPosCallback(w, on_cursor);
	glfwSetScrollCallback(w, on_scroll);
	glfwSetFramebufferSizeCallback(w, on_resize);
	glfwGetWindowPos(w, &in->win_x, &in->win_y);
	glfwGetWindowSize(w, &in->win_w, &in->win_h);
	in->last_t = glfwGetTime();
	return in;
}

void window_input_free(struct disp_view *v)
{
	free(v->input);
	v->input = NULL;
}

int disp_step(struct disp_view *v, bool wait)
{
	GLFWwindow *w = ctx_window(v->ctx);

	if (!w || v->cfg.mode != DISP_WINDOW)
		return -EINVAL;
	struct input *in = window_input(v, w);
	/* Paused with nothing to update: sleep in the event wait instead of spinning. */
	if (wait && !v->playing && !in->dirty && !v->cfg.live)
		glfwWaitEventsTimeout(0.25);
	else
		glfwPollEvents();
	double now = glfwGetTime(), dt = now - in->last_t;
	in->last_t = now;
	if (v->playing) {
		v->time += dt * v->speed;
		if (v->time > v->duration) {
			if (v->loop && v->duration > 0) {
				v->time = fmod(v->time, v->duration);
			} else {
				v->time = v->duration;
				v->playing = false;
			}
		}
	}
	if (glfwWindowShouldClose(w)) {
		if (v->cfg.live)
			disp_live_push_event(v->cfg.live, DISP_EV_QUIT);
		return 1;
	}
	int fw, fh;
	glfwGetFramebufferSize(w, &fw, &fh);
	if (fw <= 0 || fh <= 0)   /* minimised */
		return 0;
	v->w = (unsigned)fw, v->h = (unsigned)fh;
	int err = view_draw(v);
	if (err < 0)
		return err;
	glBindFramebuffer(GL_READ_FRAMEBUFFER, v->fbo_rs);
	glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
	glBlitFramebuffer(0, 0, fw, fh, 0, 0, fw, fh, GL_COLOR_BUFFER_BIT, GL_NEAREST);
	glfwSwapBuffers(w);
	in->dirty = false;
	return 0;
}

void disp_play(struct disp_view *v, bool playing)
{
	v->playing = playing;
}

int disp_run(struct disp_view *v)
{
	int rc;

	if (!ctx_window(v->ctx) || v->cfg.mode != DISP_WINDOW)
		return -EINVAL;
	v->playing = v->cfg.live == NULL;
	while ((rc = disp_step(v, true)) == 0)
		;
	return rc < 0 ? rc : 0;
}
