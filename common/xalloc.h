/* SPDX-License-Identifier: MIT */
/* xalloc: allocation that never returns NULL; out of memory prints the size and aborts. */
#pragma once
#include <stddef.h>

void *xmalloc(size_t size);
void *xcalloc(size_t n, size_t size);
/* n * size checked for overflow. */
void *xreallocarray(void *ptr, size_t n, size_t size);
char *xstrdup(const char *s);
char *xstrndup(const char *s, size_t n);
