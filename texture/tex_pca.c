/* SPDX-License-Identifier: MIT */
/* PCA synthesis (thesis chapter 4): per band and channel, the leading eigenvectors of
 * [matching channels, channel] and the sketch's matching bands give the channel. */
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "texture"
#include "common/log.h"
#include "common/xalloc.h"
#include "texture/pca.h"

void tex_pca_options_default(struct tex_pca_options *po)
{
	*po = (struct tex_pca_options){ .coef = TEX_PCA_SOLVE, .window = 0 };
}

void tex_sym_eigen(double *a, int n, double *w, double *v)
{
	for (int i = 0; i < n; i++)
		for (int j = 0; j < n; j++)
			v[i * n + j] = i == j;
	for (int sweep = 0; sweep < 100; sweep++) {
		double off = 0, diag = 0;
		for (int i = 0; i < n; i++) {
			diag += a[i * n + i] * a[i * n + i];
			for (int j = i + 1; j < n; j++)
				off += a[i * n + j] * a[i * n + j];
		}
		if (off <= 1e-30 * (diag + 1e-300))
			break;
		for (int p = 0; p < n; p++) {
			for (int q = p + 1; q < n; q++) {
				double apq = a[p * n + q];
				if (apq == 0)
					continue;
				/* The rotation that zeroes a[p][q] (Golub & Van Loan 8.4). */
				double tau = (a[q * n + q] - a[p * n + p]) / (2 * apq);
				double t = (tau >= 0 ? 1 : -1) / (fabs(tau) + sqrt(1 + tau * tau));
				double c = 1 / sqrt(1 + t * t), s = t * c;
				for (int k = 0; k < n; k++) {
					double akp = a[k * n + p], akq = a[k * n + q];
					a[k * n + p] = c * akp - s * akq;
					a[k * n + q] = s * akp + c * akq;
				}
				for (int k = 0; k < n; k++) {
					double apk = a[p * n + k], aqk = a[q * n + k];
					a[p * n + k] = c * apk - s * aqk;
					a[q * n + k] = s * apk + c * aqk;
				}
				for (int k = 0; k < n; k++) {
					double vkp = v[k * n + p], vkq = v[k * n + q];
					v[k * n + p] = c * vkp - s * vkq;
					v[k * n + q] = s * vkp + c * vkq;
				}
			}
		}
	}
	for (int i = 0; i < n; i++)
		w[i] = a[i * n + i];
	/* Selection sort, descending, moving the columns of v along. */
	for (int i = 0; i < n; i++) {
		int best = i;
		for (int j = i + 1; j < n; j++)
			if (w[j] > w[best])
				best = j;
		if (best == i)
			continue;
		double t = w[i];
		w[i] = w[best];
		w[best] = t;
		for (int k = 0; k < n; k++) {
			t = v[k * n + i];
			v[k * n + i] = v[k * n + best];
			v[k * n + best] = t;
		}
	}
}

/* Solves the m x m system a x = b in place by Gaussian elimination with partial
 * pivoting; a pivot below tiny is taken as zero and its unknown set to 0. */
static void solve(double *a, double *b, int m, double tiny)
{
	for (int c = 0; c < m; c++) {
		int p = c;
		for (int r = c + 1; r < m; r++)
			if (fabs(a[r * m + c]) > fabs(a[p * m + c]))
				p = r;
		if (p != c) {
			for (int k = 0; k < m; k++) {
				double t = a[c * m + k];
				a[c * m + k] = a[p * m + k];
				a[p * m + k] = t;
			}
			double t = b[c];
			b[c] = b[p];
			b[p] = t;
		}
		if (fabs(a[c * m + c]) <= tiny)
			continue;
		for (int r = c + 1; r < m; r++) {
			double f = a[r * m + c] / a[c * m + c];
			for (int k = c; k < m; k++)
				a[r * m + k] -= f * a[c * m + k];
			b[r] -= f * b[c];
		}
	}
	for (int c = m - 1; c >= 0; c--) {
		if (fabs(a[c * m + c]) <= tiny) {
			b[c] = 0;
			continue;
		}
		double s = b[c];
		for (int k = c + 1; k < m; k++)
			s -= a[c * m + k] * b[k];
		b[c] = s / a[c * m + c];
	}
}

/* Everything one run needs: continuous copies, the band count, and scratch. */
struct run {
	const struct tex_problem *pb;
	struct mo_motion *sk;         /* continuous copy of the sketch */
	struct mo_motion **data;      /* continuous copies, frames first.. */
	size_t *first;                /* per take: 1 if frame 0 is a reference pose */
	int n_bands;
	int d;                        /* n_match + 1 */
	double *sk_bands;             /* [m][b][t] the sketch's matching bands */
	double **dbands;              /* per take: [j][b][f], j = matching..., target */
	double *cov, *w, *v, *mean, *nrm, *rhs;
};

static void channel_curve(const struct mo_motion *m, int ch, size_t first, double *x)
{
	for (size_t f = first; f < m->n_frames; f++)
		x[f - first] = mo_frame(m, f)[ch];
}

/* The pyramid of one channel (or -1: zeros) of motion m from frame first. */
static void bands_of(const struct mo_motion *m, int ch, size_t first, int nb, double *out,
		     double *x, double *scratch)
{
	size_t n = m->n_frames - first;
	if (ch < 0) {
		memset(out, 0, sizeof(double) * n * (size_t)nb);
		return;
	}
	channel_curve(m, ch, first, x);
	tex_pyramid(x, n, nb, out, scratch);
}

/* PCA of band b over data frames [lo, hi) of every take (hi clamped per take), then
 * the target's band value for sketch frames [t0, t1) into y_out[t]. */
static void pca_band(struct run *r, const struct tex_pca_options *po, int b, size_t lo,
		     size_t hi, size_t t0, size_t t1, double *y_out)
{
	int d = r->d, nm = d - 1;
	size_t n = r->sk->n_frames, cnt = 0;
	memset(r->mean, 0, sizeof(double) * (size_t)d);
	memset(r->cov, 0, sizeof(double) * (size_t)(d * d));
	for (int k = 0; k < r->pb->n_data; k++) {
		size_t nd = r->data[k]->n_frames - r->first[k];
		for (size_t f = lo; f < hi && f < nd; f++, cnt++)
			for (int j = 0; j < d; j++)
				r->mean[j] += r->dbands[k][((size_t)j * (size_t)r->n_bands + (size_t)b) * nd + f];
	}
	if (cnt == 0)
		cnt = 1;
	for (int j = 0; j < d; j++)
		r->mean[j] /= (double)cnt;
	for (int k = 0; k < r->pb->n_data; k++) {
		size_t nd = r->data[k]->n_frames - r->first[k];
		for (size_t f = lo; f < hi && f < nd; f++) {
			double x[64];
			for (int j = 0; j < d; j++)
				x[j] = r->dbands[k][((size_t)j * (size_t)r->n_bands + (size_t)b) * nd + f] - r->mean[j];
			for (int i = 0; i < d; i++)
				for (int j = i; j < d; j++)
					r->cov[i * d + j] += x[i] * x[j];
		}
	}
	for (int i = 0; i < d; i++) {
		for (int j = 0; j < i; j++)
			r->cov[i * d + j] = r->cov[j * d + i];
	}
	tex_sym_eigen(r->cov, d, r->w, r->v);
	for (size_t t = t0; t < t1; t++) {
		double y[64], a[64];
		for (int j = 0; j < nm; j++)
			y[j] = r->sk_bands[((size_t)j * (size_t)r->n_bands + (size_t)b) * n + t] - r->mean[j];
		if (po->coef == TEX_PCA_PROJECT) {
			for (int k = 0; k < nm; k++) {
				a[k] = 0;
				for (int j = 0; j < nm; j++)
					a[k] += r->v[j * d + k] * y[j];
			}
		} else {
			/* Normal equations of z~ a = y with the prior a_k ~ N(0, w_k) and the
			 * dropped direction's variance w_nm as the noise (probabilistic PCA):
			 * exact when the dropped variance is zero, and no blow-up when the
			 * truncated vectors are nearly dependent. */
			for (int i = 0; i < nm; i++) {
				a[i] = 0;
				for (int j = 0; j < nm; j++)
					a[i] += r->v[j * d + i] * y[j];
				for (int k = 0; k < nm; k++) {
					double s = 0;
					for (int j = 0; j < nm; j++)
						s += r->v[j * d + i] * r->v[j * d + k];
					r->nrm[i * nm + k] = s + (i == k ? fmax(r->w[nm], 0) / fmax(r->w[i], 1e-300) + 1e-12 : 0);
				}
			}
			solve(r->nrm, a, nm, 1e-12);
		}
		double out = r->mean[nm];
		for (int k = 0; k < nm; k++)
			out += a[k] * r->v[nm * d + k];
		y_out[t] = out;
	}
}

static int check_problem(const struct tex_problem *pb)
{
	const struct mo_motion *s = pb->sketch;
	if (!s || pb->n_data < 1 || !pb->data || !pb->map || !pb->role || pb->n_match < 1) {
		log_error("pca: need a sketch, at least one data take and a matching channel");
		return -EINVAL;
	}
	if (pb->n_match > 63) {
		log_error("pca: %d matching channels, at most 63", pb->n_match);
		return -EINVAL;
	}
	if (s->n_frames < 2) {
		log_error("pca: the sketch has %zu frames, need 2", s->n_frames);
		return -EINVAL;
	}
	for (int k = 0; k < pb->n_data; k++) {
		const struct mo_motion *dm = pb->data[k];
		if (dm->n_frames < 3) {
			log_error("pca: data take %d has %zu frames, need 3", k, dm->n_frames);
			return -EINVAL;
		}
		for (int c = 0; c < s->n_channels; c++) {
			bool need = pb->role[c] != TEX_UNTOUCHED;
			for (int j = 0; j < pb->n_match; j++)
				need |= pb->match[j] == c;
			if (need && (pb->map[k][c] < 0 || pb->map[k][c] >= dm->n_channels)) {
				int jt = mo_channel_joint(s, c);
				log_error("pca: sketch channel %s.%s has no channel in data take %d",
					  s->joints[jt].name,
					  mo_channel_name(s->joints[jt].channels[c - s->joints[jt].first_channel]),
					  k);
				return -EINVAL;
			}
		}
	}
	for (int j = 0; j < pb->n_match; j++)
		if (pb->match[j] < 0 || pb->match[j] >= s->n_channels) {
			log_error("pca: matching channel %d out of range", pb->match[j]);
			return -EINVAL;
		}
	return 0;
}

int tex_pca_run(const struct tex_problem *pb, const struct tex_options *o,
		const struct tex_pca_options *po_in, struct mo_motion **out)
{
	struct tex_pca_options po;
	if (po_in)
		po = *po_in;
	else
		tex_pca_options_default(&po);
	int err = check_problem(pb);
	if (err)
		return err;
	if (po.window < 0 || o->n_bands < 1 || o->n_bands > TEX_MAX_BANDS ||
	    o->texture_lo < 1 || o->texture_hi < o->texture_lo) {
		log_error("pca: bad options (window %d, bands %d, texture %d-%d)", po.window,
			  o->n_bands, o->texture_lo, o->texture_hi);
		return -EINVAL;
	}
	const struct mo_motion *s0 = pb->sketch;
	struct run r = { .pb = pb, .d = pb->n_match + 1 };
	size_t n = s0->n_frames, nmax = n;
	r.sk = mo_motion_clone(s0);
	tex_make_continuous(r.sk, 0);
	r.data = xcalloc((size_t)pb->n_data, sizeof(*r.data));
	r.first = xcalloc((size_t)pb->n_data, sizeof(*r.first));
	r.dbands = xcalloc((size_t)pb->n_data, sizeof(*r.dbands));
	r.n_bands = tex_band_count(n, o->n_bands);
	for (int k = 0; k < pb->n_data; k++) {
		r.first[k] = tex_has_reference_frame(pb->data[k]) ? 1 : 0;
		r.data[k] = mo_motion_clone(pb->data[k]);
		tex_make_continuous(r.data[k], r.first[k]);
		size_t nd = pb->data[k]->n_frames - r.first[k];
		int nb = tex_band_count(nd, o->n_bands);
		if (nb < r.n_bands)
			r.n_bands = nb;
		if (nd > nmax)
			nmax = nd;
	}
	int nb = r.n_bands, d = r.d, nm = pb->n_match;
	double *x = xmalloc(sizeof(double) * nmax), *scratch = xmalloc(sizeof(double) * 2 * nmax);
	double *tb = xmalloc(sizeof(double) * nmax * (size_t)nb);
	double *y = xmalloc(sizeof(double) * n);
	r.sk_bands = xmalloc(sizeof(double) * n * (size_t)nb * (size_t)nm);
	for (int j = 0; j < nm; j++)
		bands_of(r.sk, pb->match[j], 0, nb, r.sk_bands + (size_t)j * (size_t)nb * n, x, scratch);
	for (int k = 0; k < pb->n_data; k++) {
		size_t nd = pb->data[k]->n_frames - r.first[k];
		r.dbands[k] = xmalloc(sizeof(double) * nd * (size_t)nb * (size_t)d);
		for (int j = 0; j < nm; j++)
			bands_of(r.data[k], pb->map[k][pb->match[j]], r.first[k], nb,
				 r.dbands[k] + (size_t)j * (size_t)nb * nd, x, scratch);
	}
	r.cov = xmalloc(sizeof(double) * (size_t)(d * d));
	r.v = xmalloc(sizeof(double) * (size_t)(d * d));
	r.w = xmalloc(sizeof(double) * (size_t)d);
	r.mean = xmalloc(sizeof(double) * (size_t)d);
	r.nrm = xmalloc(sizeof(double) * (size_t)(nm * nm));

	struct mo_motion *res = mo_motion_clone(s0);
	for (int c = 0; c < s0->n_channels; c++) {
		enum tex_role role = pb->role[c];
		if (role == TEX_UNTOUCHED)
			continue;
		for (int k = 0; k < pb->n_data; k++) {
			size_t nd = pb->data[k]->n_frames - r.first[k];
			bands_of(r.data[k], pb->map[k][c], r.first[k], nb,
				 r.dbands[k] + (size_t)nm * (size_t)nb * nd, x, scratch);
		}
		int lo = 1, hi = nb;
		if (role == TEX_TEXTURED) {
			lo = o->texture_lo;
			hi = o->texture_hi < nb ? o->texture_hi : nb;
		}
		double *acc = tb;   /* the new value of channel c, frame by frame */
		if (role == TEX_TEXTURED) {
			/* The sketch less the bands being replaced. */
			channel_curve(r.sk, c, 0, x);
			tex_band_range(x, n, nb, lo, hi, y, scratch);
			for (size_t t = 0; t < n; t++)
				acc[t] = x[t] - (lo <= nb ? y[t] : 0);
		} else {
			memset(acc, 0, sizeof(double) * n);
		}
		for (int b = lo - 1; b < hi; b++) {
			if (po.window == 0) {
				pca_band(&r, &po, b, 0, (size_t)-1, 0, n, y);
			} else {
				for (size_t t = 0; t < n; t++) {
					size_t a0 = t > (size_t)po.window ? t - (size_t)po.window : 0;
					pca_band(&r, &po, b, a0, t + (size_t)po.window + 1, t, t + 1, y);
				}
			}
			for (size_t t = 0; t < n; t++)
				acc[t] += y[t];
		}
		bool wrap = tex_channel_is_rotation(s0, c) && tex_channel_is_wrapped(s0, c);
		if (wrap)
			tex_wrap180(acc, n, 1);
		for (size_t t = 0; t < n; t++)
			mo_frame(res, t)[c] = acc[t];
	}

	for (int k = 0; k < pb->n_data; k++) {
		mo_motion_destroy(r.data[k]);
		free(r.dbands[k]);
	}
	free(r.data);
	free(r.first);
	free(r.dbands);
	mo_motion_destroy(r.sk);
	free(r.sk_bands);
	free(r.cov);
	free(r.v);
	free(r.w);
	free(r.mean);
	free(r.nrm);
	free(x);
	free(scratch);
	free(tb);
	free(y);
	*out = res;
	return 0;
}
