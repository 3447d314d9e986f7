/* SPDX-License-Identifier: MIT */
/* affine_bench: accuracy and time per 640x480 pair of trk_affine against OpenCV's findTransformECC
 * (MOTION_AFFINE) and pyramidal LK + estimateAffine2D, on the same frame pairs in the same run.
 *
 * Pairs with truth: a real frame and the same frame moved by a random affine map (shift up to
 * +-6 px, rotation +-3 degrees, scale +-3 %, shear +-1 %), resampled bicubically and rounded
 * to 8 bits. Error: mean distance over the frame's four corners between the true and the
 * recovered map. Real pairs (frame i, i+1) have no truth; for them the bench reports how far
 * apart the methods put the frame's corners, and the time. Every method starts at identity.
 * Time is the best of --reps runs per pair, in thread CPU time, one thread for everyone
 * (--cv-threads 0 lets OpenCV choose, and then wall time is measured).
 *
 * Usage: affine_bench [--frames N] [--warps N] [--reps N] [--cv-threads N] [-v] [CLIP.y4m[.xz] ...]
 * Default clips: the 640x480 gray treadmill and taiji clips in ../shared/data/video (MOCAP_DATA). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "capture/capture.h"
#include "common/file.h"
#include "common/xalloc.h"
#include "tracker/tracker.h"
#include "tracker/trk_cv.h"

enum { OURS, OURS_ROBUST, ECC, LK, N_METHODS };
static const char *const method_name[N_METHODS] = { "trk_affine", "trk_affine robust k=20",
						    "ECC (OpenCV)", "PyrLK+estimateAffine2D" };
#define ROBUST_K 20.0 /* gray levels: above what inliers show at strong edges */

/* Thread CPU time when everything runs on this thread (the machine is shared, and CPU time
 * is what another process's load disturbs least); wall time when OpenCV may use threads. */
static clockid_t clock_id = CLOCK_THREAD_CPUTIME_ID;

static double now_s(void)
{
	struct timespec ts;

	clock_gettime(clock_id, &ts);
	return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static unsigned long long rng_state = 0x2545f4914f6cdd1dULL;
static double uniform(double lo, double hi)
{
	rng_state ^= rng_state >> 12;
	rng_state ^= rng_state << 25;
	rng_state ^= rng_state >> 27;
	return lo + (hi - lo) * ((rng_state * 2685821657736338717ULL) >> 11) * 0x1.0p-53;
}

/* ---- clips ----------------------------------------------------------------------------- */

struct clip {
	char name[256];
	uint8_t *data;
	unsigned width, height;
	const uint8_t **luma; /* every frame's luma plane, into data */
	size_t n_frames, cap;
};

static int collect_frame(void *ctx, const struct cap_y4m_header *hdr, const uint8_t *planes,
			 int64_t ts_ns, bool has_ts)
{
	struct clip *c = ctx;

	(void)ts_ns, (void)has_ts;
	c->width = hdr->width;
	c->height = hdr->height;
	if (c->n_frames == c->cap) {
		c->cap = c->cap ? 2 * c->cap : 64;
		c->luma = xreallocarray(c->luma, c->cap, sizeof(*c->luma));
	}
	c->luma[c->n_frames++] = planes;
	return 0;
}

/* Reads a .y4m, or a .y4m.xz through `xz -dc`, and indexes its frames with capture's parser. */
static int load_clip(const char *path, struct clip *c)
{
	size_t len = 0, n = strlen(path);
	char err[256] = "";

	memset(c, 0, sizeof(*c));
	snprintf(c->name, sizeof(c->name), "%s", strrchr(path, '/') ? strrchr(path, '/') + 1 : path);
	if (n > 3 && strcmp(path + n - 3, ".xz") == 0) {
		char cmd[4200];
		size_t cap = 1 << 24, got;
		FILE *p;

		snprintf(cmd, sizeof(cmd), "xz -dc '%s'", path);
		p = popen(cmd, "r");
		if (!p)
			return -errno;
		c->data = xmalloc(cap);
		while ((got = fread(c->data + len, 1, cap - len, p)) > 0) {
			len += got;
			if (len == cap) {
				cap *= 2;
				c->data = xreallocarray(c->data, cap, 1);
			}
		}
		if (pclose(p) != 0 || len == 0) {
			fprintf(stderr, "affine_bench: xz -dc %s failed\n", path);
			return -EIO;
		}
	} else if (file_read_all(path, &c->data, &len) < 0) {
		return -EIO;
	}
	if (cap_y4m_scan(c->data, len, collect_frame, c, err, sizeof(err)) < 2) {
		fprintf(stderr, "affine_bench: %s: %s (need at least 2 frames)\n", path, err);
		return -EINVAL;
	}
	return 0;
}

/* ---- synthetic pairs -------------------------------------------------------------------- */

static double cubic(double t)
{
	t = fabs(t);
	if (t < 1)
		return (1.5 * t - 2.5) * t * t + 1;
	if (t < 2)
		return ((-0.5 * t + 2.5) * t - 4) * t + 2;
	return 0;
}

/* out(y) = in(W^-1(y)) by Keys bicubic interpolation, so in(x) = out(W(x)). */
static void warp_true(const uint8_t *in, unsigned w, unsigned h, const double phi[6], uint8_t *out)
{
	double a = 1 + phi[0], b = phi[1], c = phi[2], d = 1 + phi[3], det = a * d - b * c;

	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			double u = x - phi[4], v = y - phi[5];
			double sx = (d * u - b * v) / det, sy = (-c * u + a * v) / det;
			int ix = (int)floor(sx), iy = (int)floor(sy);
			double s = 0;

			for (int j = -1; j <= 2; j++) {
				int yy = iy + j < 0 ? 0 : iy + j >= (int)h ? (int)h - 1 : iy + j;
				double wy = cubic(sy - (iy + j));

				for (int i = -1; i <= 2; i++) {
					int xx = ix + i < 0 ? 0 : ix + i >= (int)w ? (int)w - 1 : ix + i;

					s += in[(size_t)yy * w + xx] * wy * cubic(sx - (ix + i));
				}
			}
			out[(size_t)y * w + x] = (uint8_t)(s < 0 ? 0 : s > 255 ? 255 : lround(s));
		}
}

static void random_warp(double phi[6])
{
	double rot = uniform(-3, 3) * M_PI / 180, sc = 1 + uniform(-0.03, 0.03);
	double sh = uniform(-0.01, 0.01), an = uniform(-0.01, 0.01);

	phi[0] = sc * cos(rot) * (1 + an) - 1;
	phi[1] = -sc * sin(rot) + sh;
	phi[2] = sc * sin(rot);
	phi[3] = sc * cos(rot) * (1 - an) - 1;
	/* The frame's centre moves by up to 6 px in each direction. */
	double cx = 319.5, cy = 239.5, tx = uniform(-6, 6), ty = uniform(-6, 6);
	phi[4] = tx - (phi[0] * cx + phi[1] * cy);
	phi[5] = ty - (phi[2] * cx + phi[3] * cy);
}

static double mean_corner_error(const double a[6], const double b[6], unsigned w, unsigned h)
{
	double sum = 0;

	for (int c = 0; c < 4; c++) {
		double x = (c & 1) ? w - 1.0 : 0, y = (c & 2) ? h - 1.0 : 0;
		double dx = (a[0] - b[0]) * x + (a[1] - b[1]) * y + (a[4] - b[4]);
		double dy = (a[2] - b[2]) * x + (a[3] - b[3]) * y + (a[5] - b[5]);

		sum += sqrt(dx * dx + dy * dy);
	}
	return sum / 4;
}

/* RMS of I(W(x), t+1) - I(x, t) over the pixels whose W(x) falls inside frame t+1: how well
 * an estimate explains a real pair, whatever method made it. */
static struct trk_image img0, img1, warped;
static double photometric_rms(const struct frame *f0, const struct frame *f1, const double phi[6],
			      double *inlier_fraction)
{
	struct trk_affine_map map;
	double sq = 0;
	size_t n = 0, close = 0;

	if (img0.width != f0->width || img0.height != f0->height) {
		trk_image_destroy(&img0);
		trk_image_destroy(&img1);
		trk_image_destroy(&warped);
		trk_image_create(&img0, f0->width, f0->height);
		trk_image_create(&img1, f0->width, f0->height);
		trk_image_create(&warped, f0->width, f0->height);
	}
	trk_image_from_luma(&img0, f0->luma, f0->stride);
	trk_image_from_luma(&img1, f1->luma, f1->stride);
	trk_affine_phi_to_map(phi, &map);
	trk_warp_affine(&img1, &map, &warped, NAN);
	for (unsigned y = 0; y < warped.height; y++)
		for (unsigned x = 0; x < warped.width; x++) {
			float v = warped.data[y * warped.stride + x];

			if (isnan(v))
				continue;
			double e = v - img0.data[y * img0.stride + x];
			sq += e * e;
			close += fabs(e) <= 5;
			n++;
		}
	*inlier_fraction = n ? (double)close / n : NAN;
	return n ? sqrt(sq / n) : NAN;
}

/* ---- methods ---------------------------------------------------------------------------- */

struct tally {
	double *err;          /* per pair with truth */
	double *time;         /* per pair, seconds (best of reps) */
	size_t n_err, n_time;
	unsigned failed;      /* returned an error, or not converged (ours) */
	double track_only;    /* ours: time of trk_affine_track alone, summed */
};

static struct trk_affine *tracker, *tracker_robust;
static int verbose_global;

/* Runs one method on (f0, f1) reps times; phi gets the estimate. Returns 0 or negative. */
static int run_method(int method, const struct frame *f0, const struct frame *f1, int reps,
		      double phi[6], double *best_s, double *track_s, int *not_converged)
{
	static struct trk_affine_result last;

	int err = 0;

	*best_s = *track_s = 1e30;
	*not_converged = 0;
	for (int r = 0; r < reps; r++) {
		struct trk_affine_result res;
		double t0 = now_s(), t1 = 0;

		memset(phi, 0, 6 * sizeof(double));
		struct trk_affine *trk = method == OURS ? tracker : tracker_robust;

		switch (method) {
		case OURS:
		case OURS_ROBUST:
			err = trk_affine_set_template(trk, f0, NULL, 0);
			t1 = now_s();
			if (err == 0)
				err = trk_affine_track(trk, f1, phi, &res);
			*not_converged = err == 0 && res.status != TRK_CONVERGED;
			last = res;
			break;
		case ECC:
			err = trk_cv_ecc_affine(f0, f1, NULL, 0, 50, 0.001, 5, phi);
			break;
		case LK:
			err = trk_cv_lk_affine(f0, f1, 500, 4, phi, NULL);
			break;
		}
		double t2 = now_s();

		*best_s = t2 - t0 < *best_s ? t2 - t0 : *best_s;
		if (method == OURS || method == OURS_ROBUST)
			*track_s = t2 - t1 < *track_s ? t2 - t1 : *track_s;
		if (err < 0)
			return err;
	}
	if ((method == OURS || method == OURS_ROBUST) && verbose_global)
		printf("  [%s, %u iterations, %u at level 0, last step %.4f px]\n", trk_status_name(last.status),
		       last.iterations, last.finest_iterations, last.last_step_px);
	return 0;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return x < y ? -1 : x > y;
}

static double percentile(double *v, size_t n, double p)
{
	if (n == 0)
		return NAN;
	qsort(v, n, sizeof(*v), cmp_double);
	size_t i = (size_t)(p * (n - 1) + 0.5);
	return v[i];
}

static double mean(const double *v, size_t n)
{
	double s = 0;

	for (size_t i = 0; i < n; i++)
		s += v[i];
	return n ? s / n : NAN;
}

int main(int argc, char **argv)
{
	unsigned frames_per_clip = 6, warps_per_frame = 4;
	int reps = 3, cv_threads = 1, n_paths = 0, verbose = 0;
	const char *paths[16];
	char defaults[2][4096];

	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--frames") && i + 1 < argc)
			frames_per_clip = (unsigned)atoi(argv[++i]);
		else if (!strcmp(argv[i], "--warps") && i + 1 < argc)
			warps_per_frame = (unsigned)atoi(argv[++i]);
		else if (!strcmp(argv[i], "--reps") && i + 1 < argc)
			reps = atoi(argv[++i]);
		else if (!strcmp(argv[i], "--cv-threads") && i + 1 < argc)
			cv_threads = atoi(argv[++i]);
		else if (!strcmp(argv[i], "-v"))
			verbose = verbose_global = 1;
		else if (argv[i][0] == '-') {
			fprintf(stderr, "usage: affine_bench [--frames N] [--warps N] [--reps N] "
					"[--cv-threads N] [-v] [CLIP.y4m[.xz] ...]\n");
			return 2;
		} else if (n_paths < 16)
			paths[n_paths++] = argv[i];
	}
	if (n_paths == 0) {
		const char *data = getenv("MOCAP_DATA") ? getenv("MOCAP_DATA") : "../shared/data";

		snprintf(defaults[0], sizeof(defaults[0]), "%s/video/treadmill_teenage-hooligan_640x480_gray.y4m.xz", data);
		snprintf(defaults[1], sizeof(defaults[1]), "%s/video/taiji_640x480_gray.y4m.xz", data);
		paths[0] = defaults[0];
		paths[1] = defaults[1];
		n_paths = 2;
	}
	if (reps < 1)
		reps = 1;

	int have_cv = trk_cv_version() != NULL;
	int n_methods = have_cv ? N_METHODS : OURS_ROBUST + 1;
	if (cv_threads != 1)
		clock_id = CLOCK_MONOTONIC;
	printf("time: %s\n", cv_threads != 1 ? "wall clock" : "CPU time of this thread");
	if (have_cv) {
		trk_cv_set_threads(cv_threads);
		printf("OpenCV %s, %s\n", trk_cv_version(),
		       cv_threads == 1 ? "one thread" : "its own thread count");
	} else {
		printf("OpenCV: not built in (WITH_OPENCV=no, or pkg-config found no opencv4): "
		       "only trk_affine is measured\n");
	}

	struct tally tally[N_METHODS];
	size_t max_pairs = (size_t)n_paths * frames_per_clip * (warps_per_frame + 1);
	for (int m = 0; m < N_METHODS; m++) {
		memset(&tally[m], 0, sizeof(tally[m]));
		tally[m].err = xcalloc(max_pairs, sizeof(double));
		tally[m].time = xcalloc(max_pairs, sizeof(double));
	}
	double rms_real[N_METHODS + 1] = { 0 }, in_real[N_METHODS + 1] = { 0 }; /* last: identity */
	size_t n_real = 0;
	double *agree_ecc = xcalloc(max_pairs, sizeof(double)), *agree_lk = xcalloc(max_pairs, sizeof(double));
	size_t n_agree_ecc = 0, n_agree_lk = 0;
	unsigned width = 0, height = 0;
	uint8_t *moved = NULL;

	for (int p = 0; p < n_paths; p++) {
		struct clip c;

		if (load_clip(paths[p], &c) < 0)
			return 1;
		if (!tracker || c.width != width || c.height != height) {
			struct trk_affine_config cfg = { .width = c.width, .height = c.height };

			trk_affine_destroy(tracker);
			trk_affine_destroy(tracker_robust);
			if (trk_affine_create(&cfg, &tracker) < 0)
				return 1;
			cfg.robust_k = ROBUST_K;
			if (trk_affine_create(&cfg, &tracker_robust) < 0)
				return 1;
			width = c.width;
			height = c.height;
			free(moved);
			moved = xmalloc((size_t)width * height);
		}
		printf("%s: %ux%u, %zu frames; %u frames x (%u warps + the real next frame)\n", c.name,
		       c.width, c.height, c.n_frames, frames_per_clip, warps_per_frame);
		for (unsigned k = 0; k < frames_per_clip; k++) {
			size_t fi = (c.n_frames - 1) * (k + 0.5) / frames_per_clip;
			struct frame f0 = { .luma = c.luma[fi], .width = width, .height = height, .stride = width };

			for (unsigned wi = 0; wi <= warps_per_frame; wi++) {
				double truth[6], est[N_METHODS][6];
				int ok[N_METHODS];
				struct frame f1 = f0;

				if (wi < warps_per_frame) {
					random_warp(truth);
					warp_true(f0.luma, width, height, truth, moved);
					f1.luma = moved;
				} else {
					f1.luma = c.luma[fi + 1]; /* real motion, no truth */
				}
				for (int m = 0; m < n_methods; m++) {
					double t, t_track;
					int nc;
					int err = run_method(m, &f0, &f1, reps, est[m], &t, &t_track, &nc);
					struct tally *tl = &tally[m];

					ok[m] = err == 0;
					if (err < 0 || nc)
						tl->failed++;
					tl->time[tl->n_time++] = t;
					if (m == OURS || m == OURS_ROBUST)
						tl->track_only += t_track;
					if (wi < warps_per_frame)
						tl->err[tl->n_err++] = err < 0 ? INFINITY : mean_corner_error(est[m], truth, width, height);
					if (verbose)
						printf("  frame %zu %s %-24s %s%s %7.2f ms  phi %+.4f %+.4f %+.4f %+.4f %+.3f %+.3f  err %.4f\n",
						       fi, wi < warps_per_frame ? "warp" : "next", method_name[m],
						       err < 0 ? "error" : "ok", nc ? " (not converged)" : "", 1e3 * t,
						       est[m][0], est[m][1], est[m][2], est[m][3], est[m][4], est[m][5],
						       wi < warps_per_frame ? tl->err[tl->n_err - 1] : NAN);
				}
				if (wi == warps_per_frame) {
					double zero[6] = { 0 }, frac;

					rms_real[N_METHODS] += photometric_rms(&f0, &f1, zero, &frac);
					in_real[N_METHODS] += frac;
					for (int m = 0; m < n_methods; m++) {
						rms_real[m] += ok[m] ? photometric_rms(&f0, &f1, est[m], &frac) : NAN;
						in_real[m] += ok[m] ? frac : NAN;
					}
					n_real++;
				}
				if (wi == warps_per_frame && have_cv) {
					if (ok[OURS] && ok[ECC])
						agree_ecc[n_agree_ecc++] = mean_corner_error(est[OURS], est[ECC], width, height);
					if (ok[OURS] && ok[LK])
						agree_lk[n_agree_lk++] = mean_corner_error(est[OURS], est[LK], width, height);
				}
			}
		}
		free(c.data);
		free(c.luma);
	}

	printf("\n%-24s %7s %9s %9s %9s %9s %6s %9s %9s\n", "method", "pairs", "mean err", "median",
	       "p95", "max", "fail", "ms/pair", "median");
	for (int m = 0; m < n_methods; m++) {
		struct tally *tl = &tally[m];
		double me = mean(tl->err, tl->n_err), mt = mean(tl->time, tl->n_time);
		double med = percentile(tl->err, tl->n_err, 0.5), p95 = percentile(tl->err, tl->n_err, 0.95);
		double mx = percentile(tl->err, tl->n_err, 1.0);

		printf("%-24s %7zu %9.5f %9.5f %9.5f %9.5f %6u %9.2f %9.2f\n", method_name[m], tl->n_err, me, med,
		       p95, mx, tl->failed, 1e3 * mt, 1e3 * percentile(tl->time, tl->n_time, 0.5));
	}
	printf("(errors: mean corner distance to the true map, px, over %zu synthetic pairs; "
	       "time over all %zu pairs incl. real ones; fail: error or not converged)\n",
	       tally[OURS].n_err, tally[OURS].n_time);
	printf("trk_affine track only (template pyramid and B^T B already made): %.2f ms/pair, "
	       "robust: %.2f ms/pair\n", 1e3 * tally[OURS].track_only / tally[OURS].n_time,
	       1e3 * tally[OURS_ROBUST].track_only / tally[OURS_ROBUST].n_time);
	if (have_cv) {
		double t_ours = mean(tally[OURS].time, tally[OURS].n_time);
		printf("speed-up over ECC: %.1fx (mean time per pair); over PyrLK: %.1fx\n",
		       mean(tally[ECC].time, tally[ECC].n_time) / t_ours,
		       mean(tally[LK].time, tally[LK].n_time) / t_ours);
		printf("real pairs (no truth), distance between the estimates: ours-ECC mean %.4f px "
		       "(max %.4f), ours-LK mean %.4f px (max %.4f)\n",
		       mean(agree_ecc, n_agree_ecc), percentile(agree_ecc, n_agree_ecc, 1.0),
		       mean(agree_lk, n_agree_lk), percentile(agree_lk, n_agree_lk, 1.0));
	}
	printf("real pairs, e = I(W(x), t+1) - I(x, t) over the overlap (no truth: how well each estimate "
	       "explains the pair):\n  %-24s rms e %.3f, |e| <= 5 for %.1f %% of pixels\n", "identity",
	       rms_real[N_METHODS] / n_real, 100 * in_real[N_METHODS] / n_real);
	for (int m = 0; m < n_methods; m++)
		printf("  %-24s rms e %.3f, |e| <= 5 for %.1f %% of pixels\n", method_name[m],
		       rms_real[m] / n_real, 100 * in_real[m] / n_real);
	trk_image_destroy(&img0);
	trk_image_destroy(&img1);
	trk_image_destroy(&warped);
	trk_affine_destroy(tracker);
	trk_affine_destroy(tracker_robust);
	for (int m = 0; m < N_METHODS; m++) {
		free(tally[m].err);
		free(tally[m].time);
	}
	free(agree_ecc);
	free(agree_lk);
	free(moved);
	return 0;
}
