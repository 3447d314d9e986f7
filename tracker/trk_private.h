/* SPDX-License-Identifier: MIT */
/* trk_private: kernels shared between the tracker's files; not part of the module's interface. */
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "tracker/tracker.h"

/* The hot kernels are compiled twice on x86-64, for the baseline (SSE2) and for AVX2, and the
 * loader picks one for the CPU (GCC/clang function multi-versioning). Elsewhere they are
 * compiled once for the target. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__SANITIZE_ADDRESS__)
#define TRK_HOT __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define TRK_HOT
#endif
/* Kept out of line (gcc; clang refuses noinline beside target_clones, and never inlines a
 * multiversioned function anyway). */
#ifdef __clang__
#define TRK_NOINLINE
#else
#define TRK_NOINLINE __attribute__((noinline))
#endif

/* n bilinear samples of src at (sx + i dsx, sy + i dsy), i = 0..n-1, into out. A sample
 * outside the outer pixel centres gets `outside`. Returns the number of outside samples. */
size_t trk_warp_row(const struct trk_image *src, double sx, double sy, double dsx, double dsy,
		    unsigned n, float *out, float outside);

/* Aligned allocation that aborts on out of memory (as xalloc does). */
void *trk_alloc_aligned(size_t bytes);
