/* SPDX-License-Identifier: MIT */
/* emu: the emulated V4L2 camera (a preloaded library; see v4l2emu.c). Shared between its files. */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* The clip the camera films: every frame as planar 4:2:0 (mono clips get neutral chroma). */
struct emu_clip {
	unsigned width, height, n_frames;
	uint8_t **y, **u, **v;   /* n_frames planes; chroma (width+1)/2 x (height+1)/2 */
};

/* Loads up to max_frames of a YUV4MPEG2 file (mono, 420*, 422, 444: resampled to 4:2:0).
 * Returns 0 or -1 with a message on stderr. Deliberately independent of capture/'s parser. */
int emu_clip_load(struct emu_clip *clip, const char *path, unsigned max_frames);

enum emu_fault { EMU_OK, EMU_CORRUPT, EMU_TRUNCATE };

/* Writes frame `index` of the clip, scaled (nearest) to w x h, in fourcc at dst (capacity cap).
 * bytesperline is the luma (or packed) row pitch. MJPEG: no_dht strips the Huffman tables,
 * fault damages the JPEG. Returns bytes written, or 0 if it does not fit. */
size_t emu_render(const struct emu_clip *clip, unsigned index, uint32_t fourcc, unsigned w,
		  unsigned h, size_t bytesperline, uint8_t *dst, size_t cap, bool no_dht,
		  enum emu_fault fault);
