/* SPDX-License-Identifier: MIT */
/* mo_motion: the skeleton + frames container, channel names and channel selection. */
#define _GNU_SOURCE /* FNM_CASEFOLD */
#include "motion/motion.h"

#include <ctype.h>
#include <errno.h>
#include <fnmatch.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "common/xalloc.h"

static const char *const channel_names[] = {
	"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation",
};

struct mo_motion *mo_motion_create(void)
{
	struct mo_motion *m = xcalloc(1, sizeof(*m));

	m->frame_time = 1.0 / 30.0;
	return m;
}

void mo_motion_destroy(struct mo_motion *m)
{
	if (!m)
		return;
	for (int i = 0; i < m->n_joints; i++)
		free(m->joints[i].name);
	free(m->joints);
	free(m->values);
	free(m);
}

struct mo_motion *mo_motion_clone(const struct mo_motion *m)
{
	struct mo_motion *c = xcalloc(1, sizeof(*c));
	size_t n_values = m->n_frames * (size_t)m->n_channels;

	*c = *m;
	c->joints = xcalloc((size_t)(m->n_joints ? m->n_joints : 1), sizeof(*c->joints));
	for (int i = 0; i < m->n_joints; i++) {
		c->joints[i] = m->joints[i];
		c->joints[i].name = xstrdup(m->joints[i].name);
	}
	c->values = xreallocarray(NULL, n_values ? n_values : 1, sizeof(double));
	if (n_values)
		memcpy(c->values, m->values, n_values * sizeof(double));
	return c;
}

int mo_motion_add_joint(struct mo_motion *m, const char *name, int parent,
			const double offset[3], const uint8_t *channels, int n_channels,
			bool end_site)
{
	struct mo_joint *j;

	if (m->n_joints % 16 == 0)
		m->joints = xreallocarray(m->joints, (size_t)m->n_joints + 16, sizeof(*m->joints));
	j = &m->joints[m->n_joints];
	memset(j, 0, sizeof(*j));
	j->name = xstrdup(name);
	j->parent = parent;
	memcpy(j->offset, offset, sizeof(j->offset));
	j->end_site = end_site;
	j->n_channels = n_channels;
	if (n_channels > 0)
		memcpy(j->channels, channels, (size_t)n_channels);
	j->first_channel = m->n_channels;
	m->n_channels += n_channels;
	return m->n_joints++;
}

void mo_motion_set_frames(struct mo_motion *m, size_t n_frames)
{
	size_t old = m->n_frames * (size_t)m->n_channels;
	size_t now = n_frames * (size_t)m->n_channels;

	m->values = xreallocarray(m->values, now ? now : 1, sizeof(double));
	if (now > old)
		memset(m->values + old, 0, (now - old) * sizeof(double));
	m->n_frames = n_frames;
}

int mo_find_joint(const struct mo_motion *m, const char *name)
{
	for (int i = 0; i < m->n_joints; i++)
		if (!strcmp(m->joints[i].name, name))
			return i;
	return -1;
}

const char *mo_channel_name(enum mo_channel c)
{
	return (unsigned)c < 6 ? channel_names[c] : "?";
}

int mo_channel_parse(const char *s, size_t len)
{
	for (int c = 0; c < 6; c++)
		if (strlen(channel_names[c]) == len && !strncasecmp(s, channel_names[c], len))
			return c;
	return -1;
}

int mo_channel_joint(const struct mo_motion *m, int channel)
{
	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];

		if (channel >= j->first_channel && channel < j->first_channel + j->n_channels)
			return i;
	}
	return -1;
}

/* One comma-separated pattern: marks the channels it matches in hit[]. */
static int select_one(const struct mo_motion *m, const char *pat, size_t len, bool *hit)
{
	char joint_pat[256];
	char chan_pat[64];
	const char *dot = memchr(pat, '.', len);
	size_t jlen = dot ? (size_t)(dot - pat) : len;

	if (jlen == 0 || jlen >= sizeof(joint_pat))
		return -EINVAL;
	memcpy(joint_pat, pat, jlen);
	joint_pat[jlen] = '\0';
	if (dot) {
		size_t clen = len - jlen - 1;

		if (clen == 0 || clen >= sizeof(chan_pat))
			return -EINVAL;
		memcpy(chan_pat, dot + 1, clen);
		chan_pat[clen] = '\0';
	} else {
		strcpy(chan_pat, "*");
	}
	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];

		if (fnmatch(joint_pat, j->name, 0) != 0)
			continue;
		for (int c = 0; c < j->n_channels; c++)
			if (fnmatch(chan_pat, channel_names[j->channels[c]], FNM_CASEFOLD) == 0)
				hit[j->first_channel + c] = true;
	}
	return 0;
}

int mo_select_channels(const struct mo_motion *m, const char *patterns, int *out, int max)
{
	bool *hit = xcalloc((size_t)m->n_channels + 1, sizeof(*hit));
	const char *p = patterns;
	int n = 0;

	for (;;) {
		const char *comma = strchr(p, ',');
		size_t len = comma ? (size_t)(comma - p) : strlen(p);

		while (len && isspace((unsigned char)*p)) {
			p++;
			len--;
		}
		while (len && isspace((unsigned char)p[len - 1]))
			len--;
		if (select_one(m, p, len, hit) < 0) {
			free(hit);
			return -EINVAL;
		}
		if (!comma)
			break;
		p = comma + 1;
	}
	for (int c = 0; c < m->n_channels; c++) {
		if (!hit[c])
			continue;
		if (n < max)
			out[n] = c;
		n++;
	}
	free(hit);
	return n;
}

double mo_skeleton_size(const struct mo_motion *m)
{
	double (*pos)[3] = xcalloc((size_t)(m->n_joints ? m->n_joints : 1), sizeof(*pos));
	double lo[3] = { INFINITY, INFINITY, INFINITY };
	double hi[3] = { -INFINITY, -INFINITY, -INFINITY };
	double size = 0;

	/* Rest pose: offsets only (position channels of a replace-mode file hold what the
	 * rest offsets would be, but the rest pose is what the hierarchy says). */
	for (int i = 0; i < m->n_joints; i++) {
		const struct mo_joint *j = &m->joints[i];

		for (int k = 0; k < 3; k++) {
			pos[i][k] = j->offset[k] + (j->parent >= 0 ? pos[j->parent][k] : 0);
			lo[k] = fmin(lo[k], pos[i][k]);
			hi[k] = fmax(hi[k], pos[i][k]);
		}
	}
	if (m->n_joints > 0)
		size = sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
			    (hi[2] - lo[2]) * (hi[2] - lo[2]));
	free(pos);
	return size;
}
