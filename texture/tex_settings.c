/* SPDX-License-Identifier: MIT */
/* tex_settings: the values of mocap texture's settings (options and --config lines),
 * moved here from cli/cmd_texture.c so a fuzzer reaches them with the config parser. */
#include "texture/tex_settings.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/digits.h"

void tex_settings_default(struct tex_settings *s)
{
	memset(s, 0, sizeof(*s));
	tex_options_default(&s->o);
	tex_pca_options_default(&s->po);
}

bool tex_setting_value_optional(const char *name)
{
	return !strcmp(name, "scale") || !strcmp(name, "demean") || !strcmp(name, "plant-feet");
}

/* A finite decimal number in lo..hi, starting with a digit or a point (no blanks, signs,
 * "nan", "inf" or hex). The upper bounds keep the products in the distances finite: a
 * --deriv-weight of 1e308 overflows the distance sums to infinity, which leaves the
 * ranking of the matches meaningless. */
static bool number(const char *v, double lo, double hi, bool lo_open, double *out)
{
	char *end;
	double x;

	if (!isdigit((unsigned char)*v) && *v != '.')
		return false;
	if (strpbrk(v, "xX"))  /* hex */
		return false;
	errno = 0;
	x = strtod(v, &end);
	if (*end || errno || !isfinite(x) || x < lo || (lo_open && x == lo) || x > hi)
		return false;
	*out = x;
	return true;
}

/* "A-B" (or "A") with 2 <= A <= B <= TEX_MAX_BANDS. */
static bool bands(const char *v, int *lo, int *hi)
{
	const char *dash = strchr(v, '-');
	char first[16];
	long a, b;

	if (!dash) {
		if (!digits_in_range(v, 2, TEX_MAX_BANDS, &a))
			return false;
		*lo = *hi = (int)a;
		return true;
	}
	if ((size_t)(dash - v) >= sizeof(first))
		return false;
	memcpy(first, v, (size_t)(dash - v));
	first[dash - v] = 0;
	if (!digits_in_range(first, 2, TEX_MAX_BANDS, &a) || !digits_in_range(dash + 1, a, TEX_MAX_BANDS, &b))
		return false;
	*lo = (int)a;
	*hi = (int)b;
	return true;
}

static bool yes_no(const char *v, bool *on)
{
	if (!v || !strcmp(v, "1") || !strcmp(v, "yes") || !strcmp(v, "true"))
		*on = true;
	else if (!strcmp(v, "0") || !strcmp(v, "no") || !strcmp(v, "false"))
		*on = false;
	else
		return false;
	return true;
}

#define FAIL(...) do { snprintf(err, err_len, __VA_ARGS__); return -EINVAL; } while (0)

/* The numbers: name, the option as messages name it, range, where it goes. */
static int set_whole(struct tex_settings *s, const char *name, const char *v, char *err,
		     size_t err_len, bool *done)
{
	static const struct { const char *name, *opt; long lo, hi; size_t off; bool po; } ints[] = {
		{ "paths", "--paths", 1, 100, offsetof(struct tex_options, paths), false },
		{ "P", "--paths", 1, 100, offsetof(struct tex_options, paths), false },
		{ "matches", "--matches", 1, 1000, offsetof(struct tex_options, matches), false },
		{ "bands", "--bands", 2, TEX_MAX_BANDS, offsetof(struct tex_options, n_bands), false },
		{ "blend", "--blend", 0, 1000, offsetof(struct tex_options, blend), false },
		{ "plant-blend", "--plant-blend", 0, 1000,
		  offsetof(struct tex_options, plant) + offsetof(struct tex_plant_options, blend), false },
		{ "pca-window", "--pca-window", 1, 100000, offsetof(struct tex_pca_options, window), true },
	};
	long l;

	*done = false;
	for (size_t i = 0; i < sizeof(ints) / sizeof(*ints); i++) {
		if (strcmp(name, ints[i].name))
			continue;
		*done = true;
		if (!digits_in_range(v, ints[i].lo, ints[i].hi, &l))
			FAIL("%s: expected a whole number in %ld..%ld, got '%s'", ints[i].opt, ints[i].lo,
			     ints[i].hi, v);
		*(int *)((char *)(ints[i].po ? (void *)&s->po : (void *)&s->o) + ints[i].off) = (int)l;
		return 0;
	}
	return 0;
}

int tex_settings_set(struct tex_settings *s, const char *name, const char *val, char *err,
		     size_t err_len)
{
	const char **str = NULL;
	bool on, done;
	double d;
	int rc;

	if (!strcmp(name, "scale") || !strcmp(name, "demean")) {
		if (!yes_no(val, &on))
			FAIL("--%s takes no value (or yes/no)", name);
		if (!strcmp(name, "scale"))
			s->o.scale = on;
		else
			s->o.demean = on;
		return 0;
	}
	if (!strcmp(name, "plant-feet")) {
		s->o.plant_feet = val ? val : "auto";
		return 0;
	}
	if (!strcmp(name, "sketch"))
		str = &s->sketch;
	else if (!strcmp(name, "output") || !strcmp(name, "o"))
		str = &s->out;
	else if (!strcmp(name, "map"))
		str = &s->map;
	else if (!strcmp(name, "plot"))
		str = &s->plot;
	else if (!strcmp(name, "match"))
		str = &s->match;
	else if (!strcmp(name, "synthesize"))
		str = &s->synth;
	else if (!strcmp(name, "texture"))
		str = &s->tex;
	if (!val) {
		static const char *const known[] = {
			"data", "sketch", "output", "o", "map", "plot", "match", "synthesize",
			"texture", "paths", "P", "matches", "bands", "blend", "plant-blend",
			"pca-window", "match-band", "texture-bands", "cost", "rotations", "method",
			"pca-coef", "max-stretch", "deriv-weight", "plant-height", "plant-speed",
		};

		for (size_t i = 0; i < sizeof(known) / sizeof(*known); i++)
			if (!strcmp(name, known[i]))
				FAIL("--%s needs a value", name);
		FAIL("unknown option --%s (see --help)", name);
	}
	if (str) {
		*str = val;
		return 0;
	}
	if (!strcmp(name, "data")) {
		if (s->n_data == TEX_SETTINGS_MAX_DATA)
			FAIL("at most %d --data takes", TEX_SETTINGS_MAX_DATA);
		s->data[s->n_data++] = val;
		return 0;
	}
	rc = set_whole(s, name, val, err, err_len, &done);
	if (done)
		return rc;
	if (!strcmp(name, "match-band")) {
		long l;

		if (!strcmp(val, "auto"))
			s->o.match_band = TEX_MATCH_BAND_AUTO;
		else if (digits_in_range(val, 1, TEX_MAX_BANDS, &l))
			s->o.match_band = (int)l;
		else
			FAIL("--match-band: auto or a whole number in 1..%d, got '%s'", TEX_MAX_BANDS, val);
	} else if (!strcmp(name, "texture-bands")) {
		if (!bands(val, &s->o.texture_lo, &s->o.texture_hi))
			FAIL("--texture-bands: want A-B with 2 <= A <= B <= %d, not '%s'", TEX_MAX_BANDS, val);
	} else if (!strcmp(name, "cost")) {
		if (!strcmp(val, "consecutive"))
			s->o.cost = TEX_COST_CONSECUTIVE;
		else if (!strcmp(val, "distance"))
			s->o.cost = TEX_COST_DISTANCE;
		else
			FAIL("--cost: consecutive or distance, not '%s'", val);
	} else if (!strcmp(name, "rotations")) {
		if (!strcmp(val, "vector"))
			s->o.rotations = TEX_ROT_VECTOR;
		else if (!strcmp(val, "euler"))
			s->o.rotations = TEX_ROT_EULER;
		else
			FAIL("--rotations: vector or euler, not '%s'", val);
	} else if (!strcmp(name, "method")) {
		if (strcmp(val, "fragment") && strcmp(val, "pca"))
			FAIL("--method: fragment or pca, not '%s'", val);
		s->pca = !strcmp(val, "pca");
	} else if (!strcmp(name, "pca-coef")) {
		if (!strcmp(val, "solve"))
			s->po.coef = TEX_PCA_SOLVE;
		else if (!strcmp(val, "project"))
			s->po.coef = TEX_PCA_PROJECT;
		else
			FAIL("--pca-coef: solve or project, not '%s'", val);
	} else if (!strcmp(name, "max-stretch")) {
		if (!number(val, 1, 1e6, false, &d))
			FAIL("--max-stretch: a number in 1..1e6, not '%s'", val);
		s->o.max_stretch = d;
	} else if (!strcmp(name, "deriv-weight")) {
		if (!number(val, 0, 1e6, false, &d))
			FAIL("--deriv-weight: a number in 0..1e6, not '%s'", val);
		s->o.deriv_weight = d;
	} else if (!strcmp(name, "plant-height") || !strcmp(name, "plant-speed")) {
		if (!number(val, 0, 1e6, true, &d))
			FAIL("--%s: a number > 0 (up to 1e6), not '%s'", name, val);
		if (!strcmp(name, "plant-height"))
			s->o.plant.height_tol = d;
		else
			s->o.plant.speed_tol = d;
	} else {
		FAIL("unknown option --%s (see --help)", name);
	}
	return 0;
}

int tex_settings_check(const struct tex_settings *s, char *err, size_t err_len)
{
	if (!s->n_data || !s->sketch || !s->out || !s->match)
		FAIL("need --data, --sketch, --match and -o (see --help)");
	if (!s->synth && !s->tex)
		FAIL("nothing to do: give --synthesize and/or --texture");
	return 0;
}
