/* SPDX-License-Identifier: MIT */
/* render_bench: frames per second of the software renderer on a 31-joint CMU rig,
 * textured, one core, at 640x480 and 320x240 (images, label maps, 4-sample blur),
 * timed in thread CPU time so a busy machine does not skew it.
 * Usage: render_bench [FILE.bvh] (default: ../shared/data/bvh/cmu_07_01_walk.bvh). */
#include "render/render.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

/* CPU time of this thread: frames per core-second, whatever else the machine runs. */
static double now_s(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
	return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

struct setup {
	const struct mo_motion *m;
	struct rnd_body *body;
	struct rnd_look look;
	struct rnd_camera cam;
	struct rnd_renderer *r;
	struct mo_xform *worlds, *scratch;
	uint8_t *img;
};

/* Frames/s over the clip (frame 0 is CMU's T-pose), n_samples sub-frame samples each,
 * or label maps when labels is set. */
static double run(struct setup *s, int n_samples, int labels, double seconds)
{
	struct rnd_sample smp[8];
	size_t frames = 0;
	double t0 = now_s(), t;

	do {
		size_t f = 1 + frames % (s->m->n_frames - 1);
		struct rnd_exposure ex = {.gain = 1, .noise_sigma = 2, .frame_key = f};

		for (int k = 0; k < n_samples; k++) {
			struct mo_xform *w = s->worlds + (size_t)k * (size_t)s->m->n_joints;

			rnd_pose_at(s->m, (double)f + (k + 0.5) / n_samples - 0.5, w, s->scratch);
			smp[k] = (struct rnd_sample){.world = w};
		}
		if (labels)
			rnd_render_labels(s->r, &s->cam, s->worlds, s->img, NULL);
		else
			rnd_render_image(s->r, &s->cam, smp, n_samples, &ex, s->img);
		frames++;
		t = now_s() - t0;
	} while (t < seconds);
	return (double)frames / t;
}

int main(int argc, char **argv)
{
	const char *data = getenv("MOCAP_DATA");
	char path[1024];
	struct mo_motion *m;
	static const unsigned sizes[2][2] = {{640, 480}, {320, 240}};

	if (argc > 1)
		snprintf(path, sizeof(path), "%s", argv[1]);
	else
		snprintf(path, sizeof(path), "%s/bvh/cmu_07_01_walk.bvh",
			 data ? data : "../shared/data");
	if (mo_bvh_read(path, NULL, &m) < 0)
		return 1;
	printf("render_bench: %s, %d joints, %zu frames, one thread, frames per CPU second\n", path,
	       m->n_joints, m->n_frames);
	for (int zi = 0; zi < 2; zi++) {
		for (int fill = 0; fill < 2; fill++) {
			struct setup s = {.m = m};
			double lo[3], hi[3];

			if (rnd_body_create(m, 1, NULL, &s.body) < 0)
				return 1;
			rnd_look_default(&s.look);
			s.cam = (struct rnd_camera){
			    .proj = RND_ORTHO, .width = sizes[zi][0], .height = sizes[zi][1]};
			/* Framed to the whole walk (as `mocap render` does by default), or to
			 * the first frame only, so the body fills the image height. */
			rnd_body_bounds(s.body, m, 1, fill ? 2 : m->n_frames, 1, lo, hi);
			rnd_camera_frame_box(&s.cam, 0, 0, lo, hi, 0.05);
			if (rnd_renderer_create(s.body, &s.look, s.cam.width, s.cam.height, &s.r) <
			    0)
				return 1;
			s.worlds = calloc(8 * (size_t)m->n_joints, sizeof(*s.worlds));
			s.scratch = calloc((size_t)m->n_joints, sizeof(*s.scratch));
			s.img = malloc((size_t)s.cam.width * s.cam.height);
			printf("%ux%u %-18s textured %6.1f frames/s, blur 4 %6.1f, labels %6.1f\n",
			       s.cam.width, s.cam.height,
			       fill ? "body fills height" : "framed to walk", run(&s, 1, 0, 1.5),
			       run(&s, 4, 0, 1.5), run(&s, 1, 1, 1.0));
			free(s.worlds);
			free(s.scratch);
			free(s.img);
			rnd_renderer_destroy(s.r);
			rnd_body_destroy(s.body);
		}
	}
	mo_motion_destroy(m);
	return 0;
}
