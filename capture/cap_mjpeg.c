/* SPDX-License-Identifier: MIT */
/* cap_mjpeg: MJPEG frames straight to luma with libjpeg-turbo, including the UVC kind that
 * leaves out the Huffman tables (the standard ones of JPEG Annex K.3 are put back). */
#include "capture/capture.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <turbojpeg.h>

#include "common/xalloc.h"

struct cap_mjpeg {
	tjhandle tj;
	uint8_t *fixed;     /* the frame with the standard DHT inserted */
	size_t fixed_cap;
};

/* JPEG Annex K.3: the "typical" tables MJPEG cameras assume (same as libjpeg's jstdhuff.c). */
static const uint8_t dc_lum_bits[16] = { 0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0 };
static const uint8_t dc_chr_bits[16] = { 0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0 };
static const uint8_t dc_vals[12] = { 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11 };
static const uint8_t ac_lum_bits[16] = { 0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7d };
static const uint8_t ac_lum_vals[162] = {
	0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61,
	0x07, 0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xa1, 0x08, 0x23, 0x42, 0xb1, 0xc1, 0x15, 0x52,
	0xd1, 0xf0, 0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0a, 0x16, 0x17, 0x18, 0x19, 0x1a, 0x25,
	0x26, 0x27, 0x28, 0x29, 0x2a, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a, 0x43, 0x44, 0x45,
	0x46, 0x47, 0x48, 0x49, 0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63, 0x64,
	0x65, 0x66, 0x67, 0x68, 0x69, 0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a, 0x83,
	0x84, 0x85, 0x86, 0x87, 0x88, 0x89, 0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99,
	0x9a, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7, 0xa8, 0xa9, 0xaa, 0xb2, 0xb3, 0xb4, 0xb5, 0xb6,
	0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, 0xc8, 0xc9, 0xca, 0xd2, 0xd3,
	0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda, 0xe1, 0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7, 0xe8,
	0xe9, 0xea, 0xf1, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8, 0xf9, 0xfa,
};
static const uint8_t ac_chr_bits[16] = { 0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77 };
static const uint8_t ac_chr_vals[162] = {
	0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61,
	0x71, 0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xa1, 0xb1, 0xc1, 0x09, 0x23, 0x33,
	0x52, 0xf0, 0x15, 0x62, 0x72, 0xd1, 0x0a, 0x16, 0x24, 0x34, 0xe1, 0x25, 0xf1, 0x17, 0x18,
	0x19, 0x1a, 0x26, 0x27, 0x28, 0x29, 0x2a, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a, 0x43, 0x44,
	0x45, 0x46, 0x47, 0x48, 0x49, 0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63,
	0x64, 0x65, 0x66, 0x67, 0x68, 0x69, 0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a,
	0x82, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89, 0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97,
	0x98, 0x99, 0x9a, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7, 0xa8, 0xa9, 0xaa, 0xb2, 0xb3, 0xb4,
	0xb5, 0xb6, 0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, 0xc8, 0xc9, 0xca,
	0xd2, 0xd3, 0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda, 0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7,
	0xe8, 0xe9, 0xea, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8, 0xf9, 0xfa,
};

/* One DHT segment holding all four tables: 2 + 4 * (1 + 16) + 12 + 12 + 162 + 162 bytes. */
#define DHT_LEN (2 + 4 * 17 + 12 + 12 + 162 + 162)

static uint8_t *put_table(uint8_t *p, uint8_t class_id, const uint8_t bits[16], const uint8_t *vals,
			  size_t n)
{
	*p++ = class_id;
	memcpy(p, bits, 16);
	memcpy(p + 16, vals, n);
	return p + 16 + n;
}

static void build_dht(uint8_t *p)
{
	*p++ = 0xff;
	*p++ = 0xc4;
	*p++ = (uint8_t)(DHT_LEN >> 8);
	*p++ = (uint8_t)(DHT_LEN & 0xff);
	p = put_table(p, 0x00, dc_lum_bits, dc_vals, sizeof(dc_vals));
	p = put_table(p, 0x10, ac_lum_bits, ac_lum_vals, sizeof(ac_lum_vals));
	p = put_table(p, 0x01, dc_chr_bits, dc_vals, sizeof(dc_vals));
	put_table(p, 0x11, ac_chr_bits, ac_chr_vals, sizeof(ac_chr_vals));
}

/* Offset of the first SOS marker if no DHT comes before it; 0 if there is a DHT (or the
 * stream is too broken to tell, which the decoder will then report). */
static size_t sos_without_dht(const uint8_t *j, size_t len)
{
	size_t off = 2;

	if (len < 4 || j[0] != 0xff || j[1] != 0xd8)
		return 0;
	while (off + 4 <= len) {
		uint8_t marker;
		size_t seg;

		if (j[off] != 0xff)
			return 0;
		marker = j[off + 1];
		if (marker == 0xff) { /* fill byte */
			off++;
			continue;
		}
		if (marker == 0xc4)
			return 0;
		if (marker == 0xda)
			return off;
		if (marker == 0x01 || (marker >= 0xd0 && marker <= 0xd7)) {
			off += 2;
			continue;
		}
		seg = ((size_t)j[off + 2] << 8) | j[off + 3];
		if (seg < 2)
			return 0;
		off += 2 + seg;
	}
	return 0;
}

bool cap_mjpeg_lacks_huffman(const uint8_t *jpeg, size_t len)
{
	return sos_without_dht(jpeg, len) != 0;
}

struct cap_mjpeg *cap_mjpeg_create(void)
{
	struct cap_mjpeg *dec = xcalloc(1, sizeof(*dec));

	dec->tj = tjInitDecompress();
	if (!dec->tj)
		abort(); /* only fails on out of memory */
	return dec;
}

void cap_mjpeg_destroy(struct cap_mjpeg *dec)
{
	if (!dec)
		return;
	tjDestroy(dec->tj);
	free(dec->fixed);
	free(dec);
}

/* Returns the JPEG to decode: jpeg itself, or a copy with the standard DHT before its scan. */
static const uint8_t *with_huffman(struct cap_mjpeg *dec, const uint8_t *jpeg, size_t *len)
{
	size_t sos = sos_without_dht(jpeg, *len);

	if (!sos)
		return jpeg;
	if (dec->fixed_cap < *len + 4 + DHT_LEN) {
		/* Grows to the largest frame once, then stays: no allocation per frame. */
		free(dec->fixed);
		dec->fixed_cap = *len + 4 + DHT_LEN + 4096;
		dec->fixed = xmalloc(dec->fixed_cap);
	}
	memcpy(dec->fixed, jpeg, sos);
	build_dht(dec->fixed + sos);
	memcpy(dec->fixed + sos + 4 + DHT_LEN - 2, jpeg + sos, *len - sos);
	*len += 4 + DHT_LEN - 2;
	return dec->fixed;
}

int cap_mjpeg_peek_size(struct cap_mjpeg *dec, const uint8_t *jpeg, size_t len, unsigned *width,
			unsigned *height)
{
	int w, h, subsamp, cs;

	if (len > (size_t)0x7fffffff || tjDecompressHeader3(dec->tj, jpeg, (unsigned long)len, &w, &h, &subsamp, &cs) < 0)
		return -EBADMSG;
	*width = (unsigned)w;
	*height = (unsigned)h;
	return 0;
}

int cap_mjpeg_decode_gray(struct cap_mjpeg *dec, const uint8_t *jpeg, size_t len, unsigned scale_den,
			  uint8_t *dst, size_t dst_stride, unsigned *width, unsigned *height)
{
	int w, h, subsamp, cs, sw, sh;
	const uint8_t *src;

	if (len < 4 || len > (size_t)0x7fffffff || jpeg[0] != 0xff || jpeg[1] != 0xd8)
		return -EBADMSG;
	src = with_huffman(dec, jpeg, &len);
	if (tjDecompressHeader3(dec->tj, src, (unsigned long)len, &w, &h, &subsamp, &cs) < 0)
		return -EBADMSG;
	if (scale_den != 2)
		scale_den = 1;
	sw = TJSCALED(w, ((tjscalingfactor){ 1, (int)scale_den }));
	sh = TJSCALED(h, ((tjscalingfactor){ 1, (int)scale_den }));
	if ((unsigned)sw > *width || (unsigned)sh > *height || (size_t)sw > dst_stride)
		return -EOVERFLOW;
	/* TJPF_GRAY from a YCbCr JPEG is its Y component without colour conversion, and libjpeg
	 * skips the chroma IDCTs. The accurate integer IDCT (no TJFLAG_FASTDCT): it is SIMD too. A truncated frame is a warning, which tjDecompress2 returns
	 * as -1 too: either way the frame is not used. */
	if (tjDecompress2(dec->tj, src, (unsigned long)len, dst, sw, (int)dst_stride, sh, TJPF_GRAY,
			  0) < 0)
		return -EBADMSG;
	*width = (unsigned)sw;
	*height = (unsigned)sh;
	return 0;
}
