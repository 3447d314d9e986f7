/* SPDX-License-Identifier: MIT */
/* bvh_bench: BVH parse and write throughput (MB/s) and forward-kinematics throughput
 * (joint-frames/s, one core) on the largest shared file and on a synthetic
 * 100 000-frame file made by repeating a real take.
 * Usage: bvh_bench [DATA_DIR]   (default ../shared/data) */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/file.h"
#include "common/xalloc.h"
#include "motion/motion.h"

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Best of `reps` timings of one operation (less noise from the other core). */
struct timing {
	double best, total;
};

static void bench_one(const char *label, const uint8_t *data, size_t len, int reps)
{
	struct mo_motion *m = NULL;
	struct mo_error err;
	double t_parse = 1e30, t_write = 1e30, t_fk = 1e30;
	size_t out_len = 0;
	struct mo_xform *world;
	double sink = 0;

	for (int r = 0; r < reps; r++) {
		double t0 = now_s();
		struct mo_motion *mm = NULL;

		if (mo_bvh_parse(data, len, NULL, &mm, &err) != 0) {
			fprintf(stderr, "%s: line %d: %s\n", label, err.line, err.msg);
			exit(1);
		}
		t0 = now_s() - t0;
		t_parse = t0 < t_parse ? t0 : t_parse;
		if (m)
			mo_motion_destroy(m);
		m = mm;
	}
	for (int r = 0; r < reps; r++) {
		double t0 = now_s();
		char *text = mo_bvh_format(m, &out_len);

		t0 = now_s() - t0;
		t_write = t0 < t_write ? t0 : t_write;
		free(text);
	}
	world = xcalloc((size_t)m->n_joints, sizeof(*world));
	for (int r = 0; r < reps; r++) {
		double t0 = now_s();

		for (size_t f = 0; f < m->n_frames; f++) {
			mo_fk(m, mo_frame(m, f), world);
			sink += world[m->n_joints - 1].t[1];
		}
		t0 = now_s() - t0;
		t_fk = t0 < t_fk ? t0 : t_fk;
	}
	printf("%-52s %7.1f MB %6zu frames %3d joints | parse %7.1f MB/s | write %7.1f MB/s"
	       " | fk %6.2f M joint-frames/s (%.0f frames/s)\n",
	       label, (double)len / 1e6, m->n_frames, m->n_joints,
	       (double)len / 1e6 / t_parse, (double)out_len / 1e6 / t_write,
	       (double)m->n_frames * m->n_joints / t_fk / 1e6, (double)m->n_frames / t_fk);
	if (sink == 12345.678)
		printf("(sink)\n");
	free(world);
	mo_motion_destroy(m);
}

/* A 100 000-frame file: the hierarchy of `src` and its frames repeated. */
static uint8_t *synthesize(const uint8_t *src, size_t len, size_t frames, size_t *out_len)
{
	const char *text = (const char *)src;
	const char *ft = strstr(text, "Frame Time:");
	const char *fr = strstr(text, "Frames:");
	const char *body;
	size_t head_len, body_len, cap, used = 0;
	char *out;
	const char *p;
	size_t have = 0;

	if (!ft || !fr) {
		fprintf(stderr, "bench: no MOTION header\n");
		exit(1);
	}
	body = strchr(ft, '\n') + 1;
	head_len = (size_t)(fr - text);
	body_len = len - (size_t)(body - text);
	cap = head_len + 64 + (frames / 100 + 2) * body_len;
	out = xmalloc(cap);
	memcpy(out, text, head_len);
	used = head_len;
	used += (size_t)sprintf(out + used, "Frames: %zu\r\nFrame Time: 0.0083333\r\n", frames);
	/* copy whole lines of the body until enough frames */
	while (have < frames) {
		p = body;
		while (p < text + len && have < frames) {
			const char *nl = memchr(p, '\n', (size_t)(text + len - p));
			size_t l = nl ? (size_t)(nl - p) + 1 : (size_t)(text + len - p);

			if (used + l + 1 > cap) {
				cap *= 2;
				out = xreallocarray(out, cap, 1);
			}
			memcpy(out + used, p, l);
			used += l;
			if (!nl)
				out[used++] = '\n';
			have++;
			p += l;
		}
	}
	*out_len = used;
	return (uint8_t *)out;
}

int main(int argc, char **argv)
{
	const char *dir = argc > 1 ? argv[1] : "../shared/data";
	static const char *const files[] = {
		"bvh/bandai1_dance-short_normal_001.bvh",
		"bvh/cmu-ccrig_005_02_dance-expressive-arms-pirouette.bvh",
		"bvh/cmu_05_02_dance-expressive-arms-pirouette.bvh",
	};
	char path[4096];
	uint8_t *data, *big;
	size_t len, big_len;

	printf("bvh_bench: best of 5 runs, one thread\n");
	for (size_t i = 0; i < sizeof(files) / sizeof(files[0]); i++) {
		snprintf(path, sizeof(path), "%s/%s", dir, files[i]);
		if (file_read_all(path, &data, &len) != 0)
			return 1;
		bench_one(strrchr(files[i], '/') + 1, data, len, 5);
		if (i == 2) {
			big = synthesize(data, len, 100000, &big_len);
			bench_one("synthetic 100000 frames (cmu_05_02 repeated)", big, big_len, 3);
			free(big);
		}
		free(data);
	}
	return 0;
}
