/* SPDX-License-Identifier: MIT */
/* mocap synth: endless variations of a recorded walk that keep given footsteps
 * (kernel-density synthesis, Pullen 2002 chapter 3). */
#include "cli/cli.h"

#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/file.h"
#include "common/xalloc.h"
#include "motion/motion.h"
#include "texture/synth.h"

#define MAX_STEPS 100000
#define MAX_FRAMES 1000000

static const char usage_text[] =
	"usage: mocap synth --data WALK.bvh [--steps STEPS.json | --seconds S]\n"
	"                   [--count N] [--seed K] -o OUT.bvh [options]\n"
	"       mocap synth --data WALK.bvh --phases\n"
	"\n"
	"Synthesizes new motion in the style of a recorded walk, sampling kernel densities\n"
	"of every channel band by band and phase by phase (centre of the body outward),\n"
	"then holding each foot on its footstep while pulling the rest towards the data's\n"
	"densities. Without --steps the data's own stride is continued for --seconds\n"
	"(default: the data's length).\n"
	"\n"
	"  --data WALK.bvh      the recorded walk (a CMU reference T-pose frame is skipped)\n"
	"  --steps STEPS.json   footsteps: {\"steps\": [{\"foot\": \"left\", \"pos\": [x, y, z],\n"
	"                       \"start\": SECONDS, \"duration\": SECONDS}, ...]}; pos is the\n"
	"                       ankle (foot) joint in file units; the motion lasts until\n"
	"                       the last step ends unless --seconds says otherwise\n"
	"  --seconds S          length of the result\n"
	"  --count N            N different variations OUT-1.bvh .. OUT-N.bvh (default 1:\n"
	"                       OUT.bvh); variation i uses seed K + i - 1\n"
	"  --seed K             random seed, default 1; the same seed gives the same file\n"
	"  -o, --output OUT.bvh\n"
	"  --phases             print the data's phases (frame ranges) and footsteps, and\n"
	"                       with no -o stop there\n"
	"options of the method:\n"
	"  --contact-height H   a foot joint touches below H skeleton sizes above the\n"
	"                       floor, default 0.025\n"
	"  --contact-speed V    and moves slower than V skeleton sizes/s, default 0.35\n"
	"  --bands N            frequency bands, default 4\n"
	"  --order N            previous values conditioned on, default 4\n"
	"  --sigma F            kernel width as a fraction of the std. deviation, 0.1\n"
	"  --rounds N           hard/soft optimization rounds, default 3 (0: only feet)\n"
	"  --sampling-only      skip the optimization (footsteps not enforced)\n"
	"  --no-index           evaluate every kernel instead of the k-d tree's nearby ones\n"
	"Each output is written to a temporary file and renamed into place.\n";

struct args {
	const char *data, *steps, *out;
	double seconds;
	long count, seed;
	bool phases;
	struct syn_options o;
};

enum { OPT_DATA = 256, OPT_STEPS, OPT_SECONDS, OPT_COUNT, OPT_SEED, OPT_PHASES, OPT_CH,
       OPT_CS, OPT_BANDS, OPT_ORDER, OPT_SIGMA, OPT_ROUNDS, OPT_SAMPLING, OPT_NOINDEX };

static int parse_args(int argc, char **argv, struct args *a)
{
	static const struct option opts[] = {
		{ "data", required_argument, NULL, OPT_DATA },
		{ "steps", required_argument, NULL, OPT_STEPS },
		{ "seconds", required_argument, NULL, OPT_SECONDS },
		{ "count", required_argument, NULL, OPT_COUNT },
		{ "seed", required_argument, NULL, OPT_SEED },
		{ "output", required_argument, NULL, 'o' },
		{ "phases", no_argument, NULL, OPT_PHASES },
		{ "contact-height", required_argument, NULL, OPT_CH },
		{ "contact-speed", required_argument, NULL, OPT_CS },
		{ "bands", required_argument, NULL, OPT_BANDS },
		{ "order", required_argument, NULL, OPT_ORDER },
		{ "sigma", required_argument, NULL, OPT_SIGMA },
		{ "rounds", required_argument, NULL, OPT_ROUNDS },
		{ "sampling-only", no_argument, NULL, OPT_SAMPLING },
		{ "no-index", no_argument, NULL, OPT_NOINDEX },
		{ NULL, 0, NULL, 0 },
	};
	long l;
	int c;
	optind = 1;
	opterr = 0;
	while ((c = getopt_long(argc, argv, ":o:", opts, NULL)) != -1) {
		switch (c) {
		case OPT_DATA: a->data = optarg; break;
		case OPT_STEPS: a->steps = optarg; break;
		case 'o': a->out = optarg; break;
		case OPT_PHASES: a->phases = true; break;
		case OPT_SAMPLING: a->o.optimize = false; break;
		case OPT_NOINDEX: a->o.use_index = false; break;
		case OPT_SECONDS:
			if (cli_parse_double("--seconds", optarg, &a->seconds) || !(a->seconds > 0))
				return cli_usage_error("synth", "--seconds needs a positive number");
			break;
		case OPT_COUNT:
			if (cli_parse_long("--count", optarg, 1, 10000, &a->count))
				return 2;
			break;
		case OPT_SEED:
			if (cli_parse_long("--seed", optarg, 0, 0x7fffffffL, &a->seed))
				return 2;
			break;
		case OPT_CH:
			if (cli_parse_double("--contact-height", optarg, &a->o.contact_height) ||
			    !(a->o.contact_height > 0))
				return cli_usage_error("synth", "--contact-height needs a positive number");
			break;
		case OPT_CS:
			if (cli_parse_double("--contact-speed", optarg, &a->o.contact_speed) ||
			    !(a->o.contact_speed > 0))
				return cli_usage_error("synth", "--contact-speed needs a positive number");
			break;
		case OPT_SIGMA:
			if (cli_parse_double("--sigma", optarg, &a->o.sigma_frac) || !(a->o.sigma_frac > 0))
				return cli_usage_error("synth", "--sigma needs a positive number");
			break;
		case OPT_BANDS:
			if (cli_parse_long("--bands", optarg, 1, 8, &l))
				return 2;
			a->o.n_bands = (int)l;
			break;
		case OPT_ORDER:
			if (cli_parse_long("--order", optarg, 1, 8, &l))
				return 2;
			a->o.order = (int)l;
			break;
		case OPT_ROUNDS:
			if (cli_parse_long("--rounds", optarg, 0, 50, &l))
				return 2;
			a->o.rounds = (int)l;
			break;
		case ':':
			return cli_usage_error("synth", "%s needs a value", argv[optind - 1]);
		default:
			return cli_usage_error("synth", "unknown option %s (see --help)", argv[optind - 1]);
		}
	}
	if (optind < argc)
		return cli_usage_error("synth", "unexpected argument %s", argv[optind]);
	if (!a->data)
		return cli_usage_error("synth", "--data WALK.bvh is required");
	if (!a->out && !a->phases)
		return cli_usage_error("synth", "-o OUT.bvh is required");
	return 0;
}

/* OUT.bvh for one result; OUT-i.bvh (i from 1) for several. */
static char *output_name(const char *out, long i, long count)
{
	if (count == 1)
		return xstrdup(out);
	size_t len = strlen(out);
	if (len > 4 && !strcmp(out + len - 4, ".bvh"))
		len -= 4;
	char *s = xmalloc(len + 32);
	snprintf(s, len + 32, "%.*s-%ld.bvh", (int)len, out, i);
	return s;
}

static void print_phases(const struct syn_model *m)
{
	size_t n;
	const uint8_t *ph = syn_model_phases(m, &n);
	double ft = syn_model_data(m)->frame_time;
	printf("phases (frames of the analysed data, %.4g s each):\n", ft);
	for (size_t f = 0; f < n;) {
		size_t e = f;
		while (e < n && ph[e] == ph[f])
			e++;
		printf("  %5zu-%-5zu %6.2f-%6.2f s  %s\n", f, e - 1, (double)f * ft, (double)e * ft,
		       syn_phase_name(ph[f]));
		f = e;
	}
	int ns = syn_model_steps(m, NULL, 0);
	struct syn_step *st = xmalloc(sizeof(*st) * (size_t)(ns ? ns : 1));
	syn_model_steps(m, st, ns);
	printf("footsteps (ankle position during the flat contact):\n");
	for (int i = 0; i < ns; i++)
		printf("  %-5s frames %5zu-%-5zu at (%.3f, %.3f, %.3f)\n", st[i].foot ? "right" : "left",
		       st[i].start, st[i].end - 1, st[i].pos[0], st[i].pos[1], st[i].pos[2]);
	free(st);
}

int cmd_synth(int argc, char **argv)
{
	struct args a = { .count = 1, .seed = 1 };
	struct mo_motion *data = NULL;
	struct syn_model *m = NULL;
	struct syn_step *st = NULL;
	uint8_t *text = NULL;
	int rc;

	if (cli_wants_help(argc, argv)) {
		fputs(usage_text, stdout);
		return 0;
	}
	syn_options_default(&a.o);
	rc = parse_args(argc, argv, &a);
	if (rc)
		return rc;
	rc = 1;
	if (mo_bvh_read(a.data, NULL, &data))
		goto done;
	if (syn_model_create(data, &a.o, &m)) {
		fprintf(stderr, "mocap synth: %s: cannot analyse this take as a walk\n", a.data);
		goto done;
	}
	if (a.phases)
		print_phases(m);
	if (!a.out) {
		rc = 0;
		goto done;
	}
	double ft = data->frame_time;
	/* Checked before the conversion: a double past size_t's range is undefined there. */
	if (a.seconds / ft > MAX_FRAMES) {
		fprintf(stderr, "mocap synth: --seconds %g is %.3g frames, at most %d\n", a.seconds,
			a.seconds / ft, MAX_FRAMES);
		goto done;
	}
	size_t n = a.seconds > 0 ? (size_t)(a.seconds / ft + 0.5) : syn_model_data(m)->n_frames;
	int ns;
	st = xmalloc(sizeof(*st) * MAX_STEPS);
	if (a.steps) {
		size_t len;
		char err[200];
		if (file_read_all(a.steps, &text, &len))
			goto done;
		ns = syn_parse_steps((const char *)text, len, ft, st, MAX_STEPS, err, sizeof(err));
		if (ns < 0) {
			fprintf(stderr, "mocap synth: %s:%s\n", a.steps, strncmp(err, "line ", 5) ? err : err + 5);
			goto done;
		}
		if (ns > MAX_STEPS) {
			fprintf(stderr, "mocap synth: %s: %d steps, at most %d\n", a.steps, ns, MAX_STEPS);
			goto done;
		}
		if (!(a.seconds > 0) && ns > 0)
			n = st[ns - 1].end;
	} else {
		ns = syn_continue_steps(m, n, st, MAX_STEPS);
		if (ns < 0) {
			fprintf(stderr, "mocap synth: %s: no stride to continue; give --steps\n", a.data);
			goto done;
		}
		if (ns > MAX_STEPS)
			ns = MAX_STEPS;
	}
	if (n < 2) {
		fprintf(stderr, "mocap synth: the result would have %zu frames\n", n);
		goto done;
	}
	/* The synthesis holds every frame of every channel several times over: a longer
	 * result would end in an out-of-memory abort instead of an error. */
	if (n > MAX_FRAMES) {
		fprintf(stderr, "mocap synth: the result would have %zu frames (%.0f s), at most %d\n",
			n, (double)n * ft, MAX_FRAMES);
		goto done;
	}
	for (long i = 0; i < a.count; i++) {
		struct mo_motion *out = NULL;
		struct syn_report rep;
		char *name = output_name(a.out, i + 1, a.count);
		int err = syn_synthesize(m, st, ns, n, (uint64_t)(a.seed + i), &out, &rep);
		if (!err)
			err = mo_bvh_write(out, name);
		if (!err)
			fprintf(stderr, "mocap synth: %s: %zu frames (%.2f s), %d footsteps, feet within "
				"%.3g of them (%zu of %zu frames off), %.2f s\n", name, n, (double)n * ft,
				ns, rep.max_foot_error, rep.unmet_frames, rep.constrained_frames,
				rep.seconds);
		mo_motion_destroy(out);
		free(name);
		if (err)
			goto done;
	}
	rc = 0;
done:
	free(text);
	free(st);
	syn_model_destroy(m);
	mo_motion_destroy(data);
	return rc;
}
