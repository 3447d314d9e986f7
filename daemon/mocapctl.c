/* SPDX-License-Identifier: MIT */
/* mocapctl: sends one command line to a running mocapd and prints its answer. */
#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

static const char usage_text[] =
	"usage: mocapctl [--control PATH] [--timeout SEC] COMMAND [ARGS]\n"
	"commands: start [NAME] | stop | calibrate | status | list | texture TAKE [SKETCH.bvh]\n"
	"Prints mocapd's answer ('ok ...' or 'error ...'); exits 0 on ok, 1 on error or no\n"
	"answer, 2 on bad usage. Default socket /run/mocapd/control (or $MOCAPD_CONTROL).\n";

int main(int argc, char **argv)
{
	const char *path = getenv("MOCAPD_CONTROL") ? getenv("MOCAPD_CONTROL") : "/run/mocapd/control";
	struct sockaddr_un sa = { .sun_family = AF_UNIX };
	char line[1024] = "", answer[8192];
	double timeout = 10;
	size_t got = 0;
	int i = 1, fd;

	for (; i < argc && !strncmp(argv[i], "--", 2); i++) {
		if (!strcmp(argv[i], "--help")) {
			fputs(usage_text, stdout);
			return 0;
		} else if (!strcmp(argv[i], "--control") && i + 1 < argc) {
			path = argv[++i];
		} else if (!strcmp(argv[i], "--timeout") && i + 1 < argc) {
			timeout = atof(argv[++i]);
		} else {
			fprintf(stderr, "mocapctl: unknown option %s (see --help)\n", argv[i]);
			return 2;
		}
	}
	if (i == argc) {
		fputs(usage_text, stderr);
		return 2;
	}
	for (; i < argc; i++) {
		if (strlen(line) + strlen(argv[i]) + 2 >= sizeof(line)) {
			fprintf(stderr, "mocapctl: command too long\n");
			return 2;
		}
		if (*line)
			strcat(line, " ");
		strcat(line, argv[i]);
	}
	strcat(line, "\n");
	if (strlen(path) >= sizeof(sa.sun_path)) {
		fprintf(stderr, "mocapctl: socket path too long: %s\n", path);
		return 2;
	}
	snprintf(sa.sun_path, sizeof(sa.sun_path), "%s", path);
	fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
	if (fd < 0 || connect(fd, (struct sockaddr *)&sa, sizeof(sa))) {
		fprintf(stderr, "mocapctl: %s: %s (is mocapd running?)\n", path, strerror(errno));
		return 1;
	}
	if (send(fd, line, strlen(line), MSG_NOSIGNAL) < 0) {
		fprintf(stderr, "mocapctl: %s: %s\n", path, strerror(errno));
		return 1;
	}
	while (got < sizeof(answer) - 1 && !memchr(answer, '\n', got)) {
		struct pollfd p = { .fd = fd, .events = POLLIN };
		ssize_t n;

		if (poll(&p, 1, (int)(timeout * 1000)) <= 0) {
			fprintf(stderr, "mocapctl: %s: no answer in %g s\n", path, timeout);
			return 1;
		}
		n = recv(fd, answer + got, sizeof(answer) - 1 - got, 0);
		if (n <= 0) {
			fprintf(stderr, "mocapctl: %s: connection closed without an answer\n", path);
			return 1;
		}
		got += (size_t)n;
	}
	close(fd);
	answer[got] = 0;
	fputs(answer, stdout);
	return strncmp(answer, "ok", 2) ? 1 : 0;
}
