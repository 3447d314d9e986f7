/* SPDX-License-Identifier: MIT */
/* The opencv: source on a real phone video (the squats clip, H.264 720x1280 at 5 fps, 65
 * frames): every frame decoded to gray at full size, presentation times 200 ms apart,
 * then the end of the clip; a missing file is a clean error. */
#include "capture/capture.h"

#include <errno.h>
#include <string.h>

#include "tests/check.h"

int main(void)
{
	const char *mp4 = test_data_path("video/orig/pose_squats.mp4");
	char uri[4096];
	struct cap_config cfg = { 0 };
	struct cap_source *src = NULL;
	const struct frame *f;
	int64_t first_ts = 0, last_ts = 0;
	double prev_mean = -1;
	int changed = 0;
	int n = 0;
	int err;

	snprintf(uri, sizeof(uri), "opencv:%s", mp4);
	cfg.uri = uri;
	err = cap_open(&cfg, &src);
	if (err == -EINVAL || err == -ENOTSUP || err == -EPROTONOSUPPORT)
		SKIP("the opencv: source is not built in (no opencv4 at build time)");
	CHECK(err == 0);
	while ((err = cap_next(src, 0, &f)) == 0) {
		double sum = 0;

		CHECK(f->width == 720 && f->height == 1280 && f->stride >= 720);
		CHECK(f->sequence == (uint64_t)n);
		for (unsigned y = 0; y < f->height; y += 8)
			for (unsigned x = 0; x < f->width; x += 8)
				sum += f->luma[y * f->stride + x];
		sum /= (double)(f->height / 8) * (f->width / 8);
		/* a lit studio, not a black or saturated frame */
		CHECK(sum > 30 && sum < 225);
		changed += prev_mean >= 0 && fabs(sum - prev_mean) > 0.01;
		prev_mean = sum;
		if (n == 0)
			first_ts = f->timestamp_ns;
		else
			CHECK(f->timestamp_ns > last_ts);
		last_ts = f->timestamp_ns;
		cap_release(src, f);
		n++;
	}
	CHECK(err == -ENODATA);
	CHECK(n == 65);
	/* 64 intervals of 200 ms, within a millisecond of container rounding */
	CHECK_NEAR((double)(last_ts - first_ts) / 1e6, 64 * 200.0, 1.0);
	CHECK(changed > 32); /* the woman moves */
	cap_close(src);

	cfg.uri = "opencv:/no/such/video.mp4";
	CHECK(cap_open(&cfg, &src) == -ENOENT);
	return 0;
}
