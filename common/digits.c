/* SPDX-License-Identifier: MIT */
/* digits: a whole number written in digits only (see digits.h). */
#include "common/digits.h"

#include <ctype.h>
#include <errno.h>
#include <stdlib.h>

bool digits_in_range(const char *v, long lo, long hi, long *out)
{
	char *end;
	long x;

	if (!isdigit((unsigned char)*v))
		return false;
	errno = 0;
	x = strtol(v, &end, 10);
	if (*end || errno || x < lo || x > hi)
		return false;
	*out = x;
	return true;
}
