/* SPDX-License-Identifier: MIT */
/* mocap texture: enhance a keyframed sketch with the motion texture of recorded takes. */
#include "cli/cli.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "common/file.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "texture/pca.h"
#include "texture/tex_settings.h"
#include "texture/texture.h"

#define MAX_TAKES TEX_SETTINGS_MAX_DATA

static const char usage_text[] =
	"usage: mocap texture --data D.bvh [--data D2.bvh ...] --sketch S.bvh\n"
	"                     --match GLOBS [--synthesize GLOBS] [--texture GLOBS] -o OUT [options]\n"
	"\n"
	"Fragment-based texturing and synthesis (Pullen 2002, chapter 5). The sketch's\n"
	"matching channels are cut into fragments at the turning points of a low band and\n"
	"matched against the data; synthesized channels are built from the data's bands\n"
	"2..B, textured channels keep their low bands and take the texture bands from the\n"
	"data. Channels named by no option are copied unchanged.\n"
	"\n"
	"selectors: comma-separated JOINT[.CHANNEL] with fnmatch globs on the sketch, e.g.\n"
	"  --match 'LeftUpLeg.Xrotation,LeftLeg.Xrotation' --synthesize 'Spine*,*Arm*,Neck,Head'\n"
	"  --match GLOBS        matching channels; the first one places the fragment breaks\n"
	"  --synthesize GLOBS   channels built wholly from the data (not keyframed)\n"
	"  --texture GLOBS      keyframed channels to give the data's detail\n"
	"options:\n"
	"  -o, --output OUT     OUT.bvh: best result there, the others OUT-2.bvh .. OUT-P.bvh;\n"
	"                       without .bvh a prefix: OUT-1.bvh .. OUT-P.bvh\n"
	"  -P, --paths P        how many different results (paths) to write, default 1\n"
	"  --matches K          closest data fragments kept per sketch fragment, default 10\n"
	"  --match-band B|auto  band used for matching, default 4 (band 1 = highest);\n"
	"                       auto: the band where the first matching channel of the\n"
	"                       sketch moves most (its rhythm: a walk's steps)\n"
	"  --texture-bands A-B  bands replaced on textured channels, default 2-3\n"
	"  --bands N            pyramid depth, default 8 (fewer on short takes)\n"
	"  --blend N            blend length at joins in frames, default 10\n"
	"  --scale              scale matched data by the s minimizing |M s - A|\n"
	"  --cost consecutive|distance   path cost: consecutive fragments (default) or the\n"
	"                       distance between fragment ends\n"
	"  --rotations vector|euler   a joint whose three rotations share a role is analysed\n"
	"                       as its rotation vector about its mean rotation (default), or\n"
	"                       every channel as a continuous Euler curve\n"
	"  --max-stretch X      reject data fragments more than X times as long, default 4\n"
	"  --deriv-weight W     weight of the derivative term of the distance, default 1\n"
	"  --demean             compare fragments with their means removed\n"
	"  --plant-feet [JOINTS]  keep the feet planted where the sketch has them on the\n"
	"                       floor (5.4.1): contacts found in the sketch (foot low and\n"
	"                       still), the result's hips and knees turned by two-bone IK\n"
	"                       so the feet stay there, faded in and out; JOINTS are foot\n"
	"                       joint globs, by default the joints named *Foot* or *Ankle*\n"
	"  --plant-height X     contact: foot within X leg lengths of its lowest point, 0.05\n"
	"  --plant-speed X      and slower than X leg lengths per second, default 0.3\n"
	"  --plant-blend N      frames the correction fades in and out over, default 5\n"
	"  --map FILE           pairs sketch and data joints: lines 'SKETCH DATA' or\n"
	"                       'SKETCH.Xrotation DATA.Zrotation'; same names by default\n"
	"  --method fragment|pca   the fragment method of chapter 5 (default) or the PCA\n"
	"                       synthesis of chapter 4 (one result; -P, --matches, --cost\n"
	"                       and --plot do not apply), the baseline it is judged against\n"
	"  --pca-window K       PCA over the time-aligned data frames t-K..t+K (section 4.4)\n"
	"                       instead of the whole take\n"
	"  --pca-coef solve|project   PCA coefficients by a regularized least-squares solve\n"
	"                       (default) or by the thesis's projection (eq 4.8)\n"
	"  --plot DIR           draw the figures of chapter 5 for this run as SVG and PNG\n"
	"                       files in DIR (bands, fragments, matches, path, joining,\n"
	"                       texturing)\n"
	"  --config FILE        the same settings, one 'name value' per line ('#' comments);\n"
	"                       applied where it stands, so later options override it\n"
	"Takes may come from different rigs (--map) and frame rates (resampled to the\n"
	"sketch's). Euler angles are unwrapped for the analysis and written back in the\n"
	"sketch file's convention; a CMU reference T-pose in frame 0 is left out.\n"
	"Every output is written to a temporary file and renamed into place.\n";

struct args {
	struct tex_settings st;
	struct tex_config *config[8]; /* config files read; the settings point into them */
	int n_config;
};

static int read_config(const char *path, struct args *a, int depth);

/* One setting, from the command line or a config file (where names the file and line, or
 * is NULL). Returns 0, or 2 (reported in one line). */
static int set_option(struct args *a, const char *name, const char *val, int depth,
		      const char *where)
{
	char err[300];

	if (!strcmp(name, "config")) {
		if (!val)
			return cli_usage_error("texture", "%s--config needs a value", where ? where : "");
		return read_config(val, a, depth + 1);
	}
	if (tex_settings_set(&a->st, name, val, err, sizeof(err)))
		return cli_usage_error("texture", "%s%s", where ? where : "", err);
	return 0;
}

/* Reads a config file (see tex_config_parse) and applies its settings in order; the
 * parsed text stays alive for the values. */
static int read_config(const char *path, struct args *a, int depth)
{
	struct tex_config *cfg;
	struct mo_error err;
	uint8_t *data;
	size_t len;
	int rc;

	if (depth > 4 || a->n_config == 8)
		return cli_usage_error("texture", "%s: too many or too deeply nested --config files",
				       path);
	if (file_read_all(path, &data, &len))
		return 1;
	rc = tex_config_parse(data, len, &cfg, &err);
	free(data);
	if (rc) {
		fprintf(stderr, "mocap texture: %s:%d: %s\n", path, err.line, err.msg);
		return 1;
	}
	a->config[a->n_config++] = cfg; /* freed at the end: settings point into it */
	for (int i = 0; i < cfg->n; i++) {
		const struct tex_config_setting *st = &cfg->setting[i];
		char where[300];

		/* One line naming the file, the line and the reason (it was two lines). */
		snprintf(where, sizeof(where), "%s:%d: ", path, st->line);
		rc = set_option(a, st->name, st->value, depth, where);
		if (rc)
			return rc;
	}
	return 0;
}

static int parse_args(int argc, char **argv, struct args *a)
{
	char err[300];

	for (int i = 1; i < argc; i++) {
		const char *arg = argv[i], *name, *val = NULL;
		char buf[64];
		int rc;

		if (!strcmp(arg, "-o") || !strcmp(arg, "-P")) {
			name = arg + 1;
		} else if (!strncmp(arg, "--", 2) && arg[2]) {
			const char *eq = strchr(arg, '=');

			if (eq) {
				snprintf(buf, sizeof(buf), "%.*s", (int)(eq - arg - 2), arg + 2);
				name = buf;
				val = eq + 1;
			} else {
				name = arg + 2;
			}
		} else {
			return cli_usage_error("texture", "unexpected argument '%s' (see --help)", arg);
		}
		if (!val && !strcmp(name, "plant-feet")) {
			/* The joints are optional: a following word that is not an option. */
			if (i + 1 < argc && argv[i + 1][0] != '-')
				val = argv[++i];
		} else if (!val && !tex_setting_value_optional(name)) {
			if (i + 1 >= argc)
				return cli_usage_error("texture", "%s needs a value", arg);
			val = argv[++i];
		}
		rc = set_option(a, name, val, 0, NULL);
		if (rc)
			return rc;
	}
	if (tex_settings_check(&a->st, err, sizeof(err)))
		return cli_usage_error("texture", "%s", err);
	return 0;
}

/* Selects channels of the sketch; 0 or 2 (reported). */
static int select_channels(const struct mo_motion *s, const char *path, const char *opt,
		  const char *globs, int **out, int *n)
{
	int got = mo_select_channels(s, globs, NULL, 0);

	if (got < 0)
		return cli_usage_error("texture", "--%s '%s': malformed selector", opt, globs);
	if (got == 0)
		return cli_usage_error("texture", "--%s '%s': matches no channel of %s", opt, globs,
				       path);
	*out = xmalloc((size_t)got * sizeof(**out));
	*n = mo_select_channels(s, globs, *out, got);
	return 0;
}

static void label(const struct mo_motion *m, int ch, char *buf, size_t len)
{
	int j = mo_channel_joint(m, ch);

	snprintf(buf, len, "%s.%s", m->joints[j].name,
		 mo_channel_name(m->joints[j].channels[ch - m->joints[j].first_channel]));
}

static char *output_name(const char *out, int i, int n)
{
	size_t len = strlen(out);
	bool is_bvh = len > 4 && !strcmp(out + len - 4, ".bvh");
	char *name = xmalloc(len + 16);

	if (is_bvh && i == 0)
		snprintf(name, len + 16, "%s", out);
	else if (is_bvh)
		snprintf(name, len + 16, "%.*s-%d.bvh", (int)(len - 4), out, i + 1);
	else
		snprintf(name, len + 16, "%s-%d.bvh", out, i + 1);
	(void)n;
	return name;
}

/* Chapter 4: one PCA result, written where the fragment method's best one would go. */
static int run_pca(const struct tex_problem *pb, const struct args *a)
{
	struct mo_motion *m = NULL;
	char *name;
	int err;

	if (a->st.plot || a->st.o.paths > 1)
		fprintf(stderr, "mocap texture: --method pca makes one result%s\n",
			a->st.plot ? " and no plots" : "");
	if (tex_pca_run(pb, &a->st.o, &a->st.po, &m))
		return 1;
	name = output_name(a->st.out, 0, 1);
	err = mo_bvh_write(m, name);
	if (!err)
		fprintf(stderr, "mocap texture: wrote %s (PCA, %s)\n", name,
			a->st.po.window ? "sliding window" : "whole take");
	free(name);
	mo_motion_destroy(m);
	return err ? 1 : 0;
}

int cmd_texture(int argc, char **argv)
{
	struct args a = { 0 };
	struct mo_motion *sketch = NULL, *data[MAX_TAKES] = { 0 };
	int *match = NULL, *synth = NULL, *tex = NULL, n_match = 0, n_synth = 0, n_tex = 0;
	int *maps[MAX_TAKES] = { 0 };
	enum tex_role *role = NULL;
	bool *needed = NULL;
	uint8_t *map_text = NULL;
	struct tex_result *res = NULL;
	int rc = 1;

	if (cli_wants_help(argc, argv)) {
		fputs(usage_text, stdout);
		return 0;
	}
	tex_settings_default(&a.st);
	rc = parse_args(argc, argv, &a);
	if (rc)
		goto done;
	rc = 1;
	if (mo_bvh_read(a.st.sketch, NULL, &sketch))
		goto done;
	for (int t = 0; t < a.st.n_data; t++)
		if (mo_bvh_read(a.st.data[t], NULL, &data[t]))
			goto done;
	if (a.st.map) {
		size_t len;

		if (file_read_all(a.st.map, &map_text, &len))
			goto done;
		/* The map is parsed as a C string: a NUL would hide the rest of the file. */
		const uint8_t *nul = memchr(map_text, 0, len);
		if (nul) {
			int line = 1;

			for (const uint8_t *q = map_text; q < nul; q++)
				line += *q == '\n';
			fprintf(stderr, "mocap texture: %s:%d: a NUL byte (not a text file?)\n", a.st.map,
				line);
			goto done;
		}
	}
	if ((rc = select_channels(sketch, a.st.sketch, "match", a.st.match, &match, &n_match)) ||
	    (a.st.synth && (rc = select_channels(sketch, a.st.sketch, "synthesize", a.st.synth, &synth, &n_synth))) ||
	    (a.st.tex && (rc = select_channels(sketch, a.st.sketch, "texture", a.st.tex, &tex, &n_tex))))
		goto done;
	rc = 1;
	role = xcalloc((size_t)sketch->n_channels, sizeof(*role));
	needed = xcalloc((size_t)sketch->n_channels, sizeof(*needed));
	for (int i = 0; i < n_synth; i++)
		role[synth[i]] = TEX_SYNTHESIZED;
	for (int i = 0; i < n_tex; i++) {
		if (role[tex[i]] == TEX_SYNTHESIZED) {
			char name[160];

			label(sketch, tex[i], name, sizeof(name));
			rc = cli_usage_error("texture", "%s is selected by both --synthesize and --texture",
					     name);
			goto done;
		}
		role[tex[i]] = TEX_TEXTURED;
	}
	for (int c = 0; c < sketch->n_channels; c++)
		needed[c] = role[c] != TEX_UNTOUCHED;
	for (int i = 0; i < n_match; i++)
		needed[match[i]] = true;
	for (int t = 0; t < a.st.n_data; t++) {
		char err[256];

		maps[t] = xmalloc((size_t)sketch->n_channels * sizeof(int));
		if (tex_map_channels(sketch, data[t], (const char *)map_text, needed, maps[t], err,
				     sizeof(err))) {
			fprintf(stderr, "mocap texture: %s: %s%s%s\n", a.st.data[t], err,
				a.st.map ? " in " : "", a.st.map ? a.st.map : "");
			goto done;
		}
	}
	fprintf(stderr, "mocap texture: sketch %s (%zu frames), %d take(s); matching %d, "
		"synthesizing %d, texturing %d channels\n", a.st.sketch, sketch->n_frames, a.st.n_data,
		n_match, n_synth, n_tex);
	struct tex_problem pb = {
		.sketch = sketch, .n_data = a.st.n_data,
		.data = (const struct mo_motion *const *)data, .map = (const int *const *)maps,
		.match = match, .n_match = n_match, .role = role,
	};
	if (a.st.pca) {
		rc = run_pca(&pb, &a);
		goto done;
	}
	a.st.o.keep_analysis = a.st.plot != NULL;
	if (tex_run(&pb, &a.st.o, &res))
		goto done;
	if (a.st.plot) {
		if (mkdir(a.st.plot, 0777) && errno != EEXIST) {
			fprintf(stderr, "mocap texture: --plot %s: %s\n", a.st.plot, strerror(errno));
			goto done;
		}
		if (tex_plot(res, &pb, a.st.plot))
			goto done;
		fprintf(stderr, "mocap texture: figures in %s/\n", a.st.plot);
	}
	for (int i = 0; i < tex_result_count(res); i++) {
		struct tex_path_info info;
		char *name = output_name(a.st.out, i, tex_result_count(res));
		int err = mo_bvh_write(tex_result_motion(res, i), name);

		tex_result_info(res, i, &info);
		if (!err)
			fprintf(stderr, "mocap texture: wrote %s (%d fragments, %d consecutive joins, "
				"%.0f%% of frames in consecutive runs)\n", name, info.n_frags,
				info.consecutive_joins, 100.0 * info.consecutive_frac);
		if (!err && info.planted_feet)
			fprintf(stderr, "mocap texture: planted %d feet over %zu contact frames: drift "
				"%.3g -> %.3g (sketch %.3g, file units)\n", info.planted_feet,
				info.plant.contact_frames, info.plant.drift_before,
				info.plant.drift_after, info.plant.drift_sketch);
		free(name);
		if (err)
			goto done;
	}
	if (tex_result_count(res) < a.st.o.paths)
		fprintf(stderr, "mocap texture: only %d different paths exist (asked for %d)\n",
			tex_result_count(res), a.st.o.paths);
	rc = 0;
done:
	tex_result_destroy(res);
	mo_motion_destroy(sketch);
	for (int t = 0; t < MAX_TAKES; t++) {
		mo_motion_destroy(data[t]);
		free(maps[t]);
	}
	free(match), free(synth), free(tex), free(role), free(needed), free(map_text);
	for (int i = 0; i < a.n_config; i++)
		tex_config_destroy(a.config[i]);
	return rc;
}
