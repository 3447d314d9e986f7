/* SPDX-License-Identifier: MIT */
/* mocap sketch: turn a small text file of sparse keyframes into a BVH sketch, the way an
 * animation package interpolates keys (Catmull-Rom splines through the keys). */
#include "cli/cli.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/file.h"
#include "common/xalloc.h"
#include "motion/motion.h"

static const char usage_text[] =
	"usage: mocap sketch KEYS -o SKETCH.bvh [--skeleton S.bvh] [--fps N] [--duration SEC]\n"
	"\n"
	"Builds a keyframed sketch from sparse keys. KEYS is a text file, '#' starts a comment:\n"
	"  skeleton FILE.bvh     the skeleton (its first frame gives every channel that has no\n"
	"                        keys); a relative path is relative to KEYS\n"
	"  fps N                 frame rate of the sketch (default 30)\n"
	"  duration SEC          length (default: the last key's time)\n"
	"  JOINT.CHANNEL T:V T:V ...   keys of one channel: time in seconds, value (degrees for\n"
	"                        rotations, file units for positions), times increasing\n"
	"Between keys each channel follows a Catmull-Rom spline (a cubic Hermite curve whose\n"
	"tangent at a key is the slope between its neighbour keys, one-sided at the first and\n"
	"last key); before the first and after the last key it holds the key's value.\n"
	"--skeleton, --fps and --duration override the file. The output is written to a\n"
	"temporary file and renamed: a failure never leaves a half-written SKETCH.bvh.\n";

/* Catmull-Rom value at time x of the keys (t, v) (n >= 1, t increasing). */
static double spline_at(const double *t, const double *v, int n, double x)
{
	int i = 0;

	if (n == 1 || x <= t[0])
		return v[0];
	if (x >= t[n - 1])
		return v[n - 1];
	while (i + 2 < n && x >= t[i + 1])
		i++;
	double h = t[i + 1] - t[i], s = (x - t[i]) / h;
	/* Tangents in value per second: the slope across the neighbours (non-uniform
	 * Catmull-Rom), one-sided where a neighbour is missing. */
	double m0 = i > 0 ? (v[i + 1] - v[i - 1]) / (t[i + 1] - t[i - 1]) : (v[1] - v[0]) / (t[1] - t[0]);
	double m1 = i + 2 < n ? (v[i + 2] - v[i]) / (t[i + 2] - t[i])
			      : (v[n - 1] - v[n - 2]) / (t[n - 1] - t[n - 2]);
	double s2 = s * s, s3 = s2 * s;

	return (2 * s3 - 3 * s2 + 1) * v[i] + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * v[i + 1] +
	       (s3 - s2) * h * m1;
}

/* Reads and parses the keys file; channel names stay text until the skeleton is read.
 * Returns 0 or 1 (reported as "KEYS:LINE: reason"). */
static int read_keys(const char *path, struct mo_keys **k)
{
	uint8_t *data;
	size_t len;
	struct mo_error err;
	int rc;

	*k = NULL;
	if (file_read_all(path, &data, &len))
		return 1;
	rc = mo_keys_parse(data, len, path, k, &err);
	free(data);
	if (rc) {
		fprintf(stderr, "mocap sketch: %s:%d: %s\n", path, err.line, err.msg);
		return 1;
	}
	return 0;
}

/* Channel index of "JOINT.Xrotation" in m, or -1. */
static int find_channel(const struct mo_motion *m, const char *name)
{
	const char *dot = strrchr(name, '.');
	char joint[256];
	int j, c;

	if (!dot || (size_t)(dot - name) >= sizeof(joint))
		return -1;
	snprintf(joint, sizeof(joint), "%.*s", (int)(dot - name), name);
	j = mo_find_joint(m, joint);
	c = mo_channel_parse(dot + 1, strlen(dot + 1));
	if (j < 0 || c < 0)
		return -1;
	for (int i = 0; i < m->joints[j].n_channels; i++)
		if (m->joints[j].channels[i] == c)
			return m->joints[j].first_channel + i;
	return -1;
}

int cmd_sketch(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "output", required_argument, NULL, 'o' },
		{ "skeleton", required_argument, NULL, 's' },
		{ "fps", required_argument, NULL, 'f' },
		{ "duration", required_argument, NULL, 'd' },
		{ "help", no_argument, NULL, 'h' },
		{ 0 },
	};
	struct mo_keys *k = NULL;
	const char *out = NULL, *skel_opt = NULL, *in, *skeleton;
	double fps_opt = 0, dur_opt = 0, last = 0, fps, duration;
	struct mo_motion *skel = NULL, *m = NULL;
	int *channel = NULL;
	int c, rc = 1;

	if (cli_wants_help(argc, argv)) {
		fputs(usage_text, stdout);
		return 0;
	}
	optind = 1;
	while ((c = getopt_long(argc, argv, "o:", opts, NULL)) != -1) {
		switch (c) {
		case 'o': out = optarg; break;
		case 's': skel_opt = optarg; break;
		case 'f':
			if (cli_parse_double("--fps", optarg, &fps_opt) || fps_opt <= 0 || fps_opt > 1e4)
				return cli_usage_error("sketch", "--fps wants a rate in (0, 10000]");
			break;
		case 'd':
			if (cli_parse_double("--duration", optarg, &dur_opt) || dur_opt <= 0)
				return cli_usage_error("sketch", "--duration wants seconds > 0");
			break;
		default: return cli_usage_error("sketch", "see --help");
		}
	}
	if (optind + 1 != argc || !out)
		return cli_usage_error("sketch", "need one KEYS file and -o SKETCH.bvh (see --help)");
	in = argv[optind];
	if (read_keys(in, &k))
		goto done;
	skeleton = skel_opt ? skel_opt : k->skeleton;
	fps = fps_opt ? fps_opt : k->fps ? k->fps : 30;
	duration = dur_opt ? dur_opt : k->duration;
	if (!skeleton || !*skeleton) {
		fprintf(stderr, "mocap sketch: %s: no skeleton (a 'skeleton FILE.bvh' line or --skeleton)\n", in);
		goto done;
	}
	if (!k->n_curves) {
		fprintf(stderr, "mocap sketch: %s: no keys\n", in);
		goto done;
	}
	if (mo_bvh_read(skeleton, NULL, &skel))
		goto done;
	channel = xcalloc((size_t)k->n_curves, sizeof(*channel));
	for (int i = 0; i < k->n_curves; i++) {
		const struct mo_key_curve *ci = &k->curve[i];

		channel[i] = find_channel(skel, ci->channel);
		if (channel[i] < 0) {
			fprintf(stderr, "mocap sketch: %s:%d: the skeleton %s has no channel %s\n", in,
				ci->line, skeleton, ci->channel);
			goto done;
		}
		for (int j = 0; j < i; j++)
			if (channel[j] == channel[i]) {
				fprintf(stderr, "mocap sketch: %s:%d: %s already has keys (line %d)\n", in,
					ci->line, ci->channel, k->curve[j].line);
				goto done;
			}
		last = fmax(last, ci->t[ci->n - 1]);
	}
	if (!duration)
		duration = last;
	size_t n = (size_t)floor(duration * fps + 1e-9) + 1;
	if (n > 10u * 1000 * 1000) {
		fprintf(stderr, "mocap sketch: %s: %g s at %g fps is too long\n", in, duration, fps);
		goto done;
	}

	m = mo_motion_clone(skel);
	mo_motion_set_frames(m, n);
	m->frame_time = 1.0 / fps;
	for (size_t f = 0; f < n; f++) {
		double *v = mo_frame(m, f);

		for (int ch = 0; ch < m->n_channels; ch++)
			v[ch] = skel->n_frames ? mo_frame(skel, 0)[ch] : 0;
		for (int i = 0; i < k->n_curves; i++)
			v[channel[i]] = spline_at(k->curve[i].t, k->curve[i].v, k->curve[i].n,
						  (double)f / fps);
	}
	if (mo_bvh_write(m, out))
		goto done;
	fprintf(stderr, "mocap sketch: wrote %s (%zu frames at %g fps, %d keyed channels)\n", out, n,
		fps, k->n_curves);
	rc = 0;
done:
	free(channel);
	mo_keys_destroy(k);
	mo_motion_destroy(skel);
	mo_motion_destroy(m);
	return rc;
}
