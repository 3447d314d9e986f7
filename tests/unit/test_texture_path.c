/* SPDX-License-Identifier: MIT */
/* texture paths: the example of figure 5.11 and a brute-force check of the ordering. */
#include "texture/texture.h"

#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

/* Joins of a path that were consecutive in the data, and its rank sum. */
static void score(const struct tex_path_problem *pp, const int *path, int *consec, int *ranks)
{
	*consec = 0;
	*ranks = 0;
	for (int f = 0; f < pp->n_frags; f++) {
		*ranks += path[f];
		if (f + 1 < pp->n_frags) {
			int a = f * pp->k + path[f], b = (f + 1) * pp->k + path[f + 1];

			*consec += pp->take[a] == pp->take[b] && pp->frag[b] == pp->frag[a] + 1;
		}
	}
}

/* A path is canonical if every rank > 0 is joined consecutively to a neighbour. */
static bool canonical(const struct tex_path_problem *pp, const int *path)
{
	for (int f = 0; f < pp->n_frags; f++) {
		bool linked = false;

		if (!path[f])
			continue;
		for (int g = f - 1; g <= f; g++) {
			if (g < 0 || g + 1 >= pp->n_frags)
				continue;
			int a = g * pp->k + path[g], b = (g + 1) * pp->k + path[g + 1];
			linked |= pp->take[a] == pp->take[b] && pp->frag[b] == pp->frag[a] + 1;
		}
		if (!linked)
			return false;
	}
	return true;
}

static void figure_5_11(void)
{
	/* Columns of the figure: for each keyframed fragment the matches, best first. */
	static const int frag[] = { 4, 1, 3,  5, 7, 2,  9, 4, 6,  2, 8, 5 };
	static const int take[12] = { 0 };
	static const int want[3][4] = { { 4, 5, 6, 2 }, { 4, 5, 4, 5 }, { 1, 2, 4, 5 } };
	struct tex_path_problem pp = { .n_frags = 4, .k = 3, .take = take, .frag = frag,
				       .cost = TEX_COST_CONSECUTIVE };
	int paths[6 * 4];
	int n = tex_find_paths(&pp, 3, paths);

	CHECK(n == 3);
	for (int i = 0; i < 3; i++)
		for (int f = 0; f < 4; f++)
			CHECK(frag[f * 3 + paths[i * 4 + f]] == want[i][f]);
	/* Asking for more gives those three first, then the only two other choices of runs:
	 * 4-5 alone (4 5 9 2) and 1-2 alone (1 2 9 2); a run 5-6 or a final 4-5 alone would
	 * put best matches 4 and 5 in front of it, which joins them too. */
	n = tex_find_paths(&pp, 6, paths);
	CHECK(n == 5);
	CHECK(frag[paths[3 * 4]] == 4 && frag[paths[4 * 4]] == 1);
	for (int i = 0; i < 5; i++) {
		int c, r;

		score(&pp, paths + i * 4, &c, &r);
		CHECK(c == (i < 3 ? 2 : 1));
	}
}

/* Against every path of small random problems: the same best scores in the same order,
 * and no two results the same. */
static void brute_force(void)
{
	unsigned seed = 1;

	for (int trial = 0; trial < 300; trial++) {
		int nf = 2 + trial % 5, k = 1 + trial % 4, total = 1;
		int *take = malloc(nf * k * sizeof(int)), *frag = malloc(nf * k * sizeof(int));
		int paths[8 * 6], path[6];

		for (int i = 0; i < nf * k; i++) {
			seed = seed * 1103515245u + 12345u;
			take[i] = (seed >> 16) % 2;
			frag[i] = (int)((seed >> 8) % 6);
		}
		struct tex_path_problem pp = { .n_frags = nf, .k = k, .take = take, .frag = frag,
					       .cost = TEX_COST_CONSECUTIVE };
		int n = tex_find_paths(&pp, 8, paths);

		for (int f = 0; f < nf; f++)
			total *= k;
		/* Collect the canonical paths' (consecutive, ranks) keys, sorted best first. */
		int *keys = malloc(total * sizeof(int)), nk = 0;
		for (int code = 0; code < total; code++) {
			int c = code, cons, ranks;

			for (int f = 0; f < nf; f++, c /= k)
				path[f] = c % k;
			if (!canonical(&pp, path))
				continue;
			score(&pp, path, &cons, &ranks);
			keys[nk++] = -cons * 1000 + ranks;
		}
		for (int i = 1; i < nk; i++)
			for (int j = i; j > 0 && keys[j - 1] > keys[j]; j--) {
				int t = keys[j];
				keys[j] = keys[j - 1];
				keys[j - 1] = t;
			}
		CHECK(n == (nk < 8 ? nk : 8));
		for (int i = 0; i < n; i++) {
			int cons, ranks;

			CHECK(canonical(&pp, paths + i * nf));
			score(&pp, paths + i * nf, &cons, &ranks);
			CHECK(-cons * 1000 + ranks == keys[i]);
			for (int j = 0; j < i; j++)
				CHECK(memcmp(paths + i * nf, paths + j * nf, nf * sizeof(int)));
		}
		free(keys);
		free(take);
		free(frag);
	}
}

static void distance_cost(void)
{
	/* Two fragments, two candidates: the end gap decides, ranks only break ties. */
	static const int frag[] = { 0, 1, 5, 6 };
	static const int take[4] = { 0 };
	double gap[2 * 2 * 2] = { 3, 1, 2, 4 };   /* (0->0) 3, (0->1) 1, (1->0) 2, (1->1) 4 */
	struct tex_path_problem pp = { .n_frags = 2, .k = 2, .take = take, .frag = frag,
				       .cost = TEX_COST_DISTANCE, .end_gap = gap };
	int paths[4 * 2];

	CHECK(tex_find_paths(&pp, 4, paths) == 4);
	CHECK(paths[0] == 0 && paths[1] == 1);
	CHECK(paths[2] == 1 && paths[3] == 0);
	CHECK(paths[4] == 0 && paths[5] == 0);
	CHECK(paths[6] == 1 && paths[7] == 1);
}

int main(void)
{
	figure_5_11();
	brute_force();
	distance_cost();
	return 0;
}
