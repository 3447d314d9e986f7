/* SPDX-License-Identifier: MIT */
/* tex_path: the P best paths through the K matches of every sketch fragment (5.3.3).
 *
 * Consecutive mode: a join costs W (more than any sum of ranks) unless the two data
 * fragments were consecutive, and each chosen rank adds its rank, so paths are ordered
 * by most consecutive joins and then by match rank. A candidate other than the best is
 * only allowed where it is joined consecutively to a neighbour: a path is then fixed by
 * its runs of consecutive fragments (everything else takes the best match), so distinct
 * paths are distinct choices of runs, which is what an animator wants to compare (5.5).
 * The paths come out of an A* search over path prefixes whose heuristic is the exact
 * cost-to-go (a backward pass), so they appear best first and each exactly once. */
#include "texture/texture.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "common/xalloc.h"

#define MAX_NODES (1u << 22)   /* prefixes kept before giving up on finding more paths */

struct node {
	double g;              /* cost so far, including this node */
	int parent;
	int f, r;
	bool must_link;        /* this node took a rank > 0 without a link to its predecessor */
};

struct heap_item {
	double key;
	int f;                 /* deeper prefixes first among equal keys: paths finish */
	int node;
};

struct search {
	const struct tex_path_problem *pp;
	double w;              /* cost of a non-consecutive join */
	double *h;             /* [((f * k) + r) * 2 + must_link] exact cost-to-go */
	struct node *nodes;
	size_t n_nodes, cap_nodes;
	struct heap_item *heap;
	size_t n_heap, cap_heap;
};

static bool valid(const struct tex_path_problem *pp, int f, int r)
{
	return pp->take[f * pp->k + r] >= 0;
}

static bool consecutive(const struct tex_path_problem *pp, int f, int a, int b)
{
	int ia = f * pp->k + a, ib = (f + 1) * pp->k + b;

	return pp->take[ia] >= 0 && pp->take[ia] == pp->take[ib] &&
	       pp->frag[ib] == pp->frag[ia] + 1;
}

static double node_cost(const struct search *s, int r)
{
	/* In distance mode ranks only break ties. */
	return s->pp->cost == TEX_COST_CONSECUTIVE ? (double)r : 1e-9 * r;
}

/* The step from (f, a) to (f+1, b): its cost, or INFINITY where not allowed, and the
 * must_link flag of b. */
static double step_cost(const struct search *s, int f, int a, bool a_must, int b, bool *b_must)
{
	const struct tex_path_problem *pp = s->pp;
	bool consec;

	if (!valid(pp, f + 1, b))
		return INFINITY;
	*b_must = false;
	if (pp->cost == TEX_COST_DISTANCE)
		return pp->end_gap[((size_t)f * pp->k + a) * pp->k + b] + node_cost(s, b);
	consec = consecutive(pp, f, a, b);
	if (a_must && !consec)
		return INFINITY;
	*b_must = b > 0 && !consec;
	return (consec ? 0 : s->w) + node_cost(s, b);
}

static double *h_at(const struct search *s, int f, int r, bool must)
{
	return &s->h[((size_t)f * s->pp->k + r) * 2 + must];
}

static void cost_to_go(struct search *s)
{
	const struct tex_path_problem *pp = s->pp;
	int last = pp->n_frags - 1;

	for (int r = 0; r < pp->k; r++) {
		*h_at(s, last, r, false) = 0;
		*h_at(s, last, r, true) = INFINITY;
	}
	for (int f = last - 1; f >= 0; f--)
		for (int a = 0; a < pp->k; a++)
			for (int must = 0; must < 2; must++) {
				double best = INFINITY;

				for (int b = 0; b < pp->k; b++) {
					bool bm;
					double c = step_cost(s, f, a, must, b, &bm);

					if (isfinite(c))
						best = fmin(best, c + *h_at(s, f + 1, b, bm));
				}
				*h_at(s, f, a, must) = best;
			}
}

static bool item_less(const struct heap_item *x, const struct heap_item *y)
{
	if (x->key != y->key)
		return x->key < y->key;
	if (x->f != y->f)
		return x->f > y->f;
	return x->node < y->node;
}

static void heap_push(struct search *s, double key, int f, int node)
{
	size_t i;

	if (s->n_heap == s->cap_heap) {
		s->cap_heap = s->cap_heap ? 2 * s->cap_heap : 256;
		s->heap = xreallocarray(s->heap, s->cap_heap, sizeof(*s->heap));
	}
	i = s->n_heap++;
	s->heap[i] = (struct heap_item){ key, f, node };
	while (i > 0) {
		size_t up = (i - 1) / 2;

		if (!item_less(&s->heap[i], &s->heap[up]))
			break;
		struct heap_item t = s->heap[i];
		s->heap[i] = s->heap[up];
		s->heap[up] = t;
		i = up;
	}
}

static struct heap_item heap_pop(struct search *s)
{
	struct heap_item top = s->heap[0];
	size_t i = 0;

	s->heap[0] = s->heap[--s->n_heap];
	for (;;) {
		size_t l = 2 * i + 1, r = l + 1, best = i;

		if (l < s->n_heap && item_less(&s->heap[l], &s->heap[best]))
			best = l;
		if (r < s->n_heap && item_less(&s->heap[r], &s->heap[best]))
			best = r;
		if (best == i)
			break;
		struct heap_item t = s->heap[i];
		s->heap[i] = s->heap[best];
		s->heap[best] = t;
		i = best;
	}
	return top;
}

static int add_node(struct search *s, double g, int parent, int f, int r, bool must)
{
	if (s->n_nodes == s->cap_nodes) {
		s->cap_nodes = s->cap_nodes ? 2 * s->cap_nodes : 1024;
		s->nodes = xreallocarray(s->nodes, s->cap_nodes, sizeof(*s->nodes));
	}
	s->nodes[s->n_nodes] = (struct node){ g, parent, f, r, must };
	return (int)s->n_nodes++;
}

int tex_find_paths(const struct tex_path_problem *pp, int p, int *paths)
{
	struct search s = { .pp = pp };
	int found = 0;

	if (pp->n_frags <= 0 || pp->k <= 0 || p <= 0)
		return 0;
	s.w = (double)pp->k * pp->n_frags + 1.0;
	s.h = xmalloc((size_t)pp->n_frags * pp->k * 2 * sizeof(*s.h));
	cost_to_go(&s);
	for (int r = 0; r < pp->k; r++) {
		bool must = pp->cost == TEX_COST_CONSECUTIVE && r > 0;
		double g = node_cost(&s, r);
		double key = g + *h_at(&s, 0, r, must);

		if (valid(pp, 0, r) && isfinite(key))
			heap_push(&s, key, 0, add_node(&s, g, -1, 0, r, must));
	}
	while (s.n_heap && found < p && s.n_nodes < MAX_NODES) {
		struct heap_item it = heap_pop(&s);
		struct node nd = s.nodes[it.node];

		if (nd.f == pp->n_frags - 1) {
			int *path = paths + (size_t)found * pp->n_frags;

			for (int i = it.node; i >= 0; i = s.nodes[i].parent)
				path[s.nodes[i].f] = s.nodes[i].r;
			found++;
			continue;
		}
		for (int b = 0; b < pp->k; b++) {
			bool bm;
			double c = step_cost(&s, nd.f, nd.r, nd.must_link, b, &bm);
			double key;

			if (!isfinite(c))
				continue;
			key = nd.g + c + *h_at(&s, nd.f + 1, b, bm);
			if (isfinite(key))
				heap_push(&s, key, nd.f + 1,
					  add_node(&s, nd.g + c, it.node, nd.f + 1, b, bm));
		}
	}
	free(s.h);
	free(s.nodes);
	free(s.heap);
	return found;
}
