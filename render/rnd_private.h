/* SPDX-License-Identifier: MIT */
/* rnd_private: small vector and random helpers shared by the render/ files (private). */
#pragma once
#include <stdint.h>

static inline double v3_dot(const double a[3], const double b[3])
{
	return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void v3_sub(const double a[3], const double b[3], double out[3])
{
	out[0] = a[0] - b[0];
	out[1] = a[1] - b[1];
	out[2] = a[2] - b[2];
}

static inline void v3_cross(const double a[3], const double b[3], double out[3])
{
	double x = a[1] * b[2] - a[2] * b[1];
	double y = a[2] * b[0] - a[0] * b[2];
	double z = a[0] * b[1] - a[1] * b[0];

	out[0] = x;
	out[1] = y;
	out[2] = z;
}

/* x_world = r x + t for a transform stored as (r row-major, t). */
static inline void xform_point(const double r[9], const double t[3], const double x[3],
			       double out[3])
{
	double y0 = r[0] * x[0] + r[1] * x[1] + r[2] * x[2] + t[0];
	double y1 = r[3] * x[0] + r[4] * x[1] + r[5] * x[2] + t[1];
	double y2 = r[6] * x[0] + r[7] * x[1] + r[8] * x[2] + t[2];

	out[0] = y0;
	out[1] = y1;
	out[2] = y2;
}

/* splitmix64: a strong 64-bit mixer; hash(seed, a, b) keys every random stream, so a
 * frame's noise does not depend on which frames were rendered before it. */
static inline uint64_t mix64(uint64_t z)
{
	z += 0x9e3779b97f4a7c15ull;
	z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
	z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
	return z ^ (z >> 31);
}

static inline uint64_t hash3(uint64_t seed, uint64_t a, uint64_t b)
{
	return mix64(mix64(mix64(seed) ^ a) ^ b);
}

/* A uniform double in [0, 1) from 53 random bits. */
static inline double unit_double(uint64_t bits)
{
	return (double)(bits >> 11) * (1.0 / 9007199254740992.0);
}

/* xoshiro256**: the per-frame noise stream. */
struct rng {
	uint64_t s[4];
};

static inline void rng_seed(struct rng *g, uint64_t key)
{
	for (int i = 0; i < 4; i++)
		g->s[i] = mix64(key + (uint64_t)i * 0x632be59bd9b4e019ull);
}

static inline uint64_t rotl64(uint64_t x, int k)
{
	return (x << k) | (x >> (64 - k));
}

static inline uint64_t rng_next(struct rng *g)
{
	uint64_t *s = g->s;
	uint64_t result = rotl64(s[1] * 5, 7) * 9;
	uint64_t t = s[1] << 17;

	s[2] ^= s[0];
	s[3] ^= s[1];
	s[1] ^= s[2];
	s[0] ^= s[3];
	s[2] ^= t;
	s[3] = rotl64(s[3], 45);
	return result;
}
