/* SPDX-License-Identifier: MIT */
/* file: read a whole file into memory (parsers take byte buffers so they can be fuzzed). */
#pragma once
#include <stddef.h>
#include <stdint.h>

/* Reads path ("-" is stdin) into a NUL-terminated buffer the caller frees.
 * Returns 0 or a negative errno (logged with the path). */
int file_read_all(const char *path, uint8_t **data, size_t *len);
