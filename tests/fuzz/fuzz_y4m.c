/* SPDX-License-Identifier: MIT */
/* libFuzzer target for the Y4M parser: header, FRAME lines and a whole-clip walk. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "capture/capture.h"

static int touch_frame(void *ctx, const struct cap_y4m_header *h, const uint8_t *planes,
		       int64_t ts_ns, bool has_ts)
{
	unsigned *sum = ctx;

	(void)ts_ns;
	(void)has_ts;
	/* Read the first and last byte of the frame: ASan checks it lies inside the input. */
	*sum += planes[0] + planes[h->frame_bytes - 1];
	return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
	/* An exact-size copy, so a read one past the end is caught. */
	uint8_t *copy = malloc(len ? len : 1);
	char err[256];
	unsigned sum = 0;
	struct cap_y4m_header h;
	size_t n;
	int64_t ts;
	bool has_ts;

	memcpy(copy, data, len);
	cap_y4m_scan(copy, len, touch_frame, &sum, err, sizeof(err));
	cap_y4m_parse_header(copy, len, &h, err, sizeof(err));
	cap_y4m_parse_frame_line(copy, len, &n, &ts, &has_ts, err, sizeof(err));
	free(copy);
	return 0;
}
