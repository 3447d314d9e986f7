/* SPDX-License-Identifier: MIT */
/* mocap devices: every camera with what it offers (card, bus, formats, sizes, fps, controls). */
#include "cli/cli.h"

#include <stdio.h>
#include <string.h>

#include "capture/capture.h"

static void usage(FILE *out)
{
	fprintf(out, "usage: mocap devices [--no-controls]\n\n"
		     "Lists every V4L2 capture device (/dev/video0..63: card, bus, formats, sizes,\n"
		     "frame rates, controls with their current values) and every libcamera camera.\n"
		     "A camera is then used as --source v4l2:/dev/videoN?size=WxH&fps=F&format=mjpeg.\n");
}

int cmd_devices(int argc, char **argv)
{
	struct cap_listing_options opt = { .controls = true };
	int n;

	if (cli_wants_help(argc, argv)) {
		usage(stdout);
		return 0;
	}
	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--no-controls"))
			opt.controls = false;
		else
			return cli_usage_error("devices", "unknown option '%s' (mocap devices --help)", argv[i]);
	}
	n = cap_list_devices(stdout, &opt);
	if (n < 0)
		return 1;
	if (n == 0)
		fprintf(stderr, "mocap devices: no cameras found\n");
	return 0;
}
