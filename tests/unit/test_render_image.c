/* SPDX-License-Identifier: MIT */
/* test_render_image: determinism, sensor noise statistics, exposure drift, poses between
 * frames (across an Euler wrap) and motion blur. */
#include "render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/check.h"

static const uint8_t six[6] = {MO_XPOS, MO_YPOS, MO_ZPOS, MO_ZROT, MO_XROT, MO_YROT};

/* A bar of length 4 along the root's X; frames set by the caller. */
static struct mo_motion *bar_motion(size_t n_frames)
{
	struct mo_motion *m = mo_motion_create();
	double zero[3] = {0, 0, 0}, end[3] = {4, 0, 0};
	/* Names outside the body-part table: radius 0.15 x bone length (0.6 and 0.15). */
	int root = mo_motion_add_joint(m, "Rod", -1, zero, six, 6, false);

	mo_motion_add_joint(m, "RodTip", root, end, NULL, 0, false);
	mo_motion_add_joint(m, "RodTip_End", 1, (double[3]){1, 0, 0}, NULL, 0, true);
	mo_motion_set_frames(m, n_frames);
	m->frame_time = 1.0 / 30;
	return m;
}

static void camera(struct rnd_camera *cam, unsigned w, unsigned h)
{
	double eye[3] = {0, 0, 50}, target[3] = {0, 0, 0}, up[3] = {0, 1, 0};

	memset(cam, 0, sizeof(*cam));
	cam->proj = RND_ORTHO;
	cam->width = w;
	cam->height = h;
	cam->scale_px = 16;
	cam->cx = 0.5 * (w - 1);
	cam->cy = 0.5 * (h - 1);
	CHECK(rnd_camera_look_at(cam, eye, target, up) == 0);
}

static void render_once(const struct mo_motion *m, uint64_t seed, double noise, uint64_t key,
			enum rnd_texture tex, enum rnd_background bg, uint8_t *out)
{
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_camera cam;
	struct rnd_look look;
	struct mo_xform world[3];
	struct rnd_sample smp;
	struct rnd_exposure ex = {.gain = 1, .noise_sigma = noise, .frame_key = key};

	CHECK(rnd_body_create(m, 0, NULL, &body) == 0);
	rnd_look_default(&look);
	look.seed = seed;
	look.texture = tex;
	look.background = bg;
	look.bg_level = bg == RND_BG_FLAT ? 0 : 128;
	CHECK(rnd_renderer_create(body, &look, 96, 64, &r) == 0);
	camera(&cam, 96, 64);
	mo_fk(m, mo_frame(m, 0), world);
	smp = (struct rnd_sample){.world = world};
	rnd_render_image(r, &cam, &smp, 1, &ex, out);
	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
}

static void test_determinism(void)
{
	struct mo_motion *m = bar_motion(1);
	size_t n = 96 * 64;
	uint8_t *a = malloc(n), *b = malloc(n), *c = malloc(n), *d = malloc(n);
	size_t diff_seed = 0, diff_key = 0, body_px = 0;

	mo_frame(m, 0)[0] = -2.5;
	mo_frame(m, 0)[3] = 10;
	for (int t = RND_TEX_PLAIN; t <= RND_TEX_CHECKS; t++) {
		render_once(m, 7, 3.0, 5, (enum rnd_texture)t, RND_BG_TEXTURE, a);
		render_once(m, 7, 3.0, 5, (enum rnd_texture)t, RND_BG_TEXTURE, b);
		CHECK(memcmp(a, b, n) == 0);
	}
	render_once(m, 7, 3.0, 5, RND_TEX_NOISE, RND_BG_TEXTURE, a);
	render_once(m, 8, 3.0, 5, RND_TEX_NOISE, RND_BG_TEXTURE, c);
	render_once(m, 7, 3.0, 6, RND_TEX_NOISE, RND_BG_TEXTURE, d);
	for (size_t i = 0; i < n; i++) {
		diff_seed += a[i] != c[i];
		diff_key += a[i] != d[i];
	}
	/* Noise of sigma 3 changes most pixels; a different frame key (frame number)
	 * draws different noise. */
	CHECK(diff_seed > n / 2);
	CHECK(diff_key > n / 2);
	/* The texture has contrast on the limb: the body is not one flat value. */
	render_once(m, 7, 0, 5, RND_TEX_NOISE, RND_BG_FLAT, a);
	render_once(m, 7, 0, 5, RND_TEX_PLAIN, RND_BG_FLAT, b);
	{
		double s = 0, s2 = 0;

		for (size_t i = 0; i < n; i++)
			if (b[i] > 0) { /* the body, on a black background */
				s += a[i];
				s2 += (double)a[i] * a[i];
				body_px++;
			}
		CHECK(body_px > 100);
		/* Texture contrast 0.5 on albedo 0.38..0.78: standard deviation of several
		 * grey levels at least. */
		CHECK(sqrt(s2 / body_px - (s / body_px) * (s / body_px)) > 4);
	}
	mo_motion_destroy(m);
	free(a);
	free(b);
	free(c);
	free(d);
}

/* Noise on a flat 128 background: mean 0 and the requested standard deviation. */
static void test_noise_statistics(void)
{
	struct mo_motion *m = bar_motion(1);
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_camera cam;
	struct rnd_look look;
	struct mo_xform world[3];
	unsigned w = 320, h = 240;
	uint8_t *img = malloc((size_t)w * h);
	double s = 0, s2 = 0, cnt = 0, sigma = 6.0;

	mo_frame(m, 0)[1] = 1000; /* the bar far off screen */
	CHECK(rnd_body_create(m, 0, NULL, &body) == 0);
	rnd_look_default(&look);
	look.bg_level = 128;
	CHECK(rnd_renderer_create(body, &look, w, h, &r) == 0);
	camera(&cam, w, h);
	mo_fk(m, mo_frame(m, 0), world);
	{
		struct rnd_sample smp = {.world = world};
		struct rnd_exposure ex = {.gain = 1, .noise_sigma = sigma, .frame_key = 3};

		rnd_render_image(r, &cam, &smp, 1, &ex, img);
	}
	for (size_t i = 0; i < (size_t)w * h; i++) {
		double e = img[i] - 128.0;

		s += e;
		s2 += e * e;
		cnt++;
	}
	/* 76800 samples: the mean's standard error is 6/277 = 0.02; rounding adds 1/12 to
	 * the variance. 0.1 and 2% are over four standard errors. */
	CHECK_NEAR(s / cnt, 0, 0.1);
	CHECK_NEAR(sqrt(s2 / cnt - 1.0 / 12), sigma, 0.02 * sigma);
	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
	free(img);
}

static void test_exposure_gain(void)
{
	double lo = 10, hi = 0, prev = rnd_exposure_gain(3, 0.1, 0);

	CHECK(rnd_exposure_gain(3, 0, 1.7) == 1.0);
	for (double t = 0; t < 30; t += 1.0 / 30) {
		double g = rnd_exposure_gain(3, 0.1, t);

		lo = fmin(lo, g);
		hi = fmax(hi, g);
		/* Smooth: at most 2 pi A / 0.9 s per second, i.e. 0.024 per frame. */
		CHECK(fabs(g - prev) < 0.025);
		prev = g;
	}
	CHECK(lo >= 0.9 - 1e-12 && hi <= 1.1 + 1e-12);
	/* It does wander over half a minute. */
	CHECK(hi - lo > 0.08);
	CHECK(rnd_exposure_gain(3, 0.1, 2.0) == rnd_exposure_gain(3, 0.1, 2.0));
	CHECK(rnd_exposure_gain(3, 0.1, 2.0) != rnd_exposure_gain(4, 0.1, 2.0));
}

/* Between frames the pose turns the short way even when the Euler channel wraps from
 * 170 to -170 degrees (real files do this): half way is 180, not 0. */
static void test_pose_between_frames(void)
{
	struct mo_motion *m = bar_motion(2);
	struct mo_xform world[3], scratch[3];

	mo_frame(m, 0)[3] = 170;
	mo_frame(m, 1)[3] = -170;
	mo_frame(m, 1)[0] = 2;
	rnd_pose_at(m, 0.5, world, scratch);
	/* Hand at R_z(180) (4, 0, 0) + (1, 0, 0) = (-3, 0, 0). */
	CHECK_NEAR(world[1].t[0], -3, 1e-9);
	CHECK_NEAR(world[1].t[1], 0, 1e-9);
	/* A quarter of the way: 175 degrees. */
	rnd_pose_at(m, 0.25, world, scratch);
	CHECK_NEAR(world[1].t[0], 0.5 + 4 * cos(175 * M_PI / 180), 1e-9);
	CHECK_NEAR(world[1].t[1], 4 * sin(175 * M_PI / 180), 1e-9);
	/* Whole frames are exact FK; outside the clip it clamps. */
	rnd_pose_at(m, 1.0, world, scratch);
	CHECK_NEAR(world[1].t[0], 2 + 4 * cos(-170 * M_PI / 180), 1e-12);
	rnd_pose_at(m, 7.5, world, scratch);
	CHECK_NEAR(world[1].t[0], 2 + 4 * cos(-170 * M_PI / 180), 1e-12);
	mo_motion_destroy(m);
}

/* A bar moving 4 units (64 px) sideways per frame, blurred over the whole frame time:
 * the blurred image's coverage is centred where the bar is at the frame time and
 * spread over its travel. */
static void test_motion_blur(void)
{
	struct mo_motion *m = bar_motion(3);
	struct rnd_body *body;
	struct rnd_renderer *r;
	struct rnd_camera cam;
	struct rnd_look look;
	enum { N = 16 };
	struct mo_xform worlds[N][3], scratch[3], centre[3];
	struct rnd_sample smp[N];
	struct rnd_exposure ex = {.gain = 1};
	unsigned w = 320, h = 80;
	uint8_t *img = malloc((size_t)w * h), *sharp = malloc((size_t)w * h);
	double cov_b = 0, mom_b = 0, cov_s = 0, mom_s = 0, spread_b = 0, spread_s = 0;

	for (int f = 0; f < 3; f++) {
		mo_frame(m, (size_t)f)[0] = -6 + 4.0 * f;
	}
	CHECK(rnd_body_create(m, 0, NULL, &body) == 0);
	rnd_look_default(&look);
	look.texture = RND_TEX_PLAIN;
	look.ambient = 1;
	look.bg_level = 0;
	CHECK(rnd_renderer_create(body, &look, w, h, &r) == 0);
	camera(&cam, w, h);
	for (int k = 0; k < N; k++) {
		rnd_pose_at(m, 1.0 + ((k + 0.5) / N - 0.5), worlds[k], scratch);
		smp[k] = (struct rnd_sample){.world = worlds[k]};
	}
	rnd_render_image(r, &cam, smp, N, &ex, img);
	mo_fk(m, mo_frame(m, 1), centre);
	smp[0].world = centre;
	rnd_render_image(r, &cam, smp, 1, &ex, sharp);
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			double b = img[y * w + x], s = sharp[y * w + x];

			cov_b += b;
			mom_b += b * x;
			cov_s += s;
			mom_s += s * x;
		}
	for (unsigned y = 0; y < h; y++)
		for (unsigned x = 0; x < w; x++) {
			spread_b += img[y * w + x] * pow(x - mom_b / cov_b, 2);
			spread_s += sharp[y * w + x] * pow(x - mom_s / cov_s, 2);
		}
	/* Same light in total (blur moves it, rounding of partial pixels aside: 1%). */
	CHECK_NEAR(cov_b, cov_s, 0.01 * cov_s);
	/* Centred on the frame-time pose: symmetric samples, 0.2 px. */
	CHECK_NEAR(mom_b / cov_b, mom_s / cov_s, 0.2);
	/* Travel 64 px spread uniformly adds 64^2/12 = 341 px^2 of variance; the 16
	 * discrete samples give 64^2 (1 - 1/256)/12, within 1%; allow 5% for rounding. */
	CHECK_NEAR(spread_b / cov_b - spread_s / cov_s, 64.0 * 64.0 / 12, 0.05 * 341);
	rnd_renderer_destroy(r);
	rnd_body_destroy(body);
	mo_motion_destroy(m);
	free(img);
	free(sharp);
}

int main(void)
{
	test_determinism();
	test_noise_statistics();
	test_exposure_gain();
	test_pose_between_frames();
	test_motion_blur();
	return 0;
}
