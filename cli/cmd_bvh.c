/* SPDX-License-Identifier: MIT */
/* mocap bvh: inspect, rewrite (order, frame rate) and run forward kinematics on BVH. */
#include "cli/cli.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/atomic_file.h"
#include "common/json.h"
#include "common/xalloc.h"
#include "motion/motion.h"

static const char usage_text[] =
	"usage: mocap bvh info FILE.bvh\n"
	"       mocap bvh convert IN.bvh OUT.bvh [--order ZXY] [--fps N]\n"
	"       mocap bvh fk IN.bvh [--json OUT.json] [--frames A:B] [--every K]\n"
	"\n"
	"info     joints, channels, rotation orders, frames, fps and duration\n"
	"convert  rewrite in the safe form Blender and three.js read identically,\n"
	"         optionally in another rotation order (--order XYZ..ZYX) or frame rate\n"
	"         (--fps N: positions linear, rotations slerped)\n"
	"fk       world position of every joint and End Site per frame, as JSON\n"
	"         (stdout unless --json); --frames A:B keeps frames A..B-1, --every K\n"
	"         every K-th of them\n"
	"\n"
	"reading options (all subcommands):\n"
	"  --pos-mode replace|add  position channels replace the OFFSET (default, as\n"
	"                          Blender reads) or are added to it (as three.js reads)\n"
	"  --allow-truncated       keep the complete frames of a short MOTION section\n"
	"Outputs are written to a temporary file and renamed: a failure never leaves a\n"
	"half-written or truncated OUT.\n";

struct bvh_args {
	const char *sub;
	const char *in, *out;
	struct mo_bvh_options read;
	int order;                 /* -1 keep */
	double fps;                /* 0 keep */
	size_t first, last;        /* fk frame range [first, last) */
	bool have_range;
	long every;
};

static int parse_range(const char *s, size_t *a, size_t *b)
{
	char *end;
	unsigned long long x, y;

	errno = 0;
	x = strtoull(s, &end, 10);
	if (end == s || *end != ':' || errno)
		return -EINVAL;
	s = end + 1;
	if (!*s) {
		y = (unsigned long long)-1;
	} else {
		y = strtoull(s, &end, 10);
		if (*end || errno || y < x)
			return -EINVAL;
	}
	*a = (size_t)x;
	*b = (size_t)y;
	return 0;
}

static int parse_args(int argc, char **argv, struct bvh_args *a)
{
	enum { OPT_ORDER = 256, OPT_FPS, OPT_JSON, OPT_FRAMES, OPT_EVERY, OPT_POS, OPT_TRUNC };
	static const struct option opts[] = {
		{ "order", required_argument, NULL, OPT_ORDER },
		{ "fps", required_argument, NULL, OPT_FPS },
		{ "json", required_argument, NULL, OPT_JSON },
		{ "frames", required_argument, NULL, OPT_FRAMES },
		{ "every", required_argument, NULL, OPT_EVERY },
		{ "pos-mode", required_argument, NULL, OPT_POS },
		{ "allow-truncated", no_argument, NULL, OPT_TRUNC },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	memset(a, 0, sizeof(*a));
	a->order = -1;
	a->every = 1;
	a->sub = argv[1];
	optind = 2;
	opterr = 0;
	while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
		switch (c) {
		case OPT_ORDER:
			a->order = mo_rot_order_parse(optarg);
			if (a->order < 0)
				return cli_usage_error("bvh", "--order: expected XYZ, XZY, YXZ, YZX, ZXY or ZYX, got '%s'", optarg);
			break;
		case OPT_FPS:
			if (cli_parse_double("--fps", optarg, &a->fps) < 0)
				return 2;
			if (!(a->fps > 0 && a->fps <= 10000))
				return cli_usage_error("bvh", "--fps: expected 0 < fps <= 10000, got '%s'", optarg);
			break;
		case OPT_JSON:
			a->out = optarg;
			break;
		case OPT_FRAMES:
			if (parse_range(optarg, &a->first, &a->last) < 0)
				return cli_usage_error("bvh", "--frames: expected A:B (B may be empty), got '%s'", optarg);
			a->have_range = true;
			break;
		case OPT_EVERY:
			if (cli_parse_long("--every", optarg, 1, 1000000, &a->every) < 0)
				return 2;
			break;
		case OPT_POS:
			if (!strcmp(optarg, "replace"))
				a->read.pos_mode = MO_POS_REPLACE;
			else if (!strcmp(optarg, "add"))
				a->read.pos_mode = MO_POS_ADD;
			else
				return cli_usage_error("bvh", "--pos-mode: expected replace or add, got '%s'", optarg);
			break;
		case OPT_TRUNC:
			a->read.allow_truncated = true;
			break;
		case 'h':
			fputs(usage_text, stdout);
			exit(0);
		default:
			return cli_usage_error("bvh", "unknown option '%s' (mocap bvh --help)", argv[optind - 1]);
		}
	}
	if (optind < argc)
		a->in = argv[optind++];
	if (!strcmp(a->sub, "convert") && optind < argc)
		a->out = argv[optind++];
	if (optind < argc)
		return cli_usage_error("bvh", "unexpected argument '%s'", argv[optind]);
	if (!a->in)
		return cli_usage_error("bvh", "%s needs an input file (mocap bvh --help)", a->sub);
	if (!strcmp(a->sub, "convert") && !a->out)
		return cli_usage_error("bvh", "convert needs an output file");
	return 0;
}

static void print_info(const struct mo_motion *m, const char *path)
{
	int n_roots = 0, n_end = 0, n_joints = 0;
	int order_count[6] = { 0 };
	int odd = 0;
	double fps = 1.0 / m->frame_time;

	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];
		int axes[3];
		int n = 0;

		n_roots += j->parent < 0;
		n_end += j->end_site;
		n_joints += !j->end_site;
		for (int c = 0; c < j->n_channels; c++)
			if (j->channels[c] >= MO_XROT && n < 3)
				axes[n++] = j->channels[c] - MO_XROT;
		if (n == 3) {
			int o = mo_rot_order_from_axes(axes[0], axes[1], axes[2]);

			if (o >= 0)
				order_count[o]++;
		} else if (n > 0) {
			odd++;
		}
	}
	printf("file:      %s\n", path);
	printf("joints:    %d (%d root%s: %s", n_joints, n_roots, n_roots == 1 ? "" : "s",
	       m->joints[0].name);
	for (int i = 1; i < m->n_joints; i++)
		if (m->joints[i].parent < 0)
			printf(", %s", m->joints[i].name);
	printf("), %d End Site%s\n", n_end, n_end == 1 ? "" : "s");
	printf("channels:  %d per frame\n", m->n_channels);
	printf("rotation:  ");
	for (int o = 0, first = 1; o < 6; o++) {
		if (!order_count[o])
			continue;
		printf("%s%s x%d", first ? "" : ", ", mo_rot_order_name(o), order_count[o]);
		first = 0;
	}
	if (odd)
		printf(", %d joint%s with 1-2 rotation channels", odd, odd == 1 ? "" : "s");
	printf("\n");
	printf("frames:    %zu\n", m->n_frames);
	printf("fps:       %.6g (frame time %.9g s)\n", fps, m->frame_time);
	printf("duration:  %.3f s\n", (double)m->n_frames * m->frame_time);
	printf("size:      %.6g (rest-pose bounding box diagonal, file units)\n", mo_skeleton_size(m));
}

static int convert(const struct mo_motion *m, const struct bvh_args *a)
{
	struct mo_motion *cur = mo_motion_clone(m);
	int err;

	if (a->order >= 0) {
		struct mo_motion *next = mo_motion_reorder(cur, (enum mo_rot_order)a->order);

		mo_motion_destroy(cur);
		cur = next;
	}
	if (a->fps > 0) {
		struct mo_motion *next = mo_motion_resample(cur, 1.0 / a->fps);

		mo_motion_destroy(cur);
		cur = next;
	}
	err = mo_bvh_write(cur, a->out);
	mo_motion_destroy(cur);
	return err ? 1 : 0;
}

static int fk_json(const struct mo_motion *m, const struct bvh_args *a)
{
	struct atomic_file af;
	struct mo_xform *world = xcalloc((size_t)m->n_joints, sizeof(*world));
	size_t first = a->have_range ? a->first : 0;
	size_t last = a->have_range ? a->last : m->n_frames;
	size_t written = 0;
	FILE *fp;
	int err;

	if (last > m->n_frames)
		last = m->n_frames;
	if (first > last)
		first = last;
	err = atomic_file_open(&af, a->out ? a->out : "-");
	if (err) {
		free(world);
		return 1;
	}
	fp = af.fp;
	fputs("{\"file\": ", fp);
	json_write_string(fp, a->in);
	fprintf(fp, ", \"frame_time\": %.10g, \"n_frames\": %zu, \"first_frame\": %zu, \"every\": %ld,"
		    " \"pos_mode\": \"%s\",\n \"joints\": [",
		m->frame_time, m->n_frames, first, a->every,
		a->read.pos_mode == MO_POS_ADD ? "add" : "replace");
	for (int i = 0; i < m->n_joints; i++) {
		fprintf(fp, "%s\n  {\"name\": ", i ? "," : "");
		json_write_string(fp, m->joints[i].name);
		fprintf(fp, ", \"parent\": %d, \"end_site\": %s}", m->joints[i].parent,
			m->joints[i].end_site ? "true" : "false");
	}
	fputs("],\n \"frame_indices\": [", fp);
	for (size_t f = first; f < last; f += (size_t)a->every)
		fprintf(fp, "%s%zu", f == first ? "" : ", ", f);
	fputs("],\n \"frames\": [", fp);
	for (size_t f = first; f < last; f += (size_t)a->every) {
		mo_fk(m, mo_frame(m, f), world);
		fprintf(fp, "%s\n  [", written++ ? "," : "");
		for (int i = 0; i < m->n_joints; i++)
			fprintf(fp, "%s[%.10g, %.10g, %.10g]", i ? ", " : "", world[i].t[0],
				world[i].t[1], world[i].t[2]);
		fputc(']', fp);
	}
	fputs("]}\n", fp);
	free(world);
	return atomic_file_commit(&af) ? 1 : 0;
}

int cmd_bvh(int argc, char **argv)
{
	struct bvh_args a;
	struct mo_motion *m = NULL;
	int rc;

	if (argc < 2 || !strcmp(argv[1], "-h") || !strcmp(argv[1], "--help")) {
		fputs(usage_text, argc < 2 ? stderr : stdout);
		return argc < 2 ? 2 : 0;
	}
	if (strcmp(argv[1], "info") && strcmp(argv[1], "convert") && strcmp(argv[1], "fk"))
		return cli_usage_error("bvh", "unknown subcommand '%s' (expected info, convert or fk)", argv[1]);
	rc = parse_args(argc, argv, &a);
	if (rc)
		return rc;
	if (mo_bvh_read(a.in, &a.read, &m) < 0)
		return 1;
	if (!strcmp(a.sub, "info")) {
		print_info(m, a.in);
		rc = 0;
	} else if (!strcmp(a.sub, "convert")) {
		rc = convert(m, &a);
	} else {
		rc = fk_json(m, &a);
	}
	mo_motion_destroy(m);
	return rc;
}
