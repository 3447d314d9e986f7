/* SPDX-License-Identifier: MIT */
/* Luma extraction byte for byte at awkward widths and strides; MJPEG to gray with and without
 * Huffman tables, at 1/2 scale, and corrupt, truncated or oversized input refused. */
#include "capture/capture.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <turbojpeg.h>

#include "tests/check.h"

static void packed(void)
{
	static const unsigned widths[] = { 1, 2, 15, 16, 17, 31, 32, 33, 64, 100, 641 };
	for (size_t i = 0; i < sizeof(widths) / sizeof(widths[0]); i++) {
		unsigned w = widths[i], h = 3;
		size_t sstride = 2 * (size_t)w + 6, dstride = w + 5;
		uint8_t *src = malloc(sstride * h), *dst = malloc(dstride * h);

		for (size_t k = 0; k < sstride * h; k++)
			src[k] = (uint8_t)(k * 37 + 11);
		memset(dst, 0xee, dstride * h);
		cap_luma_from_yuyv(src, sstride, w, h, dst, dstride);
		for (unsigned y = 0; y < h; y++) {
			for (unsigned x = 0; x < w; x++)
				CHECK(dst[y * dstride + x] == src[y * sstride + 2 * x]);
			CHECK(dst[y * dstride + w] == 0xee); /* nothing past the row */
		}
		cap_luma_from_uyvy(src, sstride, w, h, dst, dstride);
		for (unsigned y = 0; y < h; y++)
			for (unsigned x = 0; x < w; x++)
				CHECK(dst[y * dstride + x] == src[y * sstride + 2 * x + 1]);
		cap_copy_plane(src, sstride, w, h, dst, dstride);
		for (unsigned y = 0; y < h; y++)
			CHECK(!memcmp(dst + y * dstride, src + y * sstride, w));
		free(src);
		free(dst);
	}
}

static unsigned char *encode(const uint8_t *gray, int w, int h, unsigned long *len)
{
	tjhandle tj = tjInitCompress();
	unsigned char *jpeg = NULL;

	/* Standard tables (no TJFLAG_OPTIMIZE): what a camera's encoder sends. */
	CHECK(tjCompress2(tj, gray, w, w, h, TJPF_GRAY, &jpeg, len, TJSAMP_GRAY, 95, 0) == 0);
	tjDestroy(tj);
	return jpeg;
}

static size_t strip_dht(uint8_t *j, size_t len)
{
	size_t off = 2;

	while (off + 4 <= len && j[off] == 0xff && j[off + 1] != 0xda) {
		size_t seg = 2 + ((size_t)j[off + 2] << 8 | j[off + 3]);
		if (j[off + 1] == 0xc4) {
			memmove(j + off, j + off + seg, len - off - seg);
			len -= seg;
		} else {
			off += seg;
		}
	}
	return len;
}

static void mjpeg(void)
{
	enum { W = 96, H = 64 };
	uint8_t gray[W * H], a[W * H], b[W * H];
	unsigned long len;
	unsigned char *jpeg;
	uint8_t *nodht;
	size_t nlen;
	unsigned w, h;
	struct cap_mjpeg *dec = cap_mjpeg_create();

	for (int i = 0; i < W * H; i++)
		gray[i] = (uint8_t)((i % W) * 2 + (i / W));
	jpeg = encode(gray, W, H, &len);
	CHECK(!cap_mjpeg_lacks_huffman(jpeg, len));
	w = W, h = H;
	CHECK(cap_mjpeg_decode_gray(dec, jpeg, len, 1, a, W, &w, &h) == 0 && w == W && h == H);
	for (int i = 0; i < W * H; i++)
		CHECK(abs(a[i] - gray[i]) <= 6); /* quality 95 */
	CHECK(cap_mjpeg_peek_size(dec, jpeg, len, &w, &h) == 0 && w == W && h == H);

	/* Without its DHT: the inserted standard tables decode it to the very same pixels. */
	nodht = malloc(len);
	memcpy(nodht, jpeg, len);
	nlen = strip_dht(nodht, len);
	CHECK(nlen < len && cap_mjpeg_lacks_huffman(nodht, nlen));
	w = W, h = H;
	CHECK(cap_mjpeg_decode_gray(dec, nodht, nlen, 1, b, W, &w, &h) == 0);
	CHECK(!memcmp(a, b, sizeof(a)));

	/* 1/2 scale. */
	w = W, h = H;
	CHECK(cap_mjpeg_decode_gray(dec, jpeg, len, 2, b, W / 2, &w, &h) == 0 && w == W / 2 && h == H / 2);
	CHECK(abs(b[10 * (W / 2) + 10] - (gray[20 * W + 20] + gray[21 * W + 21]) / 2) <= 8);

	/* Too big for the buffer. */
	w = W / 2, h = H;
	CHECK(cap_mjpeg_decode_gray(dec, jpeg, len, 1, a, W, &w, &h) == -EOVERFLOW);
	/* Truncated, corrupt, empty, not a JPEG. */
	w = W, h = H;
	CHECK(cap_mjpeg_decode_gray(dec, jpeg, len / 2, 1, a, W, &w, &h) == -EBADMSG);
	{
		size_t mid = len / 2;
		unsigned char save0 = jpeg[mid], save1 = jpeg[mid + 1];
		jpeg[mid] = 0xff;
		jpeg[mid + 1] = 0xd5; /* an RST marker where none may be */
		CHECK(cap_mjpeg_decode_gray(dec, jpeg, len, 1, a, W, &w, &h) == -EBADMSG);
		jpeg[mid] = save0;
		jpeg[mid + 1] = save1;
	}
	CHECK(cap_mjpeg_decode_gray(dec, jpeg, 0, 1, a, W, &w, &h) == -EBADMSG);
	CHECK(cap_mjpeg_decode_gray(dec, (const uint8_t *)"GIF89a", 6, 1, a, W, &w, &h) == -EBADMSG);
	free(nodht);
	tjFree(jpeg);
	cap_mjpeg_destroy(dec);
}

int main(void)
{
	packed();
	mjpeg();
	return 0;
}
