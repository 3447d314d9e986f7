/* SPDX-License-Identifier: MIT */
/* trk_pyramid: Gaussian image pyramids built into buffers made once per image size. */
#include "tracker/tracker.h"

#include <errno.h>
#include <stdlib.h>

#define LOG_TAG "tracker"
#include "common/log.h"
#include "common/xalloc.h"
#include "tracker/trk_private.h"

struct trk_pyramid {
	unsigned n_levels;
	struct trk_image level[TRK_MAX_LEVELS];
	struct trk_image raw; /* the luma as float, before the level-0 smoothing */
	float *scratch;       /* width + 4 floats */
};

/* Levels down to a short side of about 40 pixels, and at least 3 while a side can halve. */
static unsigned auto_levels(unsigned width, unsigned height)
{
	unsigned side = width < height ? width : height, n = 1;

	while (n < TRK_MAX_LEVELS && (side >= 80 || (n < 3 && side >= 8))) {
		side = (side + 1) / 2;
		n++;
	}
	return n;
}

int trk_pyramid_create(unsigned width, unsigned height, unsigned levels, struct trk_pyramid **out)
{
	struct trk_pyramid *pyr;
	int err;

	*out = NULL;
	if (levels == 0)
		levels = auto_levels(width, height);
	if (levels > TRK_MAX_LEVELS) {
		log_error("pyramid: %u levels asked, at most %d", levels, TRK_MAX_LEVELS);
		return -EINVAL;
	}
	pyr = xcalloc(1, sizeof(*pyr));
	err = trk_image_create(&pyr->raw, width, height);
	if (err < 0) {
		log_error("pyramid: bad image size %ux%u", width, height);
		free(pyr);
		return err;
	}
	pyr->n_levels = levels;
	for (unsigned l = 0; l < levels; l++) {
		trk_image_create(&pyr->level[l], width, height); /* sizes only shrink: cannot fail */
		width = (width + 1) / 2;
		height = (height + 1) / 2;
	}
	pyr->scratch = trk_alloc_aligned((pyr->raw.width + 4) * sizeof(float));
	*out = pyr;
	return 0;
}

void trk_pyramid_destroy(struct trk_pyramid *pyr)
{
	if (!pyr)
		return;
	for (unsigned l = 0; l < pyr->n_levels; l++)
		trk_image_destroy(&pyr->level[l]);
	trk_image_destroy(&pyr->raw);
	free(pyr->scratch);
	free(pyr);
}

unsigned trk_pyramid_levels(const struct trk_pyramid *pyr)
{
	return pyr->n_levels;
}

void trk_pyramid_build(struct trk_pyramid *pyr, const uint8_t *luma, size_t luma_stride, int smooth0)
{
	if (smooth0) {
		trk_image_from_luma(&pyr->raw, luma, luma_stride);
		trk_smooth(&pyr->raw, &pyr->level[0], pyr->scratch);
	} else {
		trk_image_from_luma(&pyr->level[0], luma, luma_stride);
	}
	for (unsigned l = 1; l < pyr->n_levels; l++)
		trk_pyr_down(&pyr->level[l - 1], &pyr->level[l], pyr->scratch);
}

const struct trk_image *trk_pyramid_level(const struct trk_pyramid *pyr, unsigned level)
{
	return level < pyr->n_levels ? &pyr->level[level] : NULL;
}
