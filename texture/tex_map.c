/* SPDX-License-Identifier: MIT */
/* tex_map: pairing sketch channels with data channels when the rigs differ (--map). */
#include "texture/texture.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"

struct pair {
	char sketch[128], data[128];
	int line;
};

/* Channel of joint j with type t, or -1. */
static int joint_channel(const struct mo_motion *m, int j, int t)
{
	for (int i = 0; j >= 0 && i < m->joints[j].n_channels; i++)
		if (m->joints[j].channels[i] == t)
			return m->joints[j].first_channel + i;
	return -1;
}

/* "JOINT" or "JOINT.Xrotation" -> joint index and channel type (-1 for any). */
static int parse_name(const struct mo_motion *m, const char *s, int *joint, int *type)
{
	const char *dot = strrchr(s, '.');
	char name[128];
	size_t len = dot ? (size_t)(dot - s) : strlen(s);

	*type = -1;
	if (dot) {
		*type = mo_channel_parse(dot + 1, strlen(dot + 1));
		if (*type < 0)
			return -EINVAL;
	}
	if (len >= sizeof(name))
		return -EINVAL;
	memcpy(name, s, len);
	name[len] = 0;
	*joint = mo_find_joint(m, name);
	return *joint < 0 ? -ENOENT : 0;
}

static int parse_map(const char *text, struct pair **out, int *n_out, char *err, size_t el)
{
	struct pair *p = NULL;
	int n = 0, line = 0;
	const char *s = text;

	while (s && *s) {
		const char *eol = strchr(s, '\n');
		size_t len = eol ? (size_t)(eol - s) : strlen(s);
		char buf[512], a[128], b[128], extra[8];
		char *hash;
		int got;

		line++;
		if (len >= sizeof(buf)) {
			snprintf(err, el, "map line %d: too long", line);
			goto fail;
		}
		memcpy(buf, s, len);
		buf[len] = 0;
		hash = strchr(buf, '#');
		if (hash)
			*hash = 0;
		got = sscanf(buf, "%127s %127s %7s", a, b, extra);
		if (got == 2) {
			p = xreallocarray(p, (size_t)n + 1, sizeof(*p));
			snprintf(p[n].sketch, sizeof(p[n].sketch), "%s", a);
			snprintf(p[n].data, sizeof(p[n].data), "%s", b);
			p[n++].line = line;
		} else if (got > 0) {
			snprintf(err, el, "map line %d: expected 'SKETCH_JOINT[.CHANNEL] DATA_JOINT[.CHANNEL]'",
				 line);
			goto fail;
		}
		s = eol ? eol + 1 : NULL;
	}
	*out = p;
	*n_out = n;
	return 0;
fail:
	free(p);
	return -EINVAL;
}

static void label(const struct mo_motion *m, int ch, char *buf, size_t len)
{
	int j = mo_channel_joint(m, ch);

	snprintf(buf, len, "%s.%s", m->joints[j].name,
		 mo_channel_name(m->joints[j].channels[ch - m->joints[j].first_channel]));
}

int tex_map_channels(const struct mo_motion *sketch, const struct mo_motion *data,
		     const char *map_text, const bool *needed, int *map, char *err,
		     size_t err_len)
{
	struct pair *pairs = NULL;
	int n_pairs = 0, rc = 0;

	if (map_text && parse_map(map_text, &pairs, &n_pairs, err, err_len))
		return -EINVAL;
	/* Check every line names what exists, so a typo is not silently ignored. */
	for (int i = 0; i < n_pairs; i++) {
		int sj, st, dj, dt;

		if (parse_name(sketch, pairs[i].sketch, &sj, &st)) {
			snprintf(err, err_len, "map line %d: sketch has no joint or channel '%s'",
				 pairs[i].line, pairs[i].sketch);
			rc = -EINVAL;
			goto done;
		}
		if (parse_name(data, pairs[i].data, &dj, &dt)) {
			snprintf(err, err_len, "map line %d: data has no joint or channel '%s'",
				 pairs[i].line, pairs[i].data);
			rc = -EINVAL;
			goto done;
		}
		if ((st < 0) != (dt < 0)) {
			snprintf(err, err_len, "map line %d: pair a joint with a joint, a channel with a channel",
				 pairs[i].line);
			rc = -EINVAL;
			goto done;
		}
	}
	for (int ch = 0; ch < sketch->n_channels; ch++) {
		int j = mo_channel_joint(sketch, ch);
		int t = sketch->joints[j].channels[ch - sketch->joints[j].first_channel];
		int dch = -1, best = 0;   /* 2: channel pair, 1: joint pair */

		map[ch] = -1;
		if (!needed[ch])
			continue;
		for (int i = 0; i < n_pairs; i++) {
			int sj, st, dj, dt;

			parse_name(sketch, pairs[i].sketch, &sj, &st);
			parse_name(data, pairs[i].data, &dj, &dt);
			if (sj != j || (st >= 0 && st != t))
				continue;
			if (st >= 0 && best < 2) {
				dch = joint_channel(data, dj, dt);
				best = 2;
			} else if (st < 0 && best < 1) {
				dch = joint_channel(data, dj, t);
				best = 1;
			}
		}
		if (!best)
			dch = joint_channel(data, mo_find_joint(data, sketch->joints[j].name), t);
		if (dch < 0) {
			char name[160];

			label(sketch, ch, name, sizeof(name));
			snprintf(err, err_len, "sketch channel %s has no data channel (%s)", name,
				 best ? "the mapped data joint lacks it" :
				 "no data joint of that name; pair them with --map");
			rc = -EINVAL;
			goto done;
		}
		map[ch] = dch;
	}
done:
	free(pairs);
	return rc;
}
