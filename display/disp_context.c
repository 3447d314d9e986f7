/* SPDX-License-Identifier: MIT */
/* disp_context: the OpenGL 3.3 core context: a GLFW window, or offscreen through EGL's
 * surfaceless platform (Mesa; needs no X server), falling back to a hidden GLFW window. */
#include "display/disp_private.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <GLFW/glfw3.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "display"
#include "common/log.h"
#include "common/xalloc.h"

struct disp_context {
	GLFWwindow *window;
	EGLDisplay egl_dpy;
	EGLContext egl_ctx;
	const char *backend;
};

/* GLFW reports errors through a callback; keep the last one so that the single log line
 * we print says why the window could not open. The buffer is GLFW's, which is global
 * anyway (one GLFW per process). */
static char glfw_last_error[256];

static void glfw_error(int code, const char *msg)
{
	snprintf(glfw_last_error, sizeof(glfw_last_error), "%s (0x%x)", msg, code);
}

static int open_egl(struct disp_context *c)
{
	PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
		(PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
	const char *client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
	EGLint major, minor;

	if (!get_display || !client || !strstr(client, "EGL_MESA_platform_surfaceless"))
		return -ENODEV;
	c->egl_dpy = get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, NULL);
	if (c->egl_dpy == EGL_NO_DISPLAY || !eglInitialize(c->egl_dpy, &major, &minor)) {
		c->egl_dpy = EGL_NO_DISPLAY;
		return -ENODEV;
	}
	const char *ext = eglQueryString(c->egl_dpy, EGL_EXTENSIONS);
	if (!ext || !strstr(ext, "EGL_KHR_surfaceless_context") ||
	    !strstr(ext, "EGL_KHR_no_config_context") || !eglBindAPI(EGL_OPENGL_API))
		return -ENODEV;
	static const EGLint attrs[] = {
		EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
		EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE,
	};
	c->egl_ctx = eglCreateContext(c->egl_dpy, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attrs);
	if (c->egl_ctx == EGL_NO_CONTEXT)
		return -ENODEV;
	if (!eglMakeCurrent(c->egl_dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, c->egl_ctx))
		return -ENODEV;
	c->backend = "egl";
	return 0;
}

static int open_glfw(struct disp_context *c, bool visible, unsigned w, unsigned h,
		     const char *title, bool fullscreen)
{
	glfwSetErrorCallback(glfw_error);
	if (!glfwInit())
		return -ENODEV;
	glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
	glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
	glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
	glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
	glfwWindowHint(GLFW_VISIBLE, visible ? GLFW_TRUE : GLFW_FALSE);
	/* We draw into our own multisampled framebuffer; the window's needs nothing extra. */
	glfwWindowHint(GLFW_SAMPLES, 0);
	glfwWindowHint(GLFW_DEPTH_BITS, 0);
	glfwWindowHint(GLFW_STENCIL_BITS, 0);
	GLFWmonitor *mon = NULL;
	if (fullscreen && visible) {
		mon = glfwGetPrimaryMonitor();
		const GLFWvidmode *mode = mon ? glfwGetVideoMode(mon) : NULL;
		if (mode)
			w = (unsigned)mode->width, h = (unsigned)mode->height;
	}
	c->window = glfwCreateWindow((int)w, (int)h, title, mon, NULL);
	if (!c->window)
		return -ENODEV;
	glfwMakeContextCurrent(c->window);
	glfwSwapInterval(1);
	c->backend = visible ? "glfw" : "glfw-hidden";
	return 0;
}

int ctx_open(enum disp_mode mode, unsigned width, unsigned height, const char *title,
	     bool fullscreen, struct disp_context **out)
{
	struct disp_context *c = xcalloc(1, sizeof(*c));
	int err = -ENODEV;

	c->egl_dpy = EGL_NO_DISPLAY;
	c->egl_ctx = EGL_NO_CONTEXT;
	glfw_last_error[0] = 0;
	if (mode == DISP_OFFSCREEN) {
		/* MOCAP_DISPLAY_BACKEND=glfw forces the hidden window (tests compare the two). */
		const char *force = getenv("MOCAP_DISPLAY_BACKEND");
		if (!force || strcmp(force, "glfw"))
			err = open_egl(c);
		if (err < 0 && (!force || strcmp(force, "egl"))) {
			c->egl_dpy = EGL_NO_DISPLAY;
			err = open_glfw(c, false, width, height, title, false);
		}
		if (err < 0)
			log_error("no offscreen OpenGL 3.3: EGL surfaceless failed and %s",
				  glfw_last_error[0] ? glfw_last_error : "no hidden GLFW window");
	} else {
		err = open_glfw(c, true, width, height, title, fullscreen);
		if (err < 0)
			log_error("no display to open a window on: %s (--snapshot/--movie render "
				  "without one)",
				  glfw_last_error[0] ? glfw_last_error : "no OpenGL 3.3 context");
	}
	if (err < 0) {
		ctx_close(c);
		return err;
	}
	log_debug("GL %s on %s via %s", (const char *)glGetString(GL_VERSION),
		  (const char *)glGetString(GL_RENDERER), c->backend);
	*out = c;
	return 0;
}

void ctx_close(struct disp_context *c)
{
	if (!c)
		return;
	if (c->egl_dpy != EGL_NO_DISPLAY) {
		eglMakeCurrent(c->egl_dpy, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
		if (c->egl_ctx != EGL_NO_CONTEXT)
			eglDestroyContext(c->egl_dpy, c->egl_ctx);
		/* No eglTerminate: the display is a per-process singleton that the next
		 * disp_open initialises again for free, and Mesa 22's teardown of it leaks
		 * (LeakSanitizer reports it from the unloaded driver). */
		eglReleaseThread();
	}
	if (c->window)
		glfwDestroyWindow(c->window);
	/* No glfwTerminate: GLFW stays initialised for the next window (glfwInit is then
	 * free), and its terminate unloads Mesa's driver, which leaks on unload in Mesa 22
	 * (LeakSanitizer reports it). The X connection closes with the process. */
	free(c);
}

struct GLFWwindow *ctx_window(struct disp_context *c)
{
	return c->window;
}

const char *ctx_backend(const struct disp_context *c)
{
	return c->backend;
}
