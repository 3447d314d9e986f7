/* SPDX-License-Identifier: MIT */
/* display: the real window path under Xvfb (the test starts its own server with xvfb-run
 * -a): a frame presented in a GLFW window, read back from the screen, is pixel for pixel
 * the offscreen render of the same frame; the window survives a resize. */
#define GL_GLEXT_PROTOTYPES 1
#include "display/display.h"

#include <GL/gl.h>
#include <GLFW/glfw3.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tests/check.h"

#define W 320
#define H 200

/* Draws one frame of the take at frame 40 in a window and reads the window's pixels. */
static void window_frame(const struct mo_motion *m, uint8_t *rgb)
{
	/* Samples given: the window's default differs on a software renderer. */
	struct disp_config cfg = { .mode = DISP_WINDOW, .width = W, .height = H, .samples = 4 };
	struct disp_view *v = NULL;

	if (disp_open(&cfg, &v) < 0)
		SKIP("no GLFW window with OpenGL 3.3 under Xvfb");
	CHECK(disp_add_figure(v, m, "walk", NULL) == 0);
	disp_seek(v, 40 * m->frame_time);
	disp_play(v, false);
	CHECK(disp_step(v, false) == 0);
	unsigned w, h;
	disp_size(v, &w, &h);
	CHECK(w == W && h == H);   /* Xvfb has no window manager to resize it */
	/* Mesa keeps the back buffer through a swap on X11 (swrast copies it out), which
	 * reads the presented picture without racing the X server for the front one. */
	glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
	glReadBuffer(GL_BACK);
	glPixelStorei(GL_PACK_ALIGNMENT, 1);
	glReadPixels(0, 0, W, H, GL_RGB, GL_UNSIGNED_BYTE, rgb);
	CHECK(glGetError() == GL_NO_ERROR);
	for (int y = 0; y < H / 2; y++)
		for (int x = 0; x < W * 3; x++) {
			uint8_t t = rgb[y * W * 3 + x];
			rgb[y * W * 3 + x] = rgb[(H - 1 - y) * W * 3 + x];
			rgb[(H - 1 - y) * W * 3 + x] = t;
		}
	/* A resize: the next frame is drawn at the new framebuffer size. */
	glfwSetWindowSize(glfwGetCurrentContext(), 400, 300);
	for (int i = 0; i < 20; i++) {
		CHECK(disp_step(v, false) == 0);
		disp_size(v, &w, &h);
		if (w == 400 && h == 300)
			break;
		usleep(20000);
	}
	CHECK(w == 400 && h == 300);
	disp_close(v);
}

int main(int argc, char **argv)
{
	(void)argc;
	if (!getenv("MOCAP_TEST_XVFB")) {
		/* Our own X server on a free display number, whatever DISPLAY says. */
		setenv("MOCAP_TEST_XVFB", "1", 1);
		execlp("xvfb-run", "xvfb-run", "-a", "-s", "-screen 0 1024x768x24", argv[0],
		       (char *)NULL);
		SKIP("xvfb-run not found (Debian: xvfb, xauth)");
	}
	struct mo_motion *m = NULL;
	CHECK(mo_bvh_read(test_data_path("bvh/cmu_07_01_walk.bvh"), NULL, &m) == 0);
	uint8_t *win = malloc(W * H * 3), *off = malloc(W * H * 3);

	window_frame(m, win);

	struct disp_config cfg = { .mode = DISP_OFFSCREEN, .width = W, .height = H, .samples = 4 };
	struct disp_view *v = NULL;
	CHECK(disp_open(&cfg, &v) == 0);
	CHECK(disp_add_figure(v, m, "walk", NULL) == 0);
	disp_seek(v, 40 * m->frame_time);
	CHECK(disp_render_rgb(v, off) == 0);
	disp_close(v);

	size_t differ = 0;
	for (size_t i = 0; i < (size_t)W * H * 3; i++)
		differ += win[i] != off[i];
	if (differ) {
		char path[4096];
		snprintf(path, sizeof(path), "%s/window.png", test_tmpdir());
		disp_write_png(path, win, W, H);
		snprintf(path, sizeof(path), "%s/offscreen.png", test_tmpdir());
		disp_write_png(path, off, W, H);
	}
	if (differ)
		fprintf(stderr, "%zu of %d bytes differ between window and offscreen\n", differ,
			W * H * 3);
	CHECK(differ == 0);
	/* And it is a real picture, not two blank buffers. */
	size_t lit = 0;
	for (size_t i = 0; i < (size_t)W * H; i++)
		lit += off[3 * i + 2] > 150 && off[3 * i] < 120;   /* the blue figure */
	CHECK(lit > 200);
	free(win);
	free(off);
	mo_motion_destroy(m);
	return 0;
}
