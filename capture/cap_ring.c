/* SPDX-License-Identifier: MIT */
/* cap_ring: the bounded frame ring between the capture thread and its consumer.
 *
 * capacity + 2 slots: up to `capacity` queued, one being filled by the producer, one lent to
 * the consumer. The producer takes a free slot, or steals the oldest queued one (a drop);
 * it copies outside the lock, then queues the slot. The mutex guards only index moves, so
 * the producer never waits for the consumer's work. */
#include "capture/capture.h"

#include <errno.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "common/xalloc.h"

struct ring_slot {
	struct frame frame;
	uint8_t *luma, *cb, *cr;
};

struct cap_ring {
	pthread_mutex_t lock;
	pthread_cond_t ready;
	pthread_cond_t space;  /* for cap_ring_push_wait */
	unsigned capacity, n_slots;
	unsigned max_width, max_height;
	bool chroma;
	struct ring_slot *slots;
	unsigned *queue;       /* slot indices, oldest at head */
	unsigned head, count;
	unsigned *free_slots;
	unsigned n_free;
	uint64_t dropped;
	uint32_t pending_drops; /* drops to report on the next queued frame */
	bool closed;
};

struct cap_ring *cap_ring_create(unsigned capacity, unsigned max_width, unsigned max_height,
				 bool chroma)
{
	struct cap_ring *r = xcalloc(1, sizeof(*r));
	size_t luma = (size_t)max_width * max_height;
	size_t ch = (size_t)((max_width + 1) / 2) * ((max_height + 1) / 2);

	if (capacity < 1)
		capacity = 1;
	pthread_mutex_init(&r->lock, NULL);
	pthread_condattr_t attr;
	pthread_condattr_init(&attr);
	pthread_condattr_setclock(&attr, CLOCK_MONOTONIC);
	pthread_cond_init(&r->ready, &attr);
	pthread_cond_init(&r->space, &attr);
	pthread_condattr_destroy(&attr);
	r->capacity = capacity;
	r->n_slots = capacity + 2;
	r->max_width = max_width;
	r->max_height = max_height;
	r->chroma = chroma;
	r->slots = xcalloc(r->n_slots, sizeof(*r->slots));
	r->queue = xcalloc(r->n_slots, sizeof(*r->queue));
	r->free_slots = xcalloc(r->n_slots, sizeof(*r->free_slots));
	for (unsigned i = 0; i < r->n_slots; i++) {
		r->slots[i].luma = xmalloc(luma ? luma : 1);
		if (chroma) {
			r->slots[i].cb = xmalloc(ch ? ch : 1);
			r->slots[i].cr = xmalloc(ch ? ch : 1);
		}
		r->free_slots[r->n_free++] = i;
	}
	return r;
}

void cap_ring_destroy(struct cap_ring *r)
{
	if (!r)
		return;
	for (unsigned i = 0; i < r->n_slots; i++) {
		free(r->slots[i].luma);
		free(r->slots[i].cb);
		free(r->slots[i].cr);
	}
	free(r->slots);
	free(r->queue);
	free(r->free_slots);
	pthread_cond_destroy(&r->ready);
	pthread_cond_destroy(&r->space);
	pthread_mutex_destroy(&r->lock);
	free(r);
}

static void deadline_after(struct timespec *t, int timeout_ms)
{
	clock_gettime(CLOCK_MONOTONIC, t);
	t->tv_sec += timeout_ms / 1000;
	t->tv_nsec += (long)(timeout_ms % 1000) * 1000000;
	if (t->tv_nsec >= 1000000000) {
		t->tv_sec++;
		t->tv_nsec -= 1000000000;
	}
}

static int push(struct cap_ring *r, const struct frame *f, bool wait, int timeout_ms)
{
	struct timespec deadline;
	struct ring_slot *slot;
	unsigned idx;
	size_t cw = (f->width + 1) / 2, chh = (f->height + 1) / 2;

	if (f->width > r->max_width || f->height > r->max_height)
		return -EOVERFLOW;
	if (wait)
		deadline_after(&deadline, timeout_ms);
	pthread_mutex_lock(&r->lock);
	while (wait && (r->count >= r->capacity || !r->n_free)) {
		if (pthread_cond_timedwait(&r->space, &r->lock, &deadline) == ETIMEDOUT) {
			pthread_mutex_unlock(&r->lock);
			return -EAGAIN;
		}
	}
	/* Below capacity a free slot always exists (capacity + 2 slots, at most one lent). */
	if (r->count < r->capacity && r->n_free) {
		idx = r->free_slots[--r->n_free];
	} else {
		/* Full: the oldest queued frame gives up its slot. */
		uint32_t lost;

		idx = r->queue[r->head];
		r->head = (r->head + 1) % r->n_slots;
		r->count--;
		r->dropped++;
		/* Its successor now follows what came before it: it inherits the count. */
		lost = 1 + r->slots[idx].frame.dropped;
		if (r->count)
			r->slots[r->queue[r->head]].frame.dropped += lost;
		else
			r->pending_drops += lost;
	}
	pthread_mutex_unlock(&r->lock);

	slot = &r->slots[idx];
	slot->frame = *f;
	cap_copy_plane(f->luma, f->stride, f->width, f->height, slot->luma, f->width);
	slot->frame.luma = slot->luma;
	slot->frame.stride = f->width;
	slot->frame.cb = slot->frame.cr = NULL;
	slot->frame.chroma_stride = 0;
	if (r->chroma && f->cb && f->cr) {
		cap_copy_plane(f->cb, f->chroma_stride, (unsigned)cw, (unsigned)chh, slot->cb, cw);
		cap_copy_plane(f->cr, f->chroma_stride, (unsigned)cw, (unsigned)chh, slot->cr, cw);
		slot->frame.cb = slot->cb;
		slot->frame.cr = slot->cr;
		slot->frame.chroma_stride = cw;
	}

	pthread_mutex_lock(&r->lock);
	slot->frame.dropped += r->pending_drops;
	r->pending_drops = 0;
	r->queue[(r->head + r->count) % r->n_slots] = idx;
	r->count++;
	pthread_cond_signal(&r->ready);
	pthread_mutex_unlock(&r->lock);
	return 0;
}

int cap_ring_push(struct cap_ring *r, const struct frame *f)
{
	return push(r, f, false, 0);
}

int cap_ring_push_wait(struct cap_ring *r, const struct frame *f, int timeout_ms)
{
	return push(r, f, true, timeout_ms);
}

void cap_ring_close_producer(struct cap_ring *r)
{
	pthread_mutex_lock(&r->lock);
	r->closed = true;
	pthread_cond_broadcast(&r->ready);
	pthread_mutex_unlock(&r->lock);
}

int cap_ring_pop(struct cap_ring *r, int timeout_ms, const struct frame **out)
{
	struct timespec deadline;
	int err = 0;
	unsigned idx;

	if (timeout_ms > 0)
		deadline_after(&deadline, timeout_ms);
	pthread_mutex_lock(&r->lock);
	while (r->count == 0 && !r->closed && err == 0) {
		if (timeout_ms == 0)
			err = ETIMEDOUT;
		else if (timeout_ms < 0)
			pthread_cond_wait(&r->ready, &r->lock);
		else
			err = pthread_cond_timedwait(&r->ready, &r->lock, &deadline);
	}
	if (r->count == 0) {
		pthread_mutex_unlock(&r->lock);
		return r->closed ? -EPIPE : -EAGAIN;
	}
	idx = r->queue[r->head];
	r->head = (r->head + 1) % r->n_slots;
	r->count--;
	pthread_cond_signal(&r->space);
	pthread_mutex_unlock(&r->lock);
	*out = &r->slots[idx].frame;
	return 0;
}

void cap_ring_release(struct cap_ring *r, const struct frame *f)
{
	unsigned idx;

	if (!f)
		return;
	idx = (unsigned)((const struct ring_slot *)(const void *)f - r->slots);
	pthread_mutex_lock(&r->lock);
	r->free_slots[r->n_free++] = idx;
	pthread_cond_signal(&r->space);
	pthread_mutex_unlock(&r->lock);
}

uint64_t cap_ring_dropped(const struct cap_ring *r)
{
	uint64_t d;

	pthread_mutex_lock((pthread_mutex_t *)&r->lock);
	d = r->dropped;
	pthread_mutex_unlock((pthread_mutex_t *)&r->lock);
	return d;
}
