/* SPDX-License-Identifier: MIT */
/* cap_pixfmt: luma out of the camera formats, byte for byte (no range conversion). */
#include "capture/capture.h"

#include <string.h>

#if defined(__SSE2__)
#include <immintrin.h>

/* AVX2 where the CPU has it (chosen at run time: the build targets baseline x86-64). */
__attribute__((target("avx2"))) static void every_other_avx2(const uint8_t *restrict src,
							      uint8_t *restrict dst, unsigned width,
							      unsigned first)
{
	const __m256i mask = _mm256_set1_epi16(0x00ff);
	unsigned x = 0;

	for (; x + 32 <= width; x += 32) {
		const __m256i *p = (const __m256i *)(const void *)(src + 2 * x);
		__m256i a = _mm256_loadu_si256(p), b = _mm256_loadu_si256(p + 1);
		if (first) {
			a = _mm256_srli_epi16(a, 8);
			b = _mm256_srli_epi16(b, 8);
		} else {
			a = _mm256_and_si256(a, mask);
			b = _mm256_and_si256(b, mask);
		}
		/* packus works per 128-bit lane: put the lanes back in order. */
		__m256i packed = _mm256_permute4x64_epi64(_mm256_packus_epi16(a, b), 0xd8);
		_mm256_storeu_si256((__m256i *)(void *)(dst + x), packed);
	}
	for (; x < width; x++)
		dst[x] = src[2 * (size_t)x + first];
}

/* Every other byte from src + first (0: YUYV, 1: UYVY). SSE2 is part of x86-64: 16 pixels
 * per step as mask-or-shift then packus; at memory speed, like memcpy. */
static void every_other_sse2(const uint8_t *restrict src, uint8_t *restrict dst, unsigned width,
			     unsigned first)
{
	const __m128i mask = _mm_set1_epi16(0x00ff);
	unsigned x = 0;

	for (; x + 32 <= width; x += 32) {
		const __m128i *p = (const __m128i *)(const void *)(src + 2 * x);
		__m128i a = _mm_loadu_si128(p), b = _mm_loadu_si128(p + 1);
		__m128i c = _mm_loadu_si128(p + 2), d = _mm_loadu_si128(p + 3);
		if (first) {
			a = _mm_srli_epi16(a, 8);
			b = _mm_srli_epi16(b, 8);
			c = _mm_srli_epi16(c, 8);
			d = _mm_srli_epi16(d, 8);
		} else {
			a = _mm_and_si128(a, mask);
			b = _mm_and_si128(b, mask);
			c = _mm_and_si128(c, mask);
			d = _mm_and_si128(d, mask);
		}
		_mm_storeu_si128((__m128i *)(void *)(dst + x), _mm_packus_epi16(a, b));
		_mm_storeu_si128((__m128i *)(void *)(dst + x + 16), _mm_packus_epi16(c, d));
	}
	for (; x < width; x++)
		dst[x] = src[2 * (size_t)x + first];
}
static void every_other(const uint8_t *restrict src, uint8_t *restrict dst, unsigned width,
			unsigned first)
{
	if (__builtin_cpu_supports("avx2"))
		every_other_avx2(src, dst, width, first);
	else
		every_other_sse2(src, dst, width, first);
}
#else
/* Portable: four pixels per 64-bit word, the even (or odd) bytes packed together. */
static void every_other(const uint8_t *restrict src, uint8_t *restrict dst, unsigned width,
			unsigned first)
{
	unsigned x = 0;

	for (; x + 4 <= width; x += 4) {
		uint64_t w, v;
		uint32_t out;
		memcpy(&w, src + 2 * (size_t)x, 8);
		v = (first ? w >> 8 : w) & 0x00ff00ff00ff00ffULL;      /* little-endian byte order */
		v = (v | (v >> 8)) & 0x0000ffff0000ffffULL;
		v = (v | (v >> 16)) & 0x00000000ffffffffULL;
		out = (uint32_t)v;
		memcpy(dst + x, &out, 4);
	}
	for (; x < width; x++)
		dst[x] = src[2 * (size_t)x + first];
}
#endif

void cap_luma_from_yuyv(const uint8_t *src, size_t src_stride, unsigned width, unsigned height,
			uint8_t *dst, size_t dst_stride)
{
	for (unsigned y = 0; y < height; y++)
		every_other(src + y * src_stride, dst + y * dst_stride, width, 0);
}

void cap_luma_from_uyvy(const uint8_t *src, size_t src_stride, unsigned width, unsigned height,
			uint8_t *dst, size_t dst_stride)
{
	for (unsigned y = 0; y < height; y++)
		every_other(src + y * src_stride, dst + y * dst_stride, width, 1);
}

void cap_copy_plane(const uint8_t *src, size_t src_stride, unsigned width, unsigned height,
		    uint8_t *dst, size_t dst_stride)
{
	if (src_stride == width && dst_stride == width) {
		memcpy(dst, src, (size_t)width * height);
		return;
	}
	for (unsigned y = 0; y < height; y++)
		memcpy(dst + y * dst_stride, src + y * src_stride, width);
}
