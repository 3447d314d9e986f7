/* SPDX-License-Identifier: MIT */
/* jobs: the texture worker, one thread that runs the slow steps after a take (process,
 * texture) in order, so the control socket and the capture path never wait for them. */
#define LOG_TAG "mocapd"
#include "daemon/mocapd.h"

#include <errno.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/log.h"
#include "common/xalloc.h"

struct job {
	struct job *next;
	struct take *take;          /* finish this take (then free it), or */
	char dir[2048];             /* texture this take directory */
	char sketch[1024];
};

static pthread_t worker;

static void run(struct daemon *d, struct job *j)
{
	char why[512] = "";

	if (j->take) {
		take_finish(d, j->take);
		snprintf(j->dir, sizeof(j->dir), "%s", j->take->final_dir);
		free(j->take);
		j->take = NULL;
		/* A take the process step made a BVH for goes straight on to texturing. */
		char bvh[2100];
		snprintf(bvh, sizeof(bvh), "%s/take.bvh", j->dir);
		if (access(bvh, F_OK))
			return;
	}
	int err = take_texture(d, j->dir, j->sketch, why, sizeof(why));
	if (!err)
		screen_take_textured(d, j->dir, j->sketch);
	pthread_mutex_lock(&d->mu);
	snprintf(d->job_note, sizeof(d->job_note), "texture %s: %s", strrchr(j->dir, '/') + 1,
		 err ? why : "done");
	pthread_mutex_unlock(&d->mu);
}

static void *worker_main(void *arg)
{
	struct daemon *d = arg;
	sigset_t all;

	pthread_setname_np(pthread_self(), "mocap-texture");
	sigfillset(&all);
	pthread_sigmask(SIG_BLOCK, &all, NULL);
	for (;;) {
		struct job *j;

		pthread_mutex_lock(&d->job_mu);
		while (!d->jobs && !atomic_load(&d->quit))
			pthread_cond_wait(&d->job_cond, &d->job_mu);
		j = d->jobs;
		if (j)
			d->jobs = j->next;
		pthread_mutex_unlock(&d->job_mu);
		if (!j)
			break;  /* quit, and every queued job done */
		run(d, j);
		atomic_fetch_sub(&d->jobs_pending, 1);
		free(j);
	}
	return NULL;
}

static void push(struct daemon *d, struct job *j)
{
	struct job **p;

	pthread_mutex_lock(&d->job_mu);
	for (p = &d->jobs; *p; p = &(*p)->next)
		;
	*p = j;
	atomic_fetch_add(&d->jobs_pending, 1);
	pthread_cond_signal(&d->job_cond);
	pthread_mutex_unlock(&d->job_mu);
}

void jobs_push_finish(struct daemon *d, struct take *t)
{
	struct job *j = xcalloc(1, sizeof(*j));

	j->take = t;
	if (*d->cfg.sketch)
		snprintf(j->sketch, sizeof(j->sketch), "%s", d->cfg.sketch);
	else
		default_sketch_path(j->sketch, sizeof(j->sketch));
	push(d, j);
}

void jobs_push_texture(struct daemon *d, const char *take_dir, const char *sketch)
{
	struct job *j = xcalloc(1, sizeof(*j));

	snprintf(j->dir, sizeof(j->dir), "%s", take_dir);
	snprintf(j->sketch, sizeof(j->sketch), "%s", sketch);
	push(d, j);
}

int jobs_start(struct daemon *d)
{
	return pthread_create(&worker, NULL, worker_main, d) ? -EAGAIN : 0;
}

/* Finishes every queued job first: a take stopped at shutdown is still processed. */
void jobs_stop(struct daemon *d)
{
	pthread_mutex_lock(&d->job_mu);
	pthread_cond_broadcast(&d->job_cond);
	pthread_mutex_unlock(&d->job_mu);
	pthread_join(worker, NULL);
}
