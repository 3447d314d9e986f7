/* SPDX-License-Identifier: MIT */
/* check: the few macros a test program needs. Exit 0 pass, 1 fail, 77 skip. */
#pragma once
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

/* Stops the test with a message naming the file and line. */
#define CHECK(cond)                                                                    \
	do {                                                                           \
		if (!(cond)) {                                                         \
			fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
			exit(1);                                                       \
		}                                                                      \
	} while (0)

#define CHECK_NEAR(a, b, tol)                                                          \
	do {                                                                           \
		double check_a_ = (a), check_b_ = (b), check_t_ = (tol);               \
		if (!(fabs(check_a_ - check_b_) <= check_t_)) {                         \
			fprintf(stderr, "%s:%d: CHECK_NEAR failed: %s = %.12g, %s = %.12g, |diff| %.3g > %.3g\n", \
				__FILE__, __LINE__, #a, check_a_, #b, check_b_,        \
				fabs(check_a_ - check_b_), check_t_);                  \
			exit(1);                                                       \
		}                                                                      \
	} while (0)

/* Skips the whole test program, saying what it missed. */
#define SKIP(...)                                                                      \
	do {                                                                           \
		fprintf(stderr, "SKIP: " __VA_ARGS__);                                 \
		fputc('\n', stderr);                                                   \
		exit(77);                                                              \
	} while (0)

/* Path of a file in ../shared/data (MOCAP_DATA overrides); the buffer is static. */
const char *test_data_path(const char *rel);
/* A fresh directory under TMPDIR for this test; the buffer is static. */
const char *test_tmpdir(void);
