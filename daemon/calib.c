/* SPDX-License-Identifier: MIT */
/* calib: the calibrate step as far as the tracker supports it today. `calibrate` (idle)
 * collects empty-scene frames into a background model, per pixel the mean and standard
 * deviation of the luma, stored under <takes>/.calibration/ and linked into every later
 * take; the body stage of later takes reads it back as the tracker's background
 * (body_background=auto|calibration, stage_chain.c). With a truth or camera file the
 * tracker starts from the configured pose and the calibration pose is not taken; without one
 * (body_init only) the body stage fits the camera to the dancer standing in body_init's
 * first pose at each take's start, seen against this model. The answer says which.
 *
 * The tracking thread does the per-frame part (sums into buffers made when the command
 * came, no allocation, no waiting); the main thread writes the files once it is done. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "common/atomic_file.h"
#include "common/log.h"
#include "common/xalloc.h"

enum { CALIB_COLLECTING = 1, CALIB_DONE };

struct calib {
	atomic_int state;
	unsigned width, height;   /* set by the first frame */
	unsigned target, count;
	uint32_t *sum;
	uint64_t *sq;
	int64_t t0;
};

int calib_begin(struct daemon *d, char *why, size_t why_len)
{
	struct calib *c;
	size_t n = (size_t)d->cfg.max_width * d->cfg.max_height;

	if (d->take) {
		snprintf(why, why_len, "busy: take %s is recording (calibrate before a take, on an empty scene)",
			 d->take->name);
		return -EBUSY;
	}
	if (atomic_load(&d->calib)) {
		snprintf(why, why_len, "busy: a calibration is collecting frames");
		return -EBUSY;
	}
	if (!atomic_load(&d->source_ok)) {
		snprintf(why, why_len, "no frames: the source is not open");
		return -ENODEV;
	}
	c = xcalloc(1, sizeof(*c));
	c->target = d->cfg.calibrate_frames;
	c->sum = xcalloc(n, sizeof(*c->sum));
	c->sq = xcalloc(n, sizeof(*c->sq));
	c->t0 = now_ns();
	atomic_store(&c->state, CALIB_COLLECTING);
	atomic_store(&d->calib, c);
	return 0;
}

void calib_frame(struct daemon *d, const struct frame *f)
{
	struct calib *c = atomic_load(&d->calib);

	if (!c || atomic_load(&c->state) != CALIB_COLLECTING)
		return;
	if (!c->count)
		c->width = f->width, c->height = f->height;
	if (f->width != c->width || f->height != c->height || (f->flags & FRAME_GAP && c->count))
		return;  /* a frame of another size or after a gap is not the same scene */
	for (unsigned y = 0; y < f->height; y++) {
		const uint8_t *row = f->luma + (size_t)y * f->stride;
		uint32_t *s = c->sum + (size_t)y * f->width;
		uint64_t *q = c->sq + (size_t)y * f->width;

		for (unsigned x = 0; x < f->width; x++) {
			s[x] += row[x];
			q[x] += (uint32_t)row[x] * row[x];
		}
	}
	if (++c->count >= c->target)
		atomic_store(&c->state, CALIB_DONE);  /* the last touch of c by this thread */
}

static int write_pgm(const char *path, const uint8_t *px, unsigned w, unsigned h)
{
	struct atomic_file af;
	int err = atomic_file_open(&af, path);

	if (err)
		return err;
	fprintf(af.fp, "P5\n%u %u\n255\n", w, h);
	if (fwrite(px, 1, (size_t)w * h, af.fp) != (size_t)w * h) {
		atomic_file_abort(&af);
		return -EIO;
	}
	return atomic_file_commit(&af);
}

static int cmp_u8(const void *a, const void *b)
{
	return (int)*(const uint8_t *)a - (int)*(const uint8_t *)b;
}

/* The background model's files; fills d->calib_json. Returns 0 or a negative errno. */
static int calib_write(struct daemon *d, struct calib *c)
{
	size_t n = (size_t)c->width * c->height;
	uint8_t *mean = xmalloc(n), *sd = xmalloc(n), *sorted = xmalloc(n);
	char dir[1100], path[1200];
	int err;

	for (size_t i = 0; i < n; i++) {
		double m = (double)c->sum[i] / c->count;
		double v = (double)c->sq[i] / c->count - m * m;
		double s = v > 0 ? sqrt(v) : 0;

		mean[i] = (uint8_t)lround(m);
		/* Four steps per gray level: sensor noise is one or two levels. */
		sd[i] = (uint8_t)(s * 4 > 255 ? 255 : lround(s * 4));
	}
	memcpy(sorted, sd, n);
	qsort(sorted, n, 1, cmp_u8);
	double sd_median = sorted[n / 2] / 4.0, sd_p99 = sorted[n * 99 / 100] / 4.0;
	snprintf(dir, sizeof(dir), "%s/.calibration", d->cfg.takes);
	if (mkdir(dir, 0750) && errno != EEXIST) {
		err = -errno;
		goto done;
	}
	snprintf(path, sizeof(path), "%s/background.pgm", dir);
	if ((err = write_pgm(path, mean, c->width, c->height)))
		goto done;
	snprintf(path, sizeof(path), "%s/background-sd.pgm", dir);
	if ((err = write_pgm(path, sd, c->width, c->height)))
		goto done;
	pthread_mutex_lock(&d->mu);
	snprintf(d->calib_json, sizeof(d->calib_json),
		 "{\"background\": {\"frames\": %u, \"width\": %u, \"height\": %u, \"ms\": %.0f, "
		 "\"sd_median\": %.2f, \"sd_p99\": %.2f, \"files\": \"background.pgm, background-sd.pgm "
		 "(sd x 4)\", \"used_by_tracker\": true}, \"pose\": \"%s\"}",
		 c->count, c->width, c->height, (double)(now_ns() - c->t0) * 1e-6, sd_median, sd_p99,
		 d->have_model && !d->model.camera
		 ? "taken at each take's start: the camera fitted to the dancer in body_init's first pose"
		 : "not taken: the tracker starts from the configured pose (truth or camera file)");
	pthread_mutex_unlock(&d->mu);
	snprintf(path, sizeof(path), "%s/calibration.json", dir);
	struct atomic_file af;
	if (!(err = atomic_file_open(&af, path))) {
		fprintf(af.fp, "%s\n", d->calib_json);
		err = atomic_file_commit(&af);
	}
	log_info("calibrate: background model from %u frames (%ux%u, noise sd median %.2f, p99 %.2f "
		 "gray levels) -> %s", c->count, c->width, c->height, sd_median, sd_p99, dir);
done:
	if (err)
		log_error("calibrate: writing the background model in %s: %s", dir, strerror(-err));
	free(mean);
	free(sd);
	free(sorted);
	return err;
}

void calib_poll(struct daemon *d)
{
	struct calib *c = atomic_load(&d->calib);

	if (!c || atomic_load(&c->state) != CALIB_DONE)
		return;
	int err = calib_write(d, c);
	if (err) {
		pthread_mutex_lock(&d->mu);
		snprintf(d->calib_json, sizeof(d->calib_json), "{\"error\": \"writing the background "
			 "model: %s\"}", strerror(-err));
		pthread_mutex_unlock(&d->mu);
	}
	atomic_store(&d->calib, NULL);
	free(c->sum);
	free(c->sq);
	free(c);
}

void calib_status(struct daemon *d, char *buf, size_t len)
{
	struct calib *c = atomic_load(&d->calib);

	if (c)
		snprintf(buf, len, "{\"state\":\"collecting\",\"frames\":%u,\"of\":%u}", c->count, c->target);
	else if (d->calib_json[0])
		snprintf(buf, len, "{\"state\":\"%s\"}", strstr(d->calib_json, "\"error\"") ? "failed" : "done");
	else
		snprintf(buf, len, "null");
}

void calib_link_into(struct daemon *d, const char *take_dir)
{
	char from[1200], to[2200];

	snprintf(from, sizeof(from), "%s/.calibration/background.pgm", d->cfg.takes);
	snprintf(to, sizeof(to), "%s/background.pgm", take_dir);
	if (access(from, R_OK) == 0 && link(from, to))
		log_warn("%s: cannot link the background model: %s", to, strerror(errno));
}
