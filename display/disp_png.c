/* SPDX-License-Identifier: MIT */
/* disp_png: 8-bit RGB PNG files for snapshots (written atomically) and for tests to read. */
#include "display/display.h"

#include <errno.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "display"
#include "common/atomic_file.h"
#include "common/log.h"
#include "common/xalloc.h"

int disp_write_png(const char *path, const uint8_t *rgb, unsigned width, unsigned height)
{
	struct atomic_file af = { 0 };
	png_structp png = NULL;
	png_infop info = NULL;
	int err = atomic_file_open(&af, path);

	if (err < 0)
		return err;
	png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
	info = png ? png_create_info_struct(png) : NULL;
	if (!info) {
		log_error("%s: libpng could not start", path);
		err = -ENOMEM;
		goto fail;
	}
	if (setjmp(png_jmpbuf(png))) {
		log_error("%s: PNG encoding failed", path);
		err = -EIO;
		goto fail;
	}
	png_init_io(png, af.fp);
	/* Level 6 of zlib: snapshots of flat-shaded scenes compress well and quickly. */
	png_set_compression_level(png, 6);
	png_set_IHDR(png, info, width, height, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
		     PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
	png_write_info(png, info);
	for (unsigned y = 0; y < height; y++)
		png_write_row(png, rgb + (size_t)y * width * 3);
	png_write_end(png, NULL);
	png_destroy_write_struct(&png, &info);
	return atomic_file_commit(&af);
fail:
	png_destroy_write_struct(&png, &info);
	atomic_file_abort(&af);
	return err;
}

int disp_read_png(const char *path, uint8_t **rgb, unsigned *width, unsigned *height)
{
	png_image img;

	memset(&img, 0, sizeof(img));
	img.version = PNG_IMAGE_VERSION;
	if (!png_image_begin_read_from_file(&img, path)) {
		log_error("%s: %s", path, img.message);
		return -EINVAL;
	}
	img.format = PNG_FORMAT_RGB;
	uint8_t *buf = xmalloc(PNG_IMAGE_SIZE(img));
	if (!png_image_finish_read(&img, NULL, buf, 0, NULL)) {
		log_error("%s: %s", path, img.message);
		free(buf);
		png_image_free(&img);
		return -EINVAL;
	}
	*rgb = buf;
	*width = img.width;
	*height = img.height;
	return 0;
}
