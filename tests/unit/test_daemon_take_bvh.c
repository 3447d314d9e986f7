/* SPDX-License-Identifier: MIT */
/* take.bvh from track.jsonl (mocapd's process step and kill -9 recovery): poses land on
 * the frames their timestamps give at the header's rate, a short hole (frames the tracking
 * ring dropped) is interpolated, a gap is held at the last pose, lines without a pose and
 * a half-written last line are skipped; no skeleton or no poses are errors that say so. */
#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "daemon/mocapd.h"
#include "motion/motion.h"
#include "tests/check.h"

static void write_file(const char *dir, const char *name, const char *text)
{
	char path[1100];
	FILE *fp;

	snprintf(path, sizeof(path), "%s/%s", dir, name);
	fp = fopen(path, "w");
	CHECK(fp && fputs(text, fp) >= 0 && fclose(fp) == 0);
}

static const char skeleton[] =
	"HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
	"\tJOINT Knee\n\t{\n\t\tOFFSET 0 -10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
	"\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -10 0\n\t\t}\n\t}\n}\n"
	"MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n";

int main(void)
{
	char dir[1024], why[400], path[1100];
	struct take_bvh_info bi;
	struct mo_motion *m = NULL;

	snprintf(dir, sizeof(dir), "%s", test_tmpdir());
	/* No skeleton: no body tracker ran. */
	write_file(dir, "track.jsonl", "{\"header\":{\"fps\":10.000}}\n");
	CHECK(take_bvh_from_track(dir, 0, &bi, why, sizeof(why)) == -ENOENT && strstr(why, "skeleton.bvh"));
	write_file(dir, "skeleton.bvh", skeleton);
	CHECK(take_bvh_from_track(dir, 0, &bi, why, sizeof(why)) == -ENODATA && strstr(why, "no poses"));

	/* 10 fps. Frames: 0, 1, (2 dropped), 3, then a gap to 1.0 s (frame 10), a line with
	 * no pose, and half a line. The pose's own status/quality fields come first, as the
	 * daemon writes them. */
	write_file(dir, "track.jsonl",
		   "{\"header\":{\"version\":1,\"fps\":10.000,\"stage\":\"kinematic-chain\"}}\n"
		   "{\"t\":0,\"ts_ns\":5000000000,\"seq\":7,\"dropped\":0,\"pose\":{\"status\":\"start\",\"q\":1,\"ch\":[1,2,3,4,0,0,0,0,0]}}\n"
		   "{\"t\":0.1,\"ts_ns\":5100000000,\"seq\":8,\"dropped\":0,\"pose\":{\"status\":\"converged\",\"q\":0.9,\"ch\":[2,2,5,6,0,0,0,0,0]}}\n"
		   "{\"t\":0.3,\"ts_ns\":5304000000,\"seq\":10,\"dropped\":1,\"pose\":{\"status\":\"converged\",\"q\":0.9,\"ch\":[4,2,9,10,0,0,0,0,0]}}\n"
		   "{\"t\":0.5,\"ts_ns\":5500000000,\"seq\":12,\"dropped\":1}\n"
		   "{\"t\":1,\"ts_ns\":6000000000,\"seq\":0,\"dropped\":0,\"gap\":true,\"pose\":{\"status\":\"start\",\"q\":1,\"ch\":[-1,-2,-3,-4,0,0,0,0,0]}}\n"
		   "{\"t\":1.1,\"ts_ns\":6100000000,\"seq\":1,\"dropped\":0,\"pose\":{\"status\":\"conv");
	CHECK(take_bvh_from_track(dir, 0, &bi, why, sizeof(why)) == 0);
	CHECK(bi.frames == 11 && bi.poses == 4 && bi.filled == 1 + 6);
	CHECK_NEAR(bi.fps, 10, 1e-12);  /* from the header, exactly */
	snprintf(path, sizeof(path), "%s/take.bvh", dir);
	CHECK(mo_bvh_read(path, NULL, &m) == 0);
	CHECK(m->n_frames == 11 && m->n_channels == 9);
	CHECK_NEAR(m->frame_time, 0.1, 1e-6);  /* BVH prints the frame time to 7 digits */
	/* Values go through the BVH's text: small integers and halves are exact. */
	const double want[11][4] = {
		{ 1, 2, 3, 4 }, { 2, 2, 5, 6 }, { 3, 2, 7, 8 } /* interpolated */, { 4, 2, 9, 10 },
		{ 4, 2, 9, 10 }, { 4, 2, 9, 10 }, { 4, 2, 9, 10 }, { 4, 2, 9, 10 }, { 4, 2, 9, 10 },
		{ 4, 2, 9, 10 } /* held across the gap */, { -1, -2, -3, -4 },
	};
	for (int f = 0; f < 11; f++)
		for (int c = 0; c < 9; c++)
			CHECK_NEAR(mo_frame(m, (size_t)f)[c], c < 4 ? want[f][c] : 0, 1e-9);
	mo_motion_destroy(m);

	/* No fps in the header: the hint. */
	write_file(dir, "track.jsonl",
		   "{\"header\":{\"version\":1}}\n"
		   "{\"t\":0,\"ts_ns\":0,\"pose\":{\"ch\":[0,0,0,0,0,0,0,0,0]}}\n"
		   "{\"t\":0.04,\"ts_ns\":40000000,\"pose\":{\"ch\":[1,0,0,0,0,0,0,0,0]}}\n");
	CHECK(take_bvh_from_track(dir, 25, &bi, why, sizeof(why)) == 0);
	CHECK(bi.frames == 2 && bi.filled == 0);
	CHECK_NEAR(bi.fps, 25, 1e-12);
	/* A pose with the wrong channel count is not a pose of this skeleton. */
	write_file(dir, "track.jsonl", "{\"header\":{\"fps\":30}}\n{\"t\":0,\"ts_ns\":0,\"pose\":{\"ch\":[0,0,0]}}\n");
	CHECK(take_bvh_from_track(dir, 0, &bi, why, sizeof(why)) == -ENODATA);
	return 0;
}
