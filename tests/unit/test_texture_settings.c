/* SPDX-License-Identifier: MIT */
/* mocap texture's settings by name (texture/tex_settings.c): every option's value taken as
 * the command line documents it, refused with a one-line reason naming the option and the
 * settings left as they were, and the values the old strtol/strtod parsing let through
 * (blanks, signs, hex, huge weights) refused. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "texture/tex_settings.h"
#include "tests/check.h"

static struct tex_settings s;
static char err[300];

static int set(const char *name, const char *value)
{
	err[0] = 0;
	return tex_settings_set(&s, name, value, err, sizeof(err));
}

/* Refused with a reason naming want, nothing changed. */
static void refused(const char *name, const char *value, const char *want)
{
	struct tex_settings before = s;

	CHECK(set(name, value) == -EINVAL);
	CHECK(strstr(err, want) != NULL && !strchr(err, '\n'));
	CHECK(!memcmp(&s, &before, sizeof(s)));
}

int main(void)
{
	tex_settings_default(&s);
	CHECK(s.o.paths == 1 && s.o.n_bands == 8 && s.o.match_band == 4 && !s.pca && !s.n_data);

	/* Accepted as documented. */
	CHECK(set("data", "a.bvh") == 0 && set("data", "b.bvh") == 0 && s.n_data == 2);
	CHECK(!strcmp(s.data[1], "b.bvh"));
	CHECK(set("P", "5") == 0 && s.o.paths == 5 && set("paths", "100") == 0 && s.o.paths == 100);
	CHECK(set("texture-bands", "3-5") == 0 && s.o.texture_lo == 3 && s.o.texture_hi == 5);
	CHECK(set("texture-bands", "4") == 0 && s.o.texture_lo == 4 && s.o.texture_hi == 4);
	CHECK(set("match-band", "auto") == 0 && s.o.match_band == TEX_MATCH_BAND_AUTO);
	CHECK(set("match-band", "3") == 0 && s.o.match_band == 3);
	CHECK(set("scale", NULL) == 0 && s.o.scale && set("scale", "no") == 0 && !s.o.scale);
	CHECK(set("plant-feet", NULL) == 0 && !strcmp(s.o.plant_feet, "auto"));
	CHECK(set("plant-height", "0.1") == 0 && s.o.plant.height_tol == 0.1);
	CHECK(set("max-stretch", "2.5") == 0 && s.o.max_stretch == 2.5);
	CHECK(set("deriv-weight", "0") == 0 && s.o.deriv_weight == 0);
	CHECK(set("deriv-weight", "1e3") == 0 && s.o.deriv_weight == 1000);
	CHECK(set("method", "pca") == 0 && s.pca && set("pca-window", "7") == 0 && s.po.window == 7);
	CHECK(set("cost", "distance") == 0 && s.o.cost == TEX_COST_DISTANCE);
	CHECK(set("o", "out.bvh") == 0 && !strcmp(s.out, "out.bvh"));
	CHECK(tex_settings_set(&s, "blend", "0", NULL, 0) == 0 && s.o.blend == 0);

	/* Refused, naming the option; the old values kept. */
	refused("paths", "0", "--paths: expected a whole number in 1..100, got '0'");
	refused("P", "101", "--paths");
	refused("blend", "x", "--blend");
	refused("frobnicate", "3", "unknown option --frobnicate");
	refused("frobnicate", NULL, "unknown option --frobnicate");
	refused("sketch", NULL, "--sketch needs a value");
	refused("bands", NULL, "--bands needs a value");
	refused("scale", "maybe", "--scale takes no value");
	refused("texture-bands", "1-3", "--texture-bands");
	refused("texture-bands", "3-2", "--texture-bands");
	refused("match-band", "9", "--match-band");
	refused("plant-height", "0", "--plant-height");
	/* What strtol and strtod let through before: blanks, signs, hex, overflow, and
	 * weights so large the distances overflowed to infinity. */
	refused("paths", "+3", "--paths");
	refused("paths", " 3", "--paths");
	refused("blend", "-0", "--blend");
	refused("pca-window", "99999999999999999999", "--pca-window");
	refused("texture-bands", "2- 3", "--texture-bands");
	refused("texture-bands", "+2-3", "--texture-bands");
	refused("texture-bands", "2-+3", "--texture-bands");
	refused("max-stretch", "0x10", "--max-stretch");
	refused("max-stretch", "nan", "--max-stretch");
	refused("max-stretch", "inf", "--max-stretch");
	refused("max-stretch", "1e7", "--max-stretch");
	refused("deriv-weight", "1e308", "--deriv-weight");
	refused("deriv-weight", " 1", "--deriv-weight");
	refused("plant-speed", "-1", "--plant-speed");
	for (int i = s.n_data; i < TEX_SETTINGS_MAX_DATA; i++)
		CHECK(set("data", "x.bvh") == 0);
	refused("data", "one-too-many.bvh", "at most 16");

	/* What a run needs. */
	tex_settings_default(&s);
	CHECK(tex_settings_check(&s, err, sizeof(err)) == -EINVAL && strstr(err, "need --data"));
	CHECK(set("data", "d.bvh") == 0 && set("sketch", "s.bvh") == 0 && set("match", "*") == 0);
	CHECK(set("output", "o.bvh") == 0);
	CHECK(tex_settings_check(&s, err, sizeof(err)) == -EINVAL && strstr(err, "nothing to do"));
	CHECK(set("texture", "*") == 0 && tex_settings_check(&s, err, sizeof(err)) == 0);
	return 0;
}
