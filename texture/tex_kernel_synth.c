/* SPDX-License-Identifier: MIT */
/* Kernel synthesis of a walk (thesis 3.3): analysis (legs, contacts and phases from
 * forward kinematics, bands, densities), sampling, and hard/soft optimization. */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <time.h>

#define LOG_TAG "synth"
#include "common/log.h"
#include "common/xalloc.h"
#include "texture/synth.h"
#include "texture/texture.h"

#define MAX_COND 3

enum ch_kind { CH_CONST, CH_VALUE, CH_DELTA };

struct chan {
	int ch, joint, type;      /* channel index, its joint, enum mo_channel */
	enum ch_kind kind;        /* constant, value, or travel modelled per frame */
	double mean, std;         /* of the channel's values */
	double sig_std;           /* of the modelled signal */
	double band_std[TEX_MAX_BANDS];
	int n_cond, cond[MAX_COND];   /* conditioning channels (indices into chan) */
	unsigned leg_mask;        /* bit s: moves leg s's ankle */
	bool wrapped;             /* the file keeps it in [-180, 180] */
	struct syn_kde *kde[TEX_MAX_BANDS][SYN_N_PHASES];   /* sampling */
	struct syn_kde *soft[SYN_N_PHASES];                 /* soft constraints */
};

struct syn_model {
	struct syn_options o;
	const struct mo_motion *orig;   /* during creation only */
	struct mo_motion *data;         /* continuous, reference frame left out */
	double size;
	struct syn_leg leg[2];
	uint8_t *phase;
	struct syn_step *steps;
	int n_steps;
	int n_chan;
	struct chan *chan;              /* centre outward */
	int mover;                      /* joint carrying the travel, or -1 */
	double reach[2];                /* longest hip-ankle distance in the data, per leg */
	double reach_min[2];            /* shortest while that foot is flat on the floor */
	int nb;
	double *sig;                    /* [c][f] */
	double *band;                   /* [c][b][f] */
};

void syn_options_default(struct syn_options *o)
{
	*o = (struct syn_options){
		.contact_height = 0.025, .contact_speed = 0.35, .n_bands = 4, .order = 4,
		.future = 8, .sigma_frac = 0.1, .soft_step_frac = 1.0 / 30, .rounds = 3,
		.hard_iters = 20, .soft_iters = 10, .hard_tol = 0, .use_index = true,
		.optimize = true,
	};
}

const char *syn_phase_name(enum syn_phase p)
{
	static const char *const names[] = { "left-flat", "left-toe", "right-flat",
					     "right-toe", "airborne" };
	return (unsigned)p < SYN_N_PHASES ? names[p] : "?";
}

/* 0 left, 1 right, -1 neither, from a joint name's side marks. */
static int side_of(const char *name)
{
	size_t len = strlen(name);
	if (!strncasecmp(name, "left", 4) || !strncmp(name, "L_", 2) ||
	    strstr(name, "_L_") || (len > 2 && !strcmp(name + len - 2, "_L")) ||
	    (name[0] == 'L' && len > 1 && name[1] >= 'A' && name[1] <= 'Z') ||
	    strstr(name, "Left"))
		return 0;
	if (!strncasecmp(name, "right", 5) || !strncmp(name, "R_", 2) ||
	    strstr(name, "_R_") || (len > 2 && !strcmp(name + len - 2, "_R")) ||
	    (name[0] == 'R' && len > 1 && name[1] >= 'A' && name[1] <= 'Z') ||
	    strstr(name, "Right"))
		return 1;
	return -1;
}

static bool contains_ci(const char *s, const char *w)
{
	size_t n = strlen(w);
	for (; *s; s++)
		if (!strncasecmp(s, w, n))
			return true;
	return false;
}

int syn_find_legs(const struct mo_motion *m, struct syn_leg leg[2])
{
	for (int s = 0; s < 2; s++)
		leg[s] = (struct syn_leg){ -1, -1, -1, -1, -1, 0, 0 };
	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];
		if (jt->end_site || !(contains_ci(jt->name, "foot") || contains_ci(jt->name, "ankle")))
			continue;
		int s = side_of(jt->name);
		if (s < 0 || leg[s].ankle >= 0 || jt->parent < 0)
			continue;
		int knee = jt->parent, hip = m->joints[knee].parent;
		if (hip < 0)
			continue;
		int toe = -1;
		for (int c = j + 1; c < m->n_joints; c++)
			if (m->joints[c].parent == j) {
				toe = c;
				break;
			}
		if (toe < 0)
			continue;
		leg[s] = (struct syn_leg){ hip, knee, j, toe, -1, 0, 0 };
	}
	if (leg[0].ankle < 0 || leg[1].ankle < 0) {
		log_error("no %s foot joint (a joint named like LeftFoot, Foot_L or LeftAnkle "
			  "with a child) in a skeleton whose first joint is %s",
			  leg[0].ankle < 0 ? "left" : "right", m->n_joints ? m->joints[0].name : "-");
		return -ENOENT;
	}
	return 0;
}

/* Phases from contacts: a heel down makes its foot's flat phase (both down: the later
 * strike wins, the simplified model of figure 3.1); else a toe down its toe phase
 * (both: the foot whose heel was down last); else airborne. Runs shorter than 0.05 s
 * (at least 3 frames) are merged into the run before them. */
static void find_phases(struct syn_model *m)
{
	const struct mo_motion *d = m->data;
	size_t n = d->n_frames;
	double *h = xmalloc(sizeof(double) * n * 4), *sp = xmalloc(sizeof(double) * n * 4);
	double (*pos)[3] = xmalloc(sizeof(double[3]) * n * 4);
	struct mo_xform *w = xmalloc(sizeof(*w) * (size_t)d->n_joints);
	for (size_t f = 0; f < n; f++) {
		mo_fk(d, mo_frame(d, f), w);
		for (int s = 0; s < 2; s++) {
			memcpy(pos[f * 4 + (size_t)s * 2], w[m->leg[s].ankle].t, sizeof(double[3]));
			memcpy(pos[f * 4 + (size_t)s * 2 + 1], w[m->leg[s].toe].t, sizeof(double[3]));
		}
	}
	for (size_t f = 0; f < n; f++) {
		mo_fk(d, mo_frame(d, f), w);
		for (int s = 0; s < 2; s++) {
			double l = 0;
			for (int c = 0; c < 3; c++) {
				double t = w[m->leg[s].ankle].t[c] - w[m->leg[s].hip].t[c];
				l += t * t;
			}
			m->reach[s] = fmax(m->reach[s], sqrt(l));
		}
	}
	for (size_t f = 0; f < n; f++)
		for (int k = 0; k < 4; k++) {
			h[f * 4 + (size_t)k] = pos[f * 4 + (size_t)k][1];
			size_t a = f ? f - 1 : f, b = f + 1 < n ? f + 1 : f;
			double v = 0;
			for (int c = 0; c < 3; c++) {
				double t = pos[b * 4 + (size_t)k][c] - pos[a * 4 + (size_t)k][c];
				v += t * t;
			}
			sp[f * 4 + (size_t)k] = b > a ? sqrt(v) / ((double)(b - a) * d->frame_time) : 0;
		}
	/* The floor under the feet: the lowest ankle (toe) of either foot within 0.75 s, as
	 * real captures drift (the CMU walks rise by 8 cm over a few steps). */
	double *floor_y = xmalloc(sizeof(double) * n * 2);
	size_t win = (size_t)(0.75 / d->frame_time) + 1;
	for (size_t f = 0; f < n; f++)
		for (int k = 0; k < 2; k++) {
			double lo = INFINITY;
			for (size_t g = f > win ? f - win : 0; g < n && g <= f + win; g++)
				lo = fmin(lo, fmin(h[g * 4 + (size_t)k], h[g * 4 + 2 + (size_t)k]));
			floor_y[f * 2 + (size_t)k] = lo;
		}
	double hthr = m->o.contact_height * m->size, vthr = m->o.contact_speed * m->size;
	long strike[2] = { -1, -1 }, heel_last[2] = { -1, -1 };
	bool was_heel[2] = { false, false };
	for (size_t f = 0; f < n; f++) {
		bool heel[2], toe[2];
		for (int s = 0; s < 2; s++) {
			size_t ka = f * 4 + (size_t)s * 2, kt = ka + 1;
			heel[s] = h[ka] < floor_y[f * 2] + hthr && sp[ka] < vthr;
			toe[s] = h[kt] < floor_y[f * 2 + 1] + hthr && sp[kt] < vthr;
			if (heel[s] && !was_heel[s])
				strike[s] = (long)f;
			if (heel[s])
				heel_last[s] = (long)f;
			was_heel[s] = heel[s];
		}
		enum syn_phase p;
		if (heel[0] && heel[1])
			p = strike[0] >= strike[1] ? SYN_LEFT_FLAT : SYN_RIGHT_FLAT;
		else if (heel[0] || heel[1])
			p = heel[0] ? SYN_LEFT_FLAT : SYN_RIGHT_FLAT;
		else if (toe[0] && toe[1])
			p = heel_last[0] >= heel_last[1] ? SYN_LEFT_TOE : SYN_RIGHT_TOE;
		else if (toe[0] || toe[1])
			p = toe[0] ? SYN_LEFT_TOE : SYN_RIGHT_TOE;
		else
			p = SYN_AIRBORNE;
		m->phase[f] = (uint8_t)p;
	}
	size_t min_run = (size_t)(0.05 / d->frame_time) + 1;   /* 3 frames at 60 fps */
	min_run = min_run < 3 ? 3 : min_run;
	for (size_t f = 0; f < n;) {
		size_t e = f;
		while (e < n && m->phase[e] == m->phase[f])
			e++;
		if (e - f < min_run && f > 0)
			for (size_t g = f; g < e; g++)
				m->phase[g] = m->phase[f - 1];
		else if (e - f < min_run && e < n)
			for (size_t g = f; g < e; g++)
				m->phase[g] = m->phase[e];   /* a blip at the start joins what follows */
		f = e;
	}
	/* The flat runs are the data's footsteps; their ankle's mean is the position. */
	m->n_steps = 0;
	for (size_t f = 0; f < n;) {
		size_t e = f;
		while (e < n && m->phase[e] == m->phase[f])
			e++;
		if (m->phase[f] == SYN_LEFT_FLAT || m->phase[f] == SYN_RIGHT_FLAT) {
			struct syn_step st = { .foot = m->phase[f] == SYN_RIGHT_FLAT, .start = f, .end = e };
			for (size_t g = f; g < e; g++)
				for (int c = 0; c < 3; c++)
					st.pos[c] += pos[g * 4 + (size_t)st.foot * 2][c] / (double)(e - f);
			m->steps = xreallocarray(m->steps, (size_t)m->n_steps + 1, sizeof(*m->steps));
			m->steps[m->n_steps++] = st;
		}
		f = e;
	}
	for (int s = 0; s < 2; s++)
		m->reach_min[s] = m->reach[s];
	for (size_t f = 0; f < n; f++) {
		int s = m->phase[f] == SYN_LEFT_FLAT ? 0 : m->phase[f] == SYN_RIGHT_FLAT ? 1 : -1;
		if (s < 0)
			continue;
		mo_fk(d, mo_frame(d, f), w);
		double l = 0;
		for (int c = 0; c < 3; c++) {
			double t = w[m->leg[s].ankle].t[c] - w[m->leg[s].hip].t[c];
			l += t * t;
		}
		m->reach_min[s] = fmin(m->reach_min[s], sqrt(l));
	}
	free(h);
	free(sp);
	free(floor_y);
	free(pos);
	free(w);
}

static int depth_of(const struct mo_motion *d, int j)
{
	int k = 0;
	for (; d->joints[j].parent >= 0; j = d->joints[j].parent)
		k++;
	return k;
}

static bool is_ancestor_or_self(const struct mo_motion *d, int a, int j)
{
	for (; j >= 0; j = d->joints[j].parent)
		if (j == a)
			return true;
	return false;
}

/* Orders the channels centre outward (by joint depth, file order within a depth) and
 * classifies them. */
static void order_channels(struct syn_model *m)
{
	const struct mo_motion *d = m->data;
	size_t n = d->n_frames;
	m->n_chan = d->n_channels;
	m->chan = xcalloc((size_t)m->n_chan, sizeof(*m->chan));
	int k = 0, max_depth = 0;
	for (int j = 0; j < d->n_joints; j++)
		max_depth = depth_of(d, j) > max_depth ? depth_of(d, j) : max_depth;
	for (int dep = 0; dep <= max_depth; dep++)
		for (int j = 0; j < d->n_joints; j++) {
			if (depth_of(d, j) != dep)
				continue;
			const struct mo_joint *jt = &d->joints[j];
			for (int i = 0; i < jt->n_channels; i++)
				m->chan[k++] = (struct chan){ .ch = jt->first_channel + i, .joint = j,
							      .type = jt->channels[i] };
		}
	m->mover = -1;
	for (int c = 0; c < m->n_chan; c++) {
		struct chan *ch = &m->chan[c];
		double s = 0, s2 = 0, lo = INFINITY, hi = -INFINITY;
		for (size_t f = 0; f < n; f++) {
			double v = mo_frame(d, f)[ch->ch];
			s += v;
			lo = fmin(lo, v);
			hi = fmax(hi, v);
		}
		ch->mean = s / (double)n;
		for (size_t f = 0; f < n; f++) {
			double v = mo_frame(d, f)[ch->ch] - ch->mean;
			s2 += v * v;
		}
		ch->std = sqrt(s2 / (double)n);
		ch->kind = hi - lo <= 1e-6 * (fabs(hi) + 1) ? CH_CONST : CH_VALUE;
		if (ch->kind != CH_CONST && ch->type <= MO_ZPOS && m->mover < 0)
			m->mover = ch->joint;
	}
	for (int c = 0; c < m->n_chan; c++) {
		struct chan *ch = &m->chan[c];
		if (ch->kind != CH_CONST && ch->joint == m->mover &&
		    (ch->type == MO_XPOS || ch->type == MO_ZPOS))
			ch->kind = CH_DELTA;   /* travel: modelled as steps per frame */
		for (int s = 0; s < 2; s++)
			if (is_ancestor_or_self(d, ch->joint, m->leg[s].ankle) && ch->joint != m->leg[s].ankle)
				ch->leg_mask |= 1u << s;
		ch->wrapped = ch->type >= MO_XROT && tex_channel_is_wrapped(m->orig, ch->ch);
		/* Conditioning: earlier channels of the joint, then the same channel of the
		 * nearest ancestor where it moves (else that ancestor's first moving one). */
		for (int e = c - 1; e >= 0 && ch->n_cond < 2; e--)
			if (m->chan[e].joint == ch->joint && m->chan[e].kind != CH_CONST)
				ch->cond[ch->n_cond++] = e;
		for (int a = d->joints[ch->joint].parent; a >= 0 && ch->n_cond < MAX_COND; a = d->joints[a].parent) {
			int same = -1, any = -1;
			for (int e = 0; e < c; e++)
				if (m->chan[e].joint == a && m->chan[e].kind != CH_CONST) {
					if (any < 0)
						any = e;
					if (m->chan[e].type == ch->type)
						same = e;
				}
			if (same >= 0 || any >= 0) {
				ch->cond[ch->n_cond++] = same >= 0 ? same : any;
				break;
			}
		}
	}
}

/* The modelled signal of a channel: its values, or steps per frame for travel. */
static void signal_of(const struct syn_model *m, const struct chan *ch, double *x)
{
	const struct mo_motion *d = m->data;
	size_t n = d->n_frames;
	for (size_t f = 0; f < n; f++)
		x[f] = mo_frame(d, f)[ch->ch];
	if (ch->kind == CH_DELTA) {
		for (size_t f = n - 1; f > 0; f--)
			x[f] -= x[f - 1];
		x[0] = n > 1 ? x[1] : 0;
	}
}

static double stddev(const double *x, size_t n)
{
	double s = 0, s2 = 0;
	for (size_t i = 0; i < n; i++)
		s += x[i];
	s /= (double)n;
	for (size_t i = 0; i < n; i++)
		s2 += (x[i] - s) * (x[i] - s);
	return sqrt(s2 / (double)n);
}

/* Frames of the data usable for phase p with `back` past and `fwd` future samples;
 * all usable frames if the phase has fewer than 8 (too few for a density). */
static size_t frames_for(const struct syn_model *m, int p, int back, int fwd, size_t *out)
{
	size_t n = m->data->n_frames, k = 0;
	for (size_t f = (size_t)back; f + (size_t)fwd < n; f++)
		if (m->phase[f] == p)
			out[k++] = f;
	if (k < 8) {
		k = 0;
		for (size_t f = (size_t)back; f + (size_t)fwd < n; f++)
			out[k++] = f;
	}
	return k;
}

static void build_densities(struct syn_model *m)
{
	size_t n = m->data->n_frames;
	int N = m->o.order, F = m->o.future, nb = m->nb;
	double *x = xmalloc(sizeof(double) * n), *scratch = xmalloc(sizeof(double) * 2 * n);
	m->band = xcalloc((size_t)m->n_chan * (size_t)nb * n, sizeof(double));
	m->sig = xcalloc((size_t)m->n_chan * n, sizeof(double));
	for (int c = 0; c < m->n_chan; c++) {
		struct chan *ch = &m->chan[c];
		if (ch->kind == CH_CONST)
			continue;
		signal_of(m, ch, m->sig + (size_t)c * n);
		tex_pyramid(m->sig + (size_t)c * n, n, nb, m->band + (size_t)c * (size_t)nb * n, scratch);
		ch->sig_std = fmax(stddev(m->sig + (size_t)c * n, n), 1e-9);
		for (int b = 0; b < nb; b++)
			ch->band_std[b] = fmax(stddev(m->band + ((size_t)c * (size_t)nb + (size_t)b) * n, n), 1e-9);
	}
	size_t *fr = xmalloc(sizeof(size_t) * n);
	int dmax = 1 + N + F + MAX_COND;
	double *pts = xmalloc(sizeof(double) * n * (size_t)dmax), sig[64];
	for (int c = 0; c < m->n_chan; c++) {
		struct chan *ch = &m->chan[c];
		if (ch->kind == CH_CONST)
			continue;
		int K = ch->n_cond, d = 1 + N + K;
		for (int b = 0; b < nb; b++) {
			const double *own = m->band + ((size_t)c * (size_t)nb + (size_t)b) * n;
			for (int j = 0; j <= N; j++)
				sig[j] = m->o.sigma_frac * ch->band_std[b];
			for (int k = 0; k < K; k++)
				sig[1 + N + k] = m->o.sigma_frac * m->chan[ch->cond[k]].band_std[b];
			for (int p = 0; p < SYN_N_PHASES; p++) {
				size_t cnt = frames_for(m, p, N, 0, fr);
				for (size_t i = 0; i < cnt; i++) {
					double *q = pts + i * (size_t)d;
					for (int j = 0; j <= N; j++)
						q[j] = own[fr[i] - (size_t)j];
					for (int k = 0; k < K; k++)
						q[1 + N + k] = m->band[((size_t)ch->cond[k] * (size_t)nb + (size_t)b) * n + fr[i]];
				}
				ch->kde[b][p] = syn_kde_create(pts, cnt, d, sig, m->o.use_index);
			}
		}
		/* Soft constraints: whole signal, N past and F future points, same centre
		 * joints; travel is steered by the footsteps instead. */
		if (ch->kind != CH_VALUE)
			continue;
		d = 1 + N + F + K;
		const double *own = m->sig + (size_t)c * n;
		for (int j = 0; j <= N + F; j++)
			sig[j] = m->o.sigma_frac * ch->sig_std;
		for (int k = 0; k < K; k++)
			sig[1 + N + F + k] = m->o.sigma_frac * m->chan[ch->cond[k]].sig_std;
		for (int p = 0; p < SYN_N_PHASES; p++) {
			size_t cnt = frames_for(m, p, N, F, fr);
			for (size_t i = 0; i < cnt; i++) {
				double *q = pts + i * (size_t)d;
				q[0] = own[fr[i]];
				for (int j = 1; j <= N; j++)
					q[j] = own[fr[i] - (size_t)j];
				for (int j = 1; j <= F; j++)
					q[N + j] = own[fr[i] + (size_t)j];
				for (int k = 0; k < K; k++)
					q[1 + N + F + k] = m->sig[(size_t)ch->cond[k] * n + fr[i]];
			}
			ch->soft[p] = syn_kde_create(pts, cnt, d, sig, m->o.use_index);
		}
	}
	free(fr);
	free(pts);
	free(x);
	free(scratch);
}

int syn_model_create(const struct mo_motion *data, const struct syn_options *o,
		     struct syn_model **out)
{
	struct syn_options def;
	if (!o) {
		syn_options_default(&def);
		o = &def;
	}
	if (o->order < 1 || o->order > 8 || o->future < 0 || o->future > 12 || o->n_bands < 1 ||
	    o->n_bands > TEX_MAX_BANDS || !(o->sigma_frac > 0) || o->rounds < 0) {
		log_error("bad options (order %d, future %d, bands %d, sigma %g)",
			  o->order, o->future, o->n_bands, o->sigma_frac);
		return -EINVAL;
	}
	size_t first = tex_has_reference_frame(data) ? 1 : 0;
	size_t need = (size_t)(o->order + o->future) + 16;
	if (data->n_frames < first + need) {
		log_error("the data has %zu frames, need at least %zu", data->n_frames,
			  first + need);
		return -EINVAL;
	}
	struct syn_model *m = xcalloc(1, sizeof(*m));
	m->o = *o;
	m->orig = data;
	if (syn_find_legs(data, m->leg)) {
		free(m);
		return -ENOENT;
	}
	m->data = mo_motion_clone(data);
	if (first) {
		size_t n = data->n_frames - 1;
		memmove(m->data->values, m->data->values + data->n_channels,
			sizeof(double) * n * (size_t)data->n_channels);
		mo_motion_set_frames(m->data, n);
	}
	tex_make_continuous(m->data, 0);
	m->size = mo_skeleton_size(data);
	if (!(m->o.hard_tol > 0))
		m->o.hard_tol = m->size / 400;
	size_t n = m->data->n_frames;
	m->nb = tex_band_count(n, o->n_bands);
	m->phase = xcalloc(n, 1);
	find_phases(m);
	order_channels(m);
	for (int s = 0; s < 2; s++) {
		double best = -1;
		for (int c = 0; c < m->n_chan; c++)
			if (m->chan[c].joint == m->leg[s].knee && m->chan[c].type >= MO_XROT &&
			    m->chan[c].std > best) {
				best = m->chan[c].std;
				m->leg[s].knee_hinge = m->chan[c].ch;
			}
		/* The data's range of the hinge bounds the IK: it never bends a knee the
		 * other way (the flipped solution reaches the same ankle position). */
		int h = m->leg[s].knee_hinge;
		if (h >= 0) {
			double lo = INFINITY, hi = -INFINITY;
			for (size_t f = 0; f < m->data->n_frames; f++) {
				lo = fmin(lo, mo_frame(m->data, f)[h]);
				hi = fmax(hi, mo_frame(m->data, f)[h]);
			}
			m->leg[s].hinge_lo = lo - 5;
			m->leg[s].hinge_hi = hi + 5;
		}
	}
	build_densities(m);
	m->orig = NULL;   /* not kept */
	*out = m;
	return 0;
}

void syn_model_destroy(struct syn_model *m)
{
	if (!m)
		return;
	for (int c = 0; c < m->n_chan; c++) {
		for (int b = 0; b < TEX_MAX_BANDS; b++)
			for (int p = 0; p < SYN_N_PHASES; p++)
				syn_kde_destroy(m->chan[c].kde[b][p]);
		for (int p = 0; p < SYN_N_PHASES; p++)
			syn_kde_destroy(m->chan[c].soft[p]);
	}
	free(m->chan);
	free(m->band);
	free(m->sig);
	free(m->phase);
	free(m->steps);
	mo_motion_destroy(m->data);
	free(m);
}

const struct mo_motion *syn_model_data(const struct syn_model *m)
{
	return m->data;
}

const uint8_t *syn_model_phases(const struct syn_model *m, size_t *n)
{
	*n = m->data->n_frames;
	return m->phase;
}

const struct syn_leg *syn_model_legs(const struct syn_model *m)
{
	return m->leg;
}

int syn_model_steps(const struct syn_model *m, struct syn_step *steps, int max)
{
	for (int i = 0; i < m->n_steps && i < max; i++)
		steps[i] = m->steps[i];
	return m->n_steps;
}

uint64_t syn_model_evaluations(const struct syn_model *m)
{
	uint64_t s = 0;
	for (int c = 0; c < m->n_chan; c++) {
		for (int b = 0; b < TEX_MAX_BANDS; b++)
			for (int p = 0; p < SYN_N_PHASES; p++)
				if (m->chan[c].kde[b][p])
					s += syn_kde_evaluations(m->chan[c].kde[b][p]);
		for (int p = 0; p < SYN_N_PHASES; p++)
			if (m->chan[c].soft[p])
				s += syn_kde_evaluations(m->chan[c].soft[p]);
	}
	return s;
}

/* --- footsteps ---------------------------------------------------------------------- */

int syn_continue_steps(const struct syn_model *m, size_t n_frames, struct syn_step *steps,
		       int max)
{
	double period = 0, dur[2] = { 0, 0 }, stride[2][3] = { { 0 } };
	int cnt[2] = { 0, 0 }, npair = 0;
	const struct syn_step *first[2] = { NULL, NULL }, *prev[2] = { NULL, NULL };
	for (int i = 0; i < m->n_steps; i++) {
		const struct syn_step *s = &m->steps[i];
		int f = s->foot;
		if (!first[f])
			first[f] = s;
		dur[f] += (double)(s->end - s->start);
		cnt[f]++;
		if (prev[f]) {
			period += ((double)s->start + (double)s->end - (double)prev[f]->start -
				   (double)prev[f]->end) / 2;
			npair++;
			for (int c = 0; c < 3; c++)
				stride[f][c] += s->pos[c] - prev[f]->pos[c];
		}
		prev[f] = s;
	}
	if (cnt[0] < 2 || cnt[1] < 2) {
		log_error("the data has %d left and %d right footsteps, need 2 of each to "
			  "continue its stride (check the phases, or pass --steps)", cnt[0], cnt[1]);
		return -EINVAL;
	}
	period /= npair;
	int k = 0;
	size_t idx[2] = { 0, 0 };
	for (;;) {
		/* Emit the earlier of the two feet's next steps. */
		struct syn_step next[2];
		for (int f = 0; f < 2; f++) {
			double centre = ((double)first[f]->start + (double)first[f]->end) / 2 +
					(double)idx[f] * period;
			double d = dur[f] / cnt[f];
			double a = fmax(0, round(centre - d / 2)), b = round(centre + d / 2);
			next[f] = (struct syn_step){ .foot = f, .start = (size_t)a, .end = (size_t)b };
			for (int c = 0; c < 3; c++)
				next[f].pos[c] = first[f]->pos[c] + (double)idx[f] * stride[f][c] / (cnt[f] - 1);
		}
		int f = next[0].start <= next[1].start ? 0 : 1;
		if (next[f].start >= n_frames)
			break;
		if (next[f].end > n_frames)
			next[f].end = n_frames;
		if (k < max)
			steps[k] = next[f];
		k++;
		idx[f]++;
	}
	return k;
}

/* --- random numbers ----------------------------------------------------------------- */

static uint64_t splitmix(uint64_t *s)
{
	uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	return z ^ (z >> 31);
}

static double uniform(uint64_t *s)   /* (0, 1) */
{
	return ((double)(splitmix(s) >> 11) + 0.5) / 9007199254740992.0;
}

static double gauss(uint64_t *s)
{
	double u = uniform(s), v = uniform(s);
	return sqrt(-2 * log(u)) * cos(2 * M_PI * v);
}

/* --- synthesis ---------------------------------------------------------------------- */

/* The phase of every output frame: a step's foot is flat during it, and between steps
 * the last foot down is on its toe. Without steps, the data's phases in turn.
 * active[t]: bit s set if foot s is held on a step at t (both in double support). */
static void schedule(const struct syn_model *m, const struct syn_step *st, int ns, size_t n,
		     uint8_t *ph, int *active)
{
	for (size_t t = 0; t < n; t++) {
		active[t] = 0;
		ph[t] = m->phase[t % m->data->n_frames];
	}
	if (ns == 0)
		return;
	int last = -1;
	size_t t = 0;
	for (int i = 0; i <= ns; i++) {
		size_t until = i < ns ? st[i].start : n;
		for (; t < until && t < n; t++) {
			int foot = last >= 0 ? st[last].foot : !st[0].foot;
			ph[t] = foot ? SYN_RIGHT_TOE : SYN_LEFT_TOE;
		}
		if (i == ns)
			break;
		for (t = st[i].start; t < st[i].end && t < n; t++) {
			ph[t] = st[i].foot ? SYN_RIGHT_FLAT : SYN_LEFT_FLAT;
			active[t] |= 1 << st[i].foot;
		}
		last = i;
	}
}

/* Samples every modelled band of every channel, centre outward: the first value from
 * the 1-D density, then conditioned on the previous values (growing to N) and on the
 * centre joints' same band at the same frame. Sums the bands into tot[c][t]. */
static void sample(struct syn_model *m, const uint8_t *ph, size_t n, uint64_t *rng,
		   double *bands, double *tot)
{
	int N = m->o.order, nb = m->nb;
	double c[32];
	for (int ci = 0; ci < m->n_chan; ci++) {
		struct chan *ch = &m->chan[ci];
		double *out = tot + (size_t)ci * n;
		if (ch->kind == CH_CONST) {
			for (size_t t = 0; t < n; t++)
				out[t] = ch->mean;
			continue;
		}
		memset(out, 0, sizeof(double) * n);
		int K = ch->n_cond;
		for (int b = 0; b < nb; b++) {
			double *ob = bands + ((size_t)ci * (size_t)nb + (size_t)b) * n;
			for (size_t t = 0; t < n; t++) {
				uint32_t mask = 0;
				int have = t < (size_t)N ? (int)t : N;
				for (int j = 1; j <= have; j++) {
					c[j] = ob[t - (size_t)j];
					mask |= 1u << (j - 1);
				}
				for (int k = 0; k < K && t > 0; k++) {
					c[1 + N + k] = bands[((size_t)ch->cond[k] * (size_t)nb + (size_t)b) * n + t];
					mask |= 1u << (N + k);
				}
				double u = uniform(rng), g = gauss(rng);
				ob[t] = syn_kde_cond_sample(ch->kde[b][ph[t]], c, mask, u, g);
				out[t] += ob[t];
			}
		}
	}
}

/* Writes the channel curves into the motion; travel is integrated from the data's
 * first position. */
static void write_values(const struct syn_model *m, const double *tot, size_t n,
			 struct mo_motion *o)
{
	for (int ci = 0; ci < m->n_chan; ci++) {
		const struct chan *ch = &m->chan[ci];
		const double *x = tot + (size_t)ci * n;
		double p = mo_frame(m->data, 0)[ch->ch];
		for (size_t t = 0; t < n; t++) {
			if (ch->kind == CH_DELTA) {
				if (t > 0)
					p += x[t];
				mo_frame(o, t)[ch->ch] = p;
			} else {
				mo_frame(o, t)[ch->ch] = x[t];
			}
		}
	}
}

double syn_leg_ik(const struct mo_motion *skel, const struct syn_leg *leg, double *values,
		  const double target[3], int iters, struct mo_xform *w)
{
	int dof[6], nd = 0;
	for (int s = 0; s < 2; s++) {
		const struct mo_joint *jt = &skel->joints[s ? leg->knee : leg->hip];
		for (int i = 0; i < jt->n_channels && nd < 6; i++)
			if (jt->channels[i] >= MO_XROT &&
			    (!s || leg->knee_hinge < 0 || leg->knee_hinge == jt->first_channel + i))
				dof[nd++] = jt->first_channel + i;
	}
	if (iters <= 0)
		iters = 20;
	const double h = 0.001 * 180 / M_PI;   /* 0.001 rad in degrees */
	double e[3], err = 0, best_err = INFINITY, best[6];
	for (int it = 0;; it++) {
		mo_fk(skel, values, w);
		double p[3];
		memcpy(p, w[leg->ankle].t, sizeof(p));
		err = 0;
		for (int c = 0; c < 3; c++) {
			e[c] = target[c] - p[c];
			err += e[c] * e[c];
		}
		err = sqrt(err);
		/* Keep the best pose seen: near a joint limit a step can overshoot. */
		if (err < best_err) {
			best_err = err;
			for (int j = 0; j < nd; j++)
				best[j] = values[dof[j]];
		}
		if (it == iters || err < 1e-9 * (1 + fabs(target[0]) + fabs(target[1]) + fabs(target[2])))
			break;
		double J[3][6];
		for (int j = 0; j < nd; j++) {
			double keep = values[dof[j]];
			values[dof[j]] = keep + h;
			mo_fk(skel, values, w);
			for (int c = 0; c < 3; c++)
				J[c][j] = (w[leg->ankle].t[c] - p[c]) / 0.001;   /* per radian */
			values[dof[j]] = keep;
		}
		/* Damped least squares: d = J^T (J J^T + l^2 I)^-1 e. The damping keeps the
		 * step finite at full extension, where an unreachable target leaves J rank 2. */
		double A[9], tr = 0;
		for (int a = 0; a < 3; a++)
			for (int b = 0; b < 3; b++) {
				double s = 0;
				for (int j = 0; j < nd; j++)
					s += J[a][j] * J[b][j];
				A[a * 3 + b] = s;
			}
		tr = A[0] + A[4] + A[8];
		double lam = 1e-6 * tr + 1e-12;
		for (int a = 0; a < 3; a++)
			A[a * 4] += lam;
		/* 3x3 inverse by cofactors. */
		double det = A[0] * (A[4] * A[8] - A[5] * A[7]) - A[1] * (A[3] * A[8] - A[5] * A[6]) +
			     A[2] * (A[3] * A[7] - A[4] * A[6]);
		if (!(fabs(det) > 0))
			break;
		double inv[9] = {
			(A[4] * A[8] - A[5] * A[7]) / det, (A[2] * A[7] - A[1] * A[8]) / det,
			(A[1] * A[5] - A[2] * A[4]) / det, (A[5] * A[6] - A[3] * A[8]) / det,
			(A[0] * A[8] - A[2] * A[6]) / det, (A[2] * A[3] - A[0] * A[5]) / det,
			(A[3] * A[7] - A[4] * A[6]) / det, (A[1] * A[6] - A[0] * A[7]) / det,
			(A[0] * A[4] - A[1] * A[3]) / det,
		};
		double y[3];
		for (int a = 0; a < 3; a++)
			y[a] = inv[a * 3] * e[0] + inv[a * 3 + 1] * e[1] + inv[a * 3 + 2] * e[2];
		double d[6], norm = 0;
		for (int j = 0; j < nd; j++) {
			d[j] = J[0][j] * y[0] + J[1][j] * y[1] + J[2][j] * y[2];
			norm += d[j] * d[j];
		}
		norm = sqrt(norm);
		double scale = norm > 0.2 ? 0.2 / norm : 1;   /* at most 0.2 rad a step */
		for (int j = 0; j < nd; j++) {
			values[dof[j]] += d[j] * scale * 180 / M_PI;
			if (dof[j] == leg->knee_hinge && leg->hinge_lo < leg->hinge_hi)
				values[dof[j]] = fmin(leg->hinge_hi, fmax(leg->hinge_lo, values[dof[j]]));
		}
	}
	if (best_err < err) {
		for (int j = 0; j < nd; j++)
			values[dof[j]] = best[j];
		err = best_err;
	}
	return err;
}

/* The channels of joint mj that hold its X, Y and Z position (-1 where it has none). */
static void position_channels(const struct mo_joint *mj, int pc[3])
{
	pc[0] = pc[1] = pc[2] = -1;
	for (int i = 0; i < mj->n_channels; i++)
		if (mj->channels[i] <= MO_ZPOS)
			pc[mj->channels[i]] = mj->first_channel + i;
}

/* Moves joint mj of frame t by the world offset ow: turned into the parent's frame, where
 * the channels live, and added to its position channels pc (w: scratch for mo_fk). */
static void shift_joint(struct mo_motion *o, const struct mo_joint *mj, const int pc[3], size_t t,
			const double ow[3], struct mo_xform *w)
{
	double ol[3] = { ow[0], ow[1], ow[2] };
	if (mj->parent >= 0) {
		mo_fk(o, mo_frame(o, t), w);
		double rt[9];
		mo_mat_transpose(w[mj->parent].r, rt);
		mo_mat_vec(rt, ow, ol);
	}
	for (int c = 0; c < 3; c++)
		if (pc[c] >= 0)
			mo_frame(o, t)[pc[c]] += ol[c];
}

/* Shifts the travelling joint so that, per step, the standing ankle's mean lands on
 * the step; offsets are interpolated between step centres (a smooth path). */
static void fit_path(const struct syn_model *m, const struct syn_step *st, int ns,
		     struct mo_motion *o, struct mo_xform *w)
{
	if (m->mover < 0 || ns == 0)
		return;
	const struct mo_joint *mj = &o->joints[m->mover];
	int pc[3];
	position_channels(mj, pc);
	double (*off)[3] = xcalloc((size_t)ns, sizeof(double[3]));
	double *tc = xmalloc(sizeof(double) * (size_t)ns);
	size_t n = o->n_frames;
	for (int s = 0; s < ns; s++) {
		size_t a = st[s].start, b = st[s].end < n ? st[s].end : n;
		tc[s] = ((double)a + (double)b - 1) / 2;
		for (size_t t = a; t < b; t++) {
			mo_fk(o, mo_frame(o, t), w);
			for (int c = 0; c < 3; c++)
				off[s][c] += (st[s].pos[c] - w[m->leg[st[s].foot].ankle].t[c]) / (double)(b - a);
		}
	}
	for (size_t t = 0; t < n; t++) {
		double ow[3];
		int s = 0;
		while (s < ns && tc[s] < (double)t)
			s++;
		if (s == 0 || s == ns) {
			memcpy(ow, off[s == 0 ? 0 : ns - 1], sizeof(ow));
		} else {
			double u = ((double)t - tc[s - 1]) / (tc[s] - tc[s - 1]);
			for (int c = 0; c < 3; c++)
				ow[c] = (1 - u) * off[s - 1][c] + u * off[s][c];
		}
		shift_joint(o, mj, pc, t, ow, w);
	}
	free(off);
	free(tc);
}

/* Where a step is out of the standing leg's reach (further from the hip than the data
 * ever stretched it, or closer than the data ever stood on that leg), moves the
 * travelling joint towards (away from) it by the excess; the moves
 * are smoothed over +-6 frames and the pass repeated, so the path stays smooth. */
static void fit_reach(const struct syn_model *m, const struct syn_step *st, int ns,
		      struct mo_motion *o, struct mo_xform *w)
{
	if (m->mover < 0 || ns == 0)
		return;
	const struct mo_joint *mj = &o->joints[m->mover];
	int pc[3];
	position_channels(mj, pc);
	size_t n = o->n_frames;
	double (*c)[3] = xmalloc(sizeof(double[3]) * n), (*cs)[3] = xmalloc(sizeof(double[3]) * n);
	for (int pass = 0; pass < 10; pass++) {
		memset(c, 0, sizeof(double[3]) * n);
		bool any = false;
		for (int s = 0; s < ns; s++)
			for (size_t t = st[s].start; t < st[s].end && t < n; t++) {
				const struct syn_leg *lg = &m->leg[st[s].foot];
				mo_fk(o, mo_frame(o, t), w);
				double v[3], len = 0;
				for (int k = 0; k < 3; k++) {
					v[k] = st[s].pos[k] - w[lg->hip].t[k];
					len += v[k] * v[k];
				}
				len = sqrt(len);
				double ex = len - 0.98 * m->reach[st[s].foot];
				if (ex <= 0)   /* or too close: the knee would bend past its range */
					ex = fmin(0, len - m->reach_min[st[s].foot]);
				if (ex != 0) {
					any = true;
					for (int k = 0; k < 3; k++)
						c[t][k] += v[k] / len * ex;
				}
			}
		if (!any)
			break;
		/* Spread each correction over +-6 frames with a triangle, taking the largest
		 * at every frame, so a frame keeps its whole correction and its neighbours
		 * ease in and out of it. */
		for (size_t t = 0; t < n; t++)
			for (int k = 0; k < 3; k++) {
				double a = 0;
				for (int j = -6; j <= 6; j++) {
					long u = (long)t + j;
					if (u < 0 || (size_t)u >= n)
						continue;
					double v = c[u][k] * (1 - fabs((double)j) / 7);
					if (fabs(v) > fabs(a))
						a = v;
				}
				cs[t][k] = a;
			}
		for (size_t t = 0; t < n; t++)
			shift_joint(o, mj, pc, t, cs[t], w);
	}
	free(c);
	free(cs);
}

/* Holds every step's foot; the change the IK made at a step's first and last frame is
 * eased into the 6 frames before and after (weights 6/7 .. 1/7), so the leg does not
 * jump into and out of the contact. */
static void hard_round(const struct syn_model *m, const struct syn_step *st, int ns,
		       const int *active, struct mo_motion *o, struct mo_xform *w)
{
	size_t n = o->n_frames;
	int nc = o->n_channels;
	double *before = xmalloc(sizeof(double) * (size_t)nc), *d0 = xmalloc(sizeof(double) * (size_t)nc);
	double *d1 = xmalloc(sizeof(double) * (size_t)nc);
	for (int s = 0; s < ns; s++) {
		const struct syn_leg *lg = &m->leg[st[s].foot];
		size_t a = st[s].start, b = st[s].end < n ? st[s].end : n;
		for (size_t t = a; t < b; t++) {
			memcpy(before, mo_frame(o, t), sizeof(double) * (size_t)nc);
			syn_leg_ik(o, lg, mo_frame(o, t), st[s].pos, m->o.hard_iters, w);
			for (int c = 0; c < nc; c++) {
				if (t == a)
					d0[c] = mo_frame(o, t)[c] - before[c];
				if (t + 1 == b)
					d1[c] = mo_frame(o, t)[c] - before[c];
			}
		}
		if (b <= a)
			continue;
		unsigned bit = 1u << st[s].foot;
		for (int k = 1; k <= 6; k++) {
			double wk = 1 - k / 7.0;
			if (a >= (size_t)k && !(active[a - (size_t)k] & bit))
				for (int c = 0; c < nc; c++)
					mo_frame(o, a - (size_t)k)[c] += wk * d0[c];
			if (b - 1 + (size_t)k < n && !(active[b - 1 + (size_t)k] & bit))
				for (int c = 0; c < nc; c++)
					mo_frame(o, b - 1 + (size_t)k)[c] += wk * d1[c];
		}
	}
	free(before);
	free(d0);
	free(d1);
}

/* Soft constraints: every frame's value steps towards the mean shift of its density
 * (value, N past, F future, centre joints), at most soft_step_frac of the channel's
 * spread. restricted: leave alone what moves the standing foot. */
static void soft_round(const struct syn_model *m, const uint8_t *ph, const int *active,
		       struct mo_motion *o, bool first_round,
		       bool restricted)
{
	int N = m->o.order, F = m->o.future;
	size_t n = o->n_frames;
	double x[32];
	for (int ci = 0; ci < m->n_chan; ci++) {
		const struct chan *ch = &m->chan[ci];
		if (ch->kind != CH_VALUE)
			continue;
		if (ch->leg_mask == 0 && !first_round)
			continue;   /* the upper body: one round, the feet cannot disturb it */
		double step = m->o.soft_step_frac * ch->std;
		for (int it = 0; it < m->o.soft_iters; it++)
			for (size_t t = (size_t)N; t + (size_t)F < n; t++) {
				if (restricted && (ch->leg_mask & (unsigned)active[t]))
					continue;
				double *v = &mo_frame(o, t)[ch->ch];
				x[0] = *v;
				for (int j = 1; j <= N; j++)
					x[j] = mo_frame(o, t - (size_t)j)[ch->ch];
				for (int j = 1; j <= F; j++)
					x[N + j] = mo_frame(o, t + (size_t)j)[ch->ch];
				for (int k = 0; k < ch->n_cond; k++)
					x[1 + N + F + k] = mo_frame(o, t)[m->chan[ch->cond[k]].ch];
				double target = syn_kde_shift(ch->soft[ph[t]], x, NULL), dv = target - *v;
				*v += dv > step ? step : dv < -step ? -step : dv;
			}
	}
}

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int syn_synthesize(struct syn_model *m, const struct syn_step *st, int ns, size_t n,
		   uint64_t seed, struct mo_motion **out, struct syn_report *rep)
{
	if (n < 2 || ns < 0) {
		log_error("asked for %zu frames, need 2", n);
		return -EINVAL;
	}
	for (int s = 0; s < ns; s++)
		if (st[s].foot < 0 || st[s].foot > 1 || st[s].end <= st[s].start ||
		    (s > 0 && st[s].start < st[s - 1].start)) {
			log_error("footstep %d is not a left/right contact of positive "
				  "length in time order", s + 1);
			return -EINVAL;
		}
	double t0 = now_s();
	uint64_t e0 = syn_model_evaluations(m), rng = seed ^ 0x5d1c0ffee5ull;
	uint8_t *ph = xmalloc(n);
	int *active = xmalloc(sizeof(int) * n);
	double *bands = xmalloc(sizeof(double) * n * (size_t)m->nb * (size_t)m->n_chan);
	double *tot = xmalloc(sizeof(double) * n * (size_t)m->n_chan);
	struct mo_xform *w = xmalloc(sizeof(*w) * (size_t)m->data->n_joints);
	schedule(m, st, ns, n, ph, active);
	sample(m, ph, n, &rng, bands, tot);
	struct mo_motion *o = mo_motion_clone(m->data);
	mo_motion_set_frames(o, n);
	write_values(m, tot, n, o);
	if (m->o.optimize) {
		fit_path(m, st, ns, o, w);
		for (int r = 0; r < m->o.rounds; r++) {
			fit_reach(m, st, ns, o, w);   /* soft rounds may have raised the hips */
			hard_round(m, st, ns, active, o, w);
			soft_round(m, ph, active, o, r == 0, r == m->o.rounds - 1);
		}
		if (m->o.rounds == 0) {
			fit_reach(m, st, ns, o, w);
			hard_round(m, st, ns, active, o, w);
		}
	}
	struct syn_report rp = { 0 };
	for (int s = 0; s < ns; s++)
		for (size_t t = st[s].start; t < st[s].end && t < n; t++) {
			mo_fk(o, mo_frame(o, t), w);
			double e = 0;
			for (int c = 0; c < 3; c++) {
				double d = w[m->leg[st[s].foot].ankle].t[c] - st[s].pos[c];
				e += d * d;
			}
			e = sqrt(e);
			rp.constrained_frames++;
			rp.max_foot_error = fmax(rp.max_foot_error, e);
			if (e > m->o.hard_tol)
				rp.unmet_frames++;
		}
	if (rp.unmet_frames && m->o.optimize)
		log_warn("%zu of %zu constrained frames keep the foot more than %g from "
			 "its step (unreachable; worst %g)", rp.unmet_frames, rp.constrained_frames,
			 m->o.hard_tol, rp.max_foot_error);
	for (int ci = 0; ci < m->n_chan; ci++)
		if (m->chan[ci].wrapped)
			tex_wrap180(&mo_frame(o, 0)[m->chan[ci].ch], n, (size_t)o->n_channels);
	rp.seconds = now_s() - t0;
	rp.kernel_evaluations = syn_model_evaluations(m) - e0;
	if (rep)
		*rep = rp;
	free(ph);
	free(active);
	free(bands);
	free(tot);
	free(w);
	*out = o;
	return 0;
}
