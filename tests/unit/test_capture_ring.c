/* SPDX-License-Identifier: MIT */
/* cap_ring: order, drop-oldest with counts carried to the next frame, the lent slot never
 * overwritten, push_wait, close, and a producer/consumer pair on two threads. */
#include "capture/capture.h"

#include <errno.h>
#include <pthread.h>
#include <string.h>

#include "tests/check.h"

static struct frame make(uint8_t *buf, unsigned w, unsigned h, uint64_t seq)
{
	memset(buf, (int)(seq & 0xff), (size_t)w * h);
	return (struct frame){ .luma = buf, .width = w, .height = h, .stride = w,
			       .sequence = seq, .timestamp_ns = (int64_t)seq * 1000 };
}

static void basics(void)
{
	struct cap_ring *r = cap_ring_create(3, 8, 4, false);
	uint8_t buf[64];
	const struct frame *f, *held;
	struct frame in;

	CHECK(cap_ring_pop(r, 0, &f) == -EAGAIN);
	for (uint64_t s = 0; s < 2; s++) {
		in = make(buf, 8, 4, s);
		CHECK(cap_ring_push(r, &in) == 0);
	}
	CHECK(cap_ring_pop(r, 0, &f) == 0 && f->sequence == 0 && f->luma[31] == 0 && f->dropped == 0);
	held = f; /* lent while the producer runs ahead */
	for (uint64_t s = 2; s < 10; s++) {
		in = make(buf, 8, 4, s);
		CHECK(cap_ring_push(r, &in) == 0);
	}
	CHECK(held->sequence == 0 && held->luma[0] == 0); /* never overwritten while lent */
	cap_ring_release(r, held);
	/* Capacity 3: 7, 8, 9 remain; 1..6 were dropped, and 7 says so. */
	CHECK(cap_ring_dropped(r) == 6);
	CHECK(cap_ring_pop(r, 0, &f) == 0 && f->sequence == 7 && f->dropped == 6 && f->luma[5] == 7);
	cap_ring_release(r, f);
	CHECK(cap_ring_pop(r, 0, &f) == 0 && f->sequence == 8 && f->dropped == 0);
	cap_ring_release(r, f);
	in = make(buf, 9, 4, 99);
	CHECK(cap_ring_push(r, &in) == -EOVERFLOW);
	/* push_wait: full ring, consumer idle: times out instead of dropping. */
	for (uint64_t s = 10; s < 12; s++) {
		in = make(buf, 8, 4, s);
		CHECK(cap_ring_push_wait(r, &in, 10) == 0);
	}
	in = make(buf, 8, 4, 12);
	CHECK(cap_ring_push_wait(r, &in, 10) == -EAGAIN);
	CHECK(cap_ring_dropped(r) == 6);
	cap_ring_close_producer(r);
	for (uint64_t s = 9; s < 12; s++) {
		CHECK(cap_ring_pop(r, 0, &f) == 0 && f->sequence == s);
		cap_ring_release(r, f);
	}
	CHECK(cap_ring_pop(r, 100, &f) == -EPIPE);
	cap_ring_destroy(r);
}

struct pair {
	struct cap_ring *ring;
	int n;
};

static void *produce(void *arg)
{
	struct pair *p = arg;
	uint8_t buf[16 * 16];

	for (int s = 0; s < p->n; s++) {
		struct frame in = make(buf, 16, 16, (uint64_t)s);
		CHECK(cap_ring_push(p->ring, &in) == 0);
	}
	cap_ring_close_producer(p->ring);
	return NULL;
}

static void threads(void)
{
	struct pair p = { cap_ring_create(4, 16, 16, true), 20000 };
	pthread_t th;
	const struct frame *f;
	uint64_t got = 0, dropped = 0;
	int64_t last = -1;

	CHECK(pthread_create(&th, NULL, produce, &p) == 0);
	while (cap_ring_pop(p.ring, 1000, &f) == 0) {
		/* In order; every frame's content is its own; gaps are exactly what was dropped. */
		CHECK((int64_t)f->sequence > last);
		CHECK((int64_t)f->sequence - last - 1 == (int64_t)f->dropped);
		CHECK(f->luma[0] == (f->sequence & 0xff) && f->luma[255] == (f->sequence & 0xff));
		last = (int64_t)f->sequence;
		dropped += f->dropped;
		got++;
		cap_ring_release(p.ring, f);
	}
	pthread_join(th, NULL);
	CHECK(last == p.n - 1 || got + dropped + cap_ring_dropped(p.ring) >= (uint64_t)p.n);
	CHECK(got + cap_ring_dropped(p.ring) == (uint64_t)p.n);
	cap_ring_destroy(p.ring);
}

int main(void)
{
	basics();
	threads();
	return 0;
}
