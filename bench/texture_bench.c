/* SPDX-License-Identifier: MIT */
/* texture_bench: time of tex_run (file reading excluded) against data length, on the
 * issue's reference size (60 channels, 10 000 data frames, a 1 000-frame sketch, K = 20,
 * P = 5) built from the shared Bandai dance, and on real file pairs as they are.
 * Each run's minor page faults are counted too: on this VM a fault costs several
 * microseconds, and a run touches megabytes of fresh memory (the data's bands, P result
 * motions), so the last table repeats the reference size with the allocator told to keep
 * freed memory (mallopt), which is the compute time without that cost.
 * Usage: texture_bench [DATA_DIR [FRAMES]]   (default ../shared/data or $MOCAP_DATA;
 * FRAMES: only that data length, 50 runs each, for profiling) */
#include "texture/texture.h"

#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);   /* CPU time: the machine is shared */
	return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* The first `frames` frames of m repeated end to end (a long take). */
static struct mo_motion *tile(const struct mo_motion *m, size_t frames, size_t offset)
{
	struct mo_motion *t = mo_motion_clone(m);

	mo_motion_set_frames(t, frames);
	for (size_t f = 0; f < frames; f++)
		memcpy(mo_frame(t, f), mo_frame(m, (f + offset) % m->n_frames),
		       m->n_channels * sizeof(double));
	return t;
}

struct setup {
	int *match, n_match;
	enum tex_role *role;
	int *map;
	int n_roles;
};

static void make_setup(const struct mo_motion *m, struct setup *s)
{
	/* 63 channels: the rotations of every joint but the fixed root; legs textured, the
	 * two left-leg flexions matching, the upper body synthesized. */
	static const char *const textured = "UpperLeg_?.?rotation,LowerLeg_?.?rotation,"
		"Foot_?.?rotation,Toes_?.?rotation";
	static const char *const synth = "Hips.?rotation,Spine.?rotation,Chest.?rotation,"
		"Neck.?rotation,Head.?rotation,Shoulder_?.?rotation,UpperArm_?.?rotation,"
		"LowerArm_?.?rotation,Hand_?.?rotation";
	int sel[200], n;

	s->role = calloc(m->n_channels, sizeof(*s->role));
	s->map = malloc(m->n_channels * sizeof(int));
	n = mo_select_channels(m, textured, sel, 200);
	for (int i = 0; i < n; i++)
		s->role[sel[i]] = TEX_TEXTURED;
	s->n_roles = n;
	n = mo_select_channels(m, synth, sel, 200);
	for (int i = 0; i < n; i++)
		s->role[sel[i]] = TEX_SYNTHESIZED;
	s->n_roles += n;
	for (int c = 0; c < m->n_channels; c++)
		s->map[c] = c;
	s->match = malloc(2 * sizeof(int));
	s->n_match = mo_select_channels(m, "UpperLeg_L.Yrotation,LowerLeg_L.Yrotation", s->match, 2);
}

/* Median and best of `reps` runs, in seconds of this thread's CPU time. */
static long minor_faults(void)
{
	struct rusage ru;

	getrusage(RUSAGE_SELF, &ru);   /* one thread here */
	return ru.ru_minflt;
}

static long last_faults;   /* median minor faults per run of the last time_run */
static double last_first;  /* and the time of its first run, in seconds */

static int cmp_long(const void *a, const void *b)
{
	long x = *(const long *)a, y = *(const long *)b;

	return (x > y) - (x < y);
}

static double time_run(const struct mo_motion *sketch, const struct mo_motion *data,
		       const struct setup *s, const struct tex_options *o, int reps,
		       struct tex_path_info *info, double *best_out)
{
	long faults[64];
	const struct mo_motion *takes[] = { data };
	const int *maps[] = { s->map };
	struct tex_problem pb = { .sketch = sketch, .n_data = 1, .data = takes, .map = maps,
				  .match = s->match, .n_match = s->n_match, .role = s->role };
	double t[64];

	for (int r = 0; r < reps; r++) {
		struct tex_result *res;
		long f0 = minor_faults();
		double t0 = now_s();

		if (tex_run(&pb, o, &res)) {
			fprintf(stderr, "tex_run failed\n");
			exit(1);
		}
		t[r] = now_s() - t0;
		faults[r] = minor_faults() - f0;
		tex_result_info(res, 0, info);
		tex_result_destroy(res);
	}
	last_first = t[0];
	for (int i = 1; i < reps; i++)
		for (int j = i; j > 0 && t[j - 1] > t[j]; j--) {
			double x = t[j];
			t[j] = t[j - 1];
			t[j - 1] = x;
		}
	*best_out = t[0];
	qsort(faults, reps, sizeof(*faults), cmp_long);
	last_faults = faults[reps / 2];
	return t[reps / 2];
}

int main(int argc, char **argv)
{
	const char *dir = argc > 1 ? argv[1] : getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "../shared/data";
	char path[4096];
	struct mo_motion *dance, *walk;
	struct setup s;
	struct tex_options o;
	struct tex_path_info info;
	size_t only = argc > 2 ? (size_t)strtoul(argv[2], NULL, 10) : 0;

	snprintf(path, sizeof(path), "%s/bvh/bandai1_dance-short_normal_001.bvh", dir);
	if (mo_bvh_read(path, NULL, &dance))
		return 1;
	snprintf(path, sizeof(path), "%s/bvh/bandai1_walk_proud_001.bvh", dir);
	if (mo_bvh_read(path, NULL, &walk))
		return 1;
	make_setup(dance, &s);
	tex_options_default(&o);
	o.matches = 20;
	o.paths = 5;

	printf("texture_bench: %d channels with a role (%d matching), K = %d, P = %d, one core\n",
	       s.n_roles, s.n_match, o.matches, o.paths);
	printf("reference: Bandai dance tiled to N data frames; sketch = 1000 frames of it, "
	       "offset by 777 frames\n");
	struct mo_motion *sketch = tile(dance, 1000, 777);
	static const size_t lens[] = { 1250, 2500, 5000, 10000, 20000, 40000 };
	for (int mode = 0; mode < 2; mode++) {
	o.rotations = mode ? TEX_ROT_EULER : TEX_ROT_VECTOR;
	printf("\n--rotations %s\n", mode ? "euler" : "vector (default)");
	printf("%10s %10s %10s %10s %8s %14s %8s\n", "data", "median ms", "best ms", "us/frame",
	       "1st ms", "consec joins", "faults");
	for (size_t i = 0; i < sizeof(lens) / sizeof(lens[0]); i++) {
		if (only && lens[i] != only)
			continue;
		struct mo_motion *data = tile(dance, lens[i], 0);
		double best, t = time_run(sketch, data, &s, &o, only ? 50 : 9, &info, &best);

		printf("%10zu %10.1f %10.1f %10.2f %8.1f %8d / %-4d %8ld%s\n", lens[i], 1e3 * t,
		       1e3 * best, 1e6 * t / lens[i], 1e3 * last_first, info.consecutive_joins,
		       info.n_frags - 1, last_faults,
		       lens[i] == 10000 ? "   <- reference size (target < 50 ms)" : "");
		mo_motion_destroy(data);
	}
	}
	o.rotations = TEX_ROT_VECTOR;
	if (only)
		goto warm;

	/* Real files as they are: the dance as data for a walk sketch, and the reverse. */
	printf("\nreal files (K = %d, P = %d):\n", o.matches, o.paths);
	double best, t = time_run(walk, dance, &s, &o, 9, &info, &best);
	printf("  walk_proud (%zu frames) from dance (%zu frames): median %.1f ms, best %.1f\n",
	       walk->n_frames, dance->n_frames, 1e3 * t, 1e3 * best);
	t = time_run(dance, walk, &s, &o, 9, &info, &best);
	printf("  dance (%zu frames) from walk_proud (%zu frames): median %.1f ms, best %.1f\n",
	       dance->n_frames, walk->n_frames, 1e3 * t, 1e3 * best);
warm:
	/* The reference size again with freed memory kept by the allocator: the same work
	 * without the page faults of fresh memory (set last: mallopt is for the process). */
	mallopt(M_MMAP_THRESHOLD, 32 << 20);
	mallopt(M_TRIM_THRESHOLD, 1 << 30);
	printf("\nreference size, heap kept between runs (compute without fresh-page faults)\n");
	{
		struct mo_motion *data = tile(dance, 10000, 0);

		for (int mode = 0; mode < 2; mode++) {
			o.rotations = mode ? TEX_ROT_EULER : TEX_ROT_VECTOR;
			t = time_run(sketch, data, &s, &o, only ? 50 : 15, &info, &best);
			printf("  --rotations %-7s median %.1f ms, best %.1f, %ld faults per run\n",
			       mode ? "euler" : "vector", 1e3 * t, 1e3 * best, last_faults);
		}
		mo_motion_destroy(data);
	}
	mo_motion_destroy(sketch);
	mo_motion_destroy(dance);
	mo_motion_destroy(walk);
	free(s.match), free(s.role), free(s.map);
	return 0;
}
