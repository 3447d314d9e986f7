/* SPDX-License-Identifier: MIT */
/* tex_settings: the settings of `mocap texture` by name (its options, and the lines of its
 * --config files), each value checked here so the command line and the files, and the
 * fuzzer, go through one parser. */
#pragma once
#include <stdbool.h>
#include <stddef.h>

#include "texture/pca.h"
#include "texture/texture.h"

#define TEX_SETTINGS_MAX_DATA 16

struct tex_settings {
	const char *data[TEX_SETTINGS_MAX_DATA];  /* the takes, in order */
	int n_data;
	/* NULL: not given */
	const char *sketch, *out, *map, *match, *synth, *tex, *plot;
	struct tex_options o;
	bool pca;                  /* method pca */
	struct tex_pca_options po;
};

void tex_settings_default(struct tex_settings *s);
/* True for the settings whose value may be left out: "scale" and "demean" (yes/no, bare
 * = yes) and "plant-feet" (joint globs, bare = the feet found by name). */
bool tex_setting_value_optional(const char *name);
/* Applies one setting: name is the long option without "--" (or "o", "P"), value NULL
 * when none was given. s keeps the value pointer (strings are not copied: the caller
 * keeps them alive). "config" is not one: the command reads files. Returns 0, or
 * -EINVAL with a one-line reason naming the option in err, s unchanged. */
int tex_settings_set(struct tex_settings *s, const char *name, const char *value, char *err,
		     size_t err_len);
/* What a run needs once every setting is in: data, sketch, match, output, and synthesize
 * and/or texture. Returns 0 or -EINVAL with the reason in err. */
int tex_settings_check(const struct tex_settings *s, char *err, size_t err_len);
