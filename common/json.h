/* SPDX-License-Identifier: MIT */
/* json: the little JSON writing every module's output files share. */
#pragma once
#include <stdio.h>

/* Writes s as a JSON string literal, quotes included; NULL is written as "". */
void json_write_string(FILE *fp, const char *s);
