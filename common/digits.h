/* SPDX-License-Identifier: MIT */
/* digits: a whole number written in digits only, the strict form user files need. */
#ifndef COMMON_DIGITS_H
#define COMMON_DIGITS_H

#include <stdbool.h>

/* v is one or more decimal digits and nothing else, and its value is in lo..hi: *out gets
 * it. strtol alone takes leading blanks, a '+' and a '-' (strtoul wraps "-1" to ULONG_MAX),
 * so "2- 3", "+5" and "-18446744073709551615" passed as numbers. */
bool digits_in_range(const char *v, long lo, long hi, long *out);

#endif
