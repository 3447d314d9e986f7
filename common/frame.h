/* SPDX-License-Identifier: MIT */
/* frame: one captured image as every stage sees it (DESIGN.md "Frames"). */
#pragma once
#include <stddef.h>
#include <stdint.h>

struct frame {
	const uint8_t *luma;     /* 8-bit luma plane, values as the camera sent them */
	const uint8_t *cb, *cr;  /* optional 4:2:0 chroma for preview, or NULL */
	unsigned width, height;
	size_t stride;           /* bytes between luma rows */
	size_t chroma_stride;    /* bytes between chroma rows, 0 without chroma */
	int64_t timestamp_ns;    /* CLOCK_MONOTONIC capture time, from the driver when it gives one */
	uint64_t sequence;       /* frame number as the source counts it */
	uint32_t dropped;        /* frames the source dropped just before this one */
	uint32_t flags;          /* FRAME_* below */
	uint64_t tag;            /* the capturing program's label, carried along with the frame
				  * (cap_ring copies it); sources leave it 0. mocapd: which take */
};

/* The stream was interrupted before this frame (camera unplugged and back, clip looped):
 * do not treat it as the successor of the previous frame. */
#define FRAME_GAP 1u

/* Bytes of the luma plane. */
static inline size_t frame_luma_bytes(const struct frame *f)
{
	return f->stride * f->height;
}
