/* SPDX-License-Identifier: MIT */
/* The libcamera seam on a machine without cameras: it must say so cleanly (no crash, no leak,
 * no hang), both when opening and when listing. Real capture through libcamera cannot be
 * exercised here (no camera, no virtual pipeline handler in Debian's libcamera 0.0.3). */
#include "capture/capture.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "tests/check.h"

int main(void)
{
	struct cap_source *src = NULL;
	int err = cap_open(&(struct cap_config){ .uri = "libcamera:" }, &src);
	char buf[4096] = { 0 };
	FILE *fp;

	if (err == -EPROTONOSUPPORT)
		SKIP("built without libcamera (pkg-config found none)");
	if (err == 0) {
		/* A machine with a camera: take one frame. */
		const struct frame *f;
		CHECK(cap_next(src, 5000, &f) == 0 && f->width > 0 && f->luma);
		cap_release(src, f);
		cap_close(src);
		return 0;
	}
	CHECK(err == -ENODEV && src == NULL);
	CHECK(cap_open(&(struct cap_config){ .uri = "libcamera:/no/such/camera" }, &src) == -ENODEV);
	fp = fmemopen(buf, sizeof(buf) - 1, "w");
	CHECK(fp);
	CHECK(cap_list_devices(fp, &(struct cap_listing_options){ .controls = false }) == 0);
	fclose(fp);
	CHECK(strstr(buf, "libcamera:") == NULL);
	return 0;
}
