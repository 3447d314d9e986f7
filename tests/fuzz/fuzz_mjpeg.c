/* SPDX-License-Identifier: MIT */
/* libFuzzer target for MJPEG frames: the Huffman-table check and insertion, then libjpeg-turbo
 * to luma at full and 1/2 scale. Corrupt input must be rejected, never crash. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
	static struct cap_mjpeg *dec;
	static uint8_t plane[320 * 240];
	uint8_t *copy = malloc(len ? len : 1);

	if (!dec)
		dec = cap_mjpeg_create();
	memcpy(copy, data, len);
	cap_mjpeg_lacks_huffman(copy, len);
	for (unsigned scale = 1; scale <= 2; scale++) {
		unsigned w = 320, h = 240;
		cap_mjpeg_decode_gray(dec, copy, len, scale, plane, 320, &w, &h);
	}
	free(copy);
	return 0;
}
