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

/* Maps the pages of a fresh zeroed allocation (xcalloc) now, by writing a zero into each:
 * the kernel maps a calloc'd block page by page at its first write, and a tracking step that
 * is the first to write its frame-sized scratch paid for that (about 1 000 faults, 11 ms of
 * system time, on the first step at 640x480). For buffers a step writes; create time. */
void trk_prefault(void *zeroed, size_t bytes);

/* Per-limb loss detection and re-detection from the foreground (trk_limb.c,
 * trk_track_config.limb_search). Limbs are found from the body once; body and caps are
 * borrowed and must outlive it. lost, range_deg, margin: the config's limb_lost, limb_range,
 * limb_margin (0: defaults 0.3, 40, 0.3); appearance, appearance_lost: limb_appearance (0: off)
 * and limb_appearance_lost (0: 0.3). */
struct trk_limb;
struct trk_limb *trk_limb_create(const struct trk_body *body, const struct trk_capsule *caps, int n_caps,
				 double lost, double range_deg, double margin, double appearance,
				 double appearance_lost);
void trk_limb_destroy(struct trk_limb *ls); /* NULL is fine */
void trk_limb_reset(struct trk_limb *ls);   /* the random hypotheses start again (track start) */
int trk_limb_count(const struct trk_limb *ls); /* limbs found in the body */

/* What one search looks at, all at the estimate of frame t+1 (level 0, borrowed). */
struct trk_limb_frame {
	const struct trk_camera *cam;
	unsigned width, height;
	const uint8_t *labels;     /* support map (trk_support_render) at values */
	const uint8_t *fg;         /* foreground mask */
	const size_t *seg_pixels, *seg_fg; /* per joint: support pixels, of them foreground */
	const double *prev;        /* frame t's pose, tried as a hypothesis; NULL: none */
	const double *lo, *hi;     /* joint limits or NULL */
	/* For the appearance (limb_appearance; img NULL: not used): the support map's depth at
	 * values (as trk_camera_project gives it), and the frame's pyramid level img_level. */
	const float *depth;
	const struct trk_image *img;
	unsigned img_level;
};
/* With limb_appearance: keeps the limb surface points the frame shows at values (the start
 * frame: fr's labels, depth and image at that pose) and their brightness, the appearance a
 * hypothesis is compared with. */
void trk_limb_capture(struct trk_limb *ls, const struct trk_limb_frame *fr, const double *values);
/* The same for the limbs the last trk_limb_search did not flag, from a frame known to be good
 * (limb_appearance_refresh): their appearance is then the last good frame's. */
void trk_limb_refresh(struct trk_limb *ls, const struct trk_limb_frame *fr, const double *values);
/* Flags every limb one of whose segments (with enough support pixels) has under `lost` of them
 * on foreground, and searches its joint angles with the rest of values held; a hypothesis
 * that scores clearly better replaces them in values. Returns the limbs moved, *flagged (may
 * be NULL) gets the limbs flagged. Does not allocate. */
int trk_limb_search(struct trk_limb *ls, const struct trk_limb_frame *fr, double *values, int *flagged);
