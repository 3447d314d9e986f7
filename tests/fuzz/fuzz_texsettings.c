/* SPDX-License-Identifier: MIT */
/* libFuzzer target: a `mocap texture --config` file end to end up to the run, on arbitrary
 * bytes: its lines (tex_config_parse) and every setting's value (tex_settings_set, as
 * cli/cmd_texture.c applies them), each accepted value checked against what its option
 * promises, each refusal against its one-line reason; no texturing is run. */
#include <ctype.h>
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "texture/tex_settings.h"
#include "texture/texture.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check(bool ok)
{
	if (!ok)
		abort();
}

/* Strings the settings keep point into the parsed text (or are the built-in "auto"). */
static void check_str(const char *p, const struct tex_config *cfg, size_t size)
{
	check(!p || (p >= cfg->text && p <= cfg->text + size) || !strcmp(p, "auto"));
}

static void check_settings(const struct tex_settings *s, const struct tex_config *cfg, size_t size)
{
	const struct tex_options *o = &s->o;

	check(s->n_data >= 0 && s->n_data <= TEX_SETTINGS_MAX_DATA);
	for (int i = 0; i < s->n_data; i++)
		check(s->data[i] && s->data[i] >= cfg->text && s->data[i] <= cfg->text + size);
	check_str(s->sketch, cfg, size), check_str(s->out, cfg, size), check_str(s->map, cfg, size);
	check_str(s->match, cfg, size), check_str(s->synth, cfg, size), check_str(s->tex, cfg, size);
	check_str(s->plot, cfg, size), check_str(o->plant_feet, cfg, size);
	check(o->paths >= 1 && o->paths <= 100 && o->matches >= 1 && o->matches <= 1000);
	check(o->n_bands >= 2 && o->n_bands <= TEX_MAX_BANDS);
	check(o->match_band == TEX_MATCH_BAND_AUTO || (o->match_band >= 1 && o->match_band <= TEX_MAX_BANDS));
	check(o->texture_lo >= 2 && o->texture_lo <= o->texture_hi && o->texture_hi <= TEX_MAX_BANDS);
	check(o->blend >= 0 && o->blend <= 1000 && o->plant.blend >= 0 && o->plant.blend <= 1000);
	check(isfinite(o->max_stretch) && o->max_stretch >= 1 && o->max_stretch <= 1e6);
	check(isfinite(o->deriv_weight) && o->deriv_weight >= 0 && o->deriv_weight <= 1e6);
	check(isfinite(o->plant.height_tol) && o->plant.height_tol > 0 && o->plant.height_tol <= 1e6);
	check(isfinite(o->plant.speed_tol) && o->plant.speed_tol > 0 && o->plant.speed_tol <= 1e6);
	check(o->cost == TEX_COST_CONSECUTIVE || o->cost == TEX_COST_DISTANCE);
	check(o->rotations == TEX_ROT_VECTOR || o->rotations == TEX_ROT_EULER);
	check(s->po.coef == TEX_PCA_SOLVE || s->po.coef == TEX_PCA_PROJECT);
	check(s->po.window >= 0 && s->po.window <= 100000);
}

/* A whole number an option took is written in digits, and is the number stored. */
static void check_whole(const char *v, long stored)
{
	long x = 0;

	check(v && *v);
	for (const char *p = v; *p; p++) {
		check(isdigit((unsigned char)*p) && x < 1000000);
		x = x * 10 + (*p - '0');
	}
	check(x == stored);
}

/* What the option named says its value became. */
static void check_value(const char *name, const char *v, const struct tex_settings *s)
{
	if (!strcmp(name, "paths") || !strcmp(name, "P"))
		check_whole(v, s->o.paths);
	else if (!strcmp(name, "matches"))
		check_whole(v, s->o.matches);
	else if (!strcmp(name, "bands"))
		check_whole(v, s->o.n_bands);
	else if (!strcmp(name, "blend"))
		check_whole(v, s->o.blend);
	else if (!strcmp(name, "plant-blend"))
		check_whole(v, s->o.plant.blend);
	else if (!strcmp(name, "pca-window"))
		check_whole(v, s->po.window);
	else if (!strcmp(name, "match-band") && strcmp(v, "auto"))
		check_whole(v, s->o.match_band);
	else if (!strcmp(name, "texture-bands")) {
		const char *dash = strchr(v, '-');
		char lo[16] = "";

		check(!dash || (size_t)(dash - v) < sizeof(lo));
		memcpy(lo, v, dash ? (size_t)(dash - v) : 0);
		check_whole(dash ? lo : v, s->o.texture_lo);
		check_whole(dash ? dash + 1 : v, s->o.texture_hi);
	} else if (!strcmp(name, "max-stretch") || !strcmp(name, "deriv-weight") ||
		   !strcmp(name, "plant-height") || !strcmp(name, "plant-speed")) {
		/* Plain decimal: digits, at most one point, an optional exponent. */
		check(strspn(v, "0123456789.eE+-") == strlen(v) && (isdigit((unsigned char)*v) || *v == '.'));
	} else if (!strcmp(name, "sketch"))
		check(s->sketch == v);
	else if (!strcmp(name, "data"))
		check(s->n_data > 0 && s->data[s->n_data - 1] == v);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct tex_config *cfg = NULL;
	struct tex_settings s, before;
	struct mo_error perr;
	char err[300];

	if (tex_config_parse(data, size, &cfg, &perr) != 0)
		return 0;  /* the lines are fuzz_texconfig's */
	tex_settings_default(&s);
	check_settings(&s, cfg, size);
	for (int i = 0; i < cfg->n; i++) {
		const struct tex_config_setting *st = &cfg->setting[i];

		if (!strcmp(st->name, "config"))
			continue;  /* the command reads that file; nothing to parse here */
		before = s;
		err[0] = 0;
		if (tex_settings_set(&s, st->name, st->value, err, sizeof(err))) {
			/* Refused: one line, naming the option, the settings as they were. */
			check(err[0] && !strchr(err, '\n') && strstr(err, "--"));
			check(!memcmp(&s, &before, sizeof(s)));
			break;  /* the command stops at the first bad line */
		}
		check_settings(&s, cfg, size);
		if (st->value)
			check_value(st->name, st->value, &s);
	}
	err[0] = 0;
	if (tex_settings_check(&s, err, sizeof(err)))
		check(err[0] && !strchr(err, '\n'));
	tex_config_destroy(cfg);
	return 0;
}
