/* SPDX-License-Identifier: MIT */
/* preview: what a take's preview shows, sketch beside the first textured result, as
 * images in the take (headless, offscreen through display/'s EGL path), and the check that
 * the software renderer can run here at all. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "common/log.h"
#include "common/xalloc.h"
#include "display/display.h"
#include "motion/motion.h"

bool preview_jit_allowed(void)
{
	/* llvmpipe compiles its shaders to machine code in memory it writes then runs; under
	 * systemd's MemoryDenyWriteExecute=yes that mapping fails and Mesa may abort, which
	 * would take the daemon with it. Ask once, the way the JIT would. */
	void *p = mmap(NULL, 4096, PROT_READ | PROT_WRITE | PROT_EXEC, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);

	if (p == MAP_FAILED)
		return false;
	munmap(p, 4096);
	return true;
}

int take_preview(const char *take_dir, const char *sketch_path, char *record, size_t record_len)
{
	int64_t t0 = now_ns();
	char path[2200], why[300] = "";
	struct mo_motion *sketch = NULL, *result = NULL;
	struct disp_view *v = NULL;
	uint8_t *rgb = NULL;
	const unsigned w = 960, h = 540;
	const double at[3] = { 0.25, 0.5, 0.75 };  /* of the sketch's length */
	int err = 0, written = 0;

	if (!preview_jit_allowed()) {
		snprintf(record, record_len, "{\"skipped\": \"memory that is written and executed is "
			 "forbidden here (systemd MemoryDenyWriteExecute=yes), and the software renderer's "
			 "JIT needs it\"}");
		return -EPERM;
	}
	snprintf(path, sizeof(path), "%s/textured-1.bvh", take_dir);
	if ((err = mo_bvh_read(sketch_path, NULL, &sketch)) || (err = mo_bvh_read(path, NULL, &result))) {
		snprintf(why, sizeof(why), "cannot read the sketch or textured-1.bvh");
		goto done;
	}
	struct disp_config cfg = { .mode = DISP_OFFSCREEN, .width = w, .height = h, .title = "mocapd preview" };
	if ((err = disp_open(&cfg, &v))) {
		snprintf(why, sizeof(why), "no offscreen renderer (see the log)");
		goto done;
	}
	disp_add_figure(v, sketch, "sketch", NULL);
	disp_add_figure(v, result, "enhanced", NULL);
	disp_set_layout(v, DISP_SIDE_BY_SIDE);
	rgb = xmalloc((size_t)w * h * 3);
	for (int i = 0; i < 3; i++) {
		disp_seek(v, at[i] * disp_duration(v));
		snprintf(path, sizeof(path), "%s/preview-%d.png", take_dir, i + 1);
		if ((err = disp_render_rgb(v, rgb)) || (err = disp_write_png(path, rgb, w, h))) {
			snprintf(why, sizeof(why), "rendering %s failed", path);
			goto done;
		}
		written++;
	}
done:
	if (err)
		snprintf(record, record_len, "{\"ms\": %.1f, \"images\": %d, \"error\": \"%s\"}",
			 (double)(now_ns() - t0) * 1e-6, written, why);
	else
		snprintf(record, record_len, "{\"ms\": %.1f, \"images\": %d, \"size\": \"%ux%u\", "
			 "\"shows\": \"sketch beside textured-1 at 1/4, 1/2, 3/4 of the sketch\"}",
			 (double)(now_ns() - t0) * 1e-6, written, w, h);
	disp_close(v);
	free(rgb);
	mo_motion_destroy(sketch);
	mo_motion_destroy(result);
	return err;
}
