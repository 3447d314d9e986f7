/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the --map file of mocap texture (texture/ tex_map_channels) on arbitrary
 * bytes, pairing a small CMU-named sketch rig with a differently named data rig. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "motion/motion.h"
#include "texture/texture.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static const char sketch_bvh[] =
	"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n"
	" CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
	" JOINT LeftUpLeg\n {\n  OFFSET 1 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
	"  JOINT LeftLeg\n  {\n   OFFSET 0 -4 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
	"   End Site\n   {\n    OFFSET 0 -4 0\n   }\n  }\n }\n}\n"
	"MOTION\nFrames: 2\nFrame Time: 0.1\n"
	"0 0 0 0 0 0 0 0 0 0 0 0\n1 0 0 0 0 0 0 5 0 0 3 0\n";
static const char data_bvh[] =
	"HIERARCHY\nROOT Pelvis\n{\n OFFSET 0 0 0\n"
	" CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation\n"
	" JOINT L_Thigh\n {\n  OFFSET 1 0 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n"
	"  JOINT LeftLeg\n  {\n   OFFSET 0 -4 0\n   CHANNELS 1 Xrotation\n"
	"   End Site\n   {\n    OFFSET 0 -4 0\n   }\n  }\n }\n}\n"
	"MOTION\nFrames: 2\nFrame Time: 0.1\n"
	"0 0 0 0 0 0 0 0 0 0\n1 0 0 0 0 0 5 0 0 3\n";

static struct mo_motion *load(const char *text)
{
	struct mo_motion *m = NULL;
	struct mo_error err;

	if (mo_bvh_parse((const uint8_t *)text, strlen(text), NULL, &m, &err))
		abort(); /* the target's own rigs must parse */
	return m;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	/* Parsed once: the rigs are constant, only the map text is fuzzed. */
	static struct mo_motion *sketch, *take;
	static bool needed[64];
	int map[64];
	char err[256], *text;

	if (!sketch) {
		sketch = load(sketch_bvh);
		take = load(data_bvh);
		for (int c = 0; c < sketch->n_channels; c++)
			needed[c] = true;
	}
	/* The CLI reads the map with file_read_all (NUL-terminated) and refuses a NUL inside. */
	if (memchr(data, 0, size))
		return 0;
	text = malloc(size + 1);
	memcpy(text, data, size);
	text[size] = 0;
	if (tex_map_channels(sketch, take, text, needed, map, err, sizeof(err)) == 0) {
		for (int c = 0; c < sketch->n_channels; c++)
			if (map[c] < 0 || map[c] >= take->n_channels)
				abort(); /* every needed channel has a data channel */
	} else if (!err[0]) {
		abort();
	}
	free(text);
	return 0;
}
