/* SPDX-License-Identifier: MIT */
/* v4l2emu: an emulated USB webcam for machines without one. Preload it
 * (LD_PRELOAD=libv4l2emu.so) and /dev/video0 (V4L2EMU_PATH) answers the V4L2 ioctls, mmap,
 * poll, select and close, serving frames of a Y4M clip as a UVC-like camera would, with the
 * error codes of the V4L2 specification (EINVAL, EBUSY, EAGAIN, ENODEV, ENOTTY) and faults
 * injected on request. Used by our tests and checked against v4l2-ctl and ffmpeg.
 *
 * Environment:
 *   V4L2EMU_FILE=clip.y4m       the picture (required)
 *   V4L2EMU_PATH=/dev/video0    device node; V4L2EMU_CARD, V4L2EMU_BUS its identity
 *   V4L2EMU_MODES="MJPG:640x480@30/15,320x240@30;YUYV:320x240@30"  (default: every format
 *                                at the clip's size, 30 and 15 fps)
 *   V4L2EMU_DROP=5,9            frames (by tick) the "driver" loses: sequence gaps
 *   V4L2EMU_ERROR=3             buffers returned with V4L2_BUF_FLAG_ERROR
 *   V4L2EMU_CORRUPT=4 / V4L2EMU_TRUNCATE=6   damaged MJPEG frames
 *   V4L2EMU_NO_DHT=1            MJPEG without Huffman tables (as many UVC cameras send)
 *   V4L2EMU_SLOW=10:300         frame 10 comes 300 ms late (and the rest shift with it)
 *   V4L2EMU_UNPLUG_AT=20        the camera vanishes at tick 20 ...
 *   V4L2EMU_REPLUG_MS=500       ... and comes back after 500 ms (never, if unset)
 *   V4L2EMU_REPLUG_PATH=/dev/video2   ... under another node
 *   V4L2EMU_UNPLUG_EIO=1        the first DQBUF after the unplug fails with EIO, later ENODEV
 *   V4L2EMU_NO_SPARM=1          S_PARM fails with EINVAL (a camera that will not change rate)
 *   V4L2EMU_LOG=1               trace every call on stderr
 * Frame k of the stream (tick k, driver sequence k) shows clip frame k % n_frames. */
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/select.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <time.h>
#include <unistd.h>

#include "tests/emu/emu.h"

#define MAX_FDS 32
#define MAX_BUFS 32
#define MAX_TICKS 4096
#define MAX_FMTS 8
#define MAX_SIZES 8
#define MAX_FPS 4

/* ---- the real functions -------------------------------------------------------------- */

static int (*real_open)(const char *, int, ...);
static int (*real_close)(int);
static int (*real_ioctl)(int, unsigned long, ...);
static void *(*real_mmap)(void *, size_t, int, int, int, off_t);
static int (*real_poll)(struct pollfd *, nfds_t, int);
static int (*real_select)(int, fd_set *, fd_set *, fd_set *, struct timeval *);
static int (*real_stat)(const char *, struct stat *);
static int (*real_fstat)(int, struct stat *);

/* ---- device state ------------------------------------------------------------------------ */

struct emu_size {
	unsigned w, h, n_fps, fps[MAX_FPS];
};
struct emu_format {
	uint32_t fourcc;
	unsigned n_sizes;
	struct emu_size sizes[MAX_SIZES];
};
struct emu_ctrl {
	uint32_t id;
	const char *name;
	uint32_t type;
	int32_t min, max, step, def, value;
};
enum buf_state { BUF_USER, BUF_QUEUED, BUF_DONE };
struct emu_buf {
	enum buf_state state;
	struct v4l2_buffer info; /* when done: what DQBUF returns */
	uint64_t order;          /* queue / done order */
};
struct emu_fd {
	int fd;
	unsigned generation;
	bool nonblock, eio_pending;
};

struct emu {
	bool ready;
	bool log;
	char path[256], replug_path[256], card[32], bus[32];
	struct emu_clip clip;
	struct emu_format fmts[MAX_FMTS];
	unsigned n_fmts;
	/* faults */
	uint8_t drop[MAX_TICKS], error[MAX_TICKS], corrupt[MAX_TICKS], truncate_[MAX_TICKS];
	long slow_tick, slow_ms;
	long unplug_at, replug_ms;
	bool unplug_eio, no_dht, no_sparm;
	/* current configuration */
	unsigned generation;           /* bumped by each unplug: older fds are dead */
	bool unplugged, unplug_done;
	int64_t unplug_ns;
	uint32_t fourcc;
	unsigned width, height, fps;
	size_t bytesperline, sizeimage;
	struct emu_fd fds[MAX_FDS];
	int owner;                     /* fd that holds the buffers, -1 */
	int memfd;
	size_t buf_stride;             /* page-aligned buffer size */
	struct emu_buf bufs[MAX_BUFS];
	unsigned n_bufs;
	uint64_t order;
	bool streaming;
	int64_t start_ns, shift_ns;
	long tick;                     /* next frame to produce */
	struct emu_ctrl ctrls[8];
	unsigned n_ctrls;
};

static struct emu emu = { .owner = -1, .memfd = -1 };
static pthread_mutex_t emu_lock = PTHREAD_MUTEX_INITIALIZER;
static pthread_once_t emu_once = PTHREAD_ONCE_INIT;

static void trace(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void trace(const char *fmt, ...)
{
	va_list ap;

	if (!emu.log)
		return;
	va_start(ap, fmt);
	fprintf(stderr, "v4l2emu: ");
	vfprintf(stderr, fmt, ap);
	fputc('\n', stderr);
	va_end(ap);
}

static int64_t now_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void parse_list(const char *env, uint8_t *set)
{
	const char *s = getenv(env);

	while (s && *s) {
		long v = strtol(s, (char **)&s, 10);
		if (v >= 0 && v < MAX_TICKS)
			set[v] = 1;
		if (*s != ',')
			break;
		s++;
	}
}

static long env_long(const char *name, long def)
{
	const char *s = getenv(name);
	return s && *s ? strtol(s, NULL, 10) : def;
}

static uint32_t parse_fourcc(const char *s)
{
	return v4l2_fourcc(s[0], s[1], s[2], s[3]);
}

/* "MJPG:640x480@30/15,320x240@30;YUYV:320x240@30" */
static void parse_modes(const char *spec)
{
	char buf[1024];
	char *save1 = NULL;

	snprintf(buf, sizeof(buf), "%s", spec);
	for (char *f = strtok_r(buf, ";", &save1); f && emu.n_fmts < MAX_FMTS; f = strtok_r(NULL, ";", &save1)) {
		struct emu_format *fmt = &emu.fmts[emu.n_fmts];
		char *colon = strchr(f, ':'), *save2 = NULL;

		if (!colon || colon - f != 4)
			continue;
		fmt->fourcc = parse_fourcc(f);
		for (char *sz = strtok_r(colon + 1, ",", &save2); sz && fmt->n_sizes < MAX_SIZES;
		     sz = strtok_r(NULL, ",", &save2)) {
			struct emu_size *es = &fmt->sizes[fmt->n_sizes];
			char *at = strchr(sz, '@');
			if (sscanf(sz, "%ux%u", &es->w, &es->h) != 2)
				continue;
			for (char *p = at; p && es->n_fps < MAX_FPS; p = strchr(p + 1, '/'))
				es->fps[es->n_fps++] = (unsigned)atoi(p + 1);
			if (!es->n_fps)
				es->fps[es->n_fps++] = 30;
			fmt->n_sizes++;
		}
		emu.n_fmts++;
	}
}

static void add_ctrl(uint32_t id, const char *name, uint32_t type, int32_t min, int32_t max,
		     int32_t step, int32_t def)
{
	emu.ctrls[emu.n_ctrls++] = (struct emu_ctrl){ id, name, type, min, max, step, def, def };
}

static void init(void)
{
	const char *file = getenv("V4L2EMU_FILE");
	const char *s;

	real_open = (int (*)(const char *, int, ...))dlsym(RTLD_NEXT, "open");
	real_close = (int (*)(int))dlsym(RTLD_NEXT, "close");
	real_ioctl = (int (*)(int, unsigned long, ...))dlsym(RTLD_NEXT, "ioctl");
	real_mmap = (void *(*)(void *, size_t, int, int, int, off_t))dlsym(RTLD_NEXT, "mmap");
	real_poll = (int (*)(struct pollfd *, nfds_t, int))dlsym(RTLD_NEXT, "poll");
	real_select = (int (*)(int, fd_set *, fd_set *, fd_set *, struct timeval *))dlsym(RTLD_NEXT, "select");
	real_stat = (int (*)(const char *, struct stat *))dlsym(RTLD_NEXT, "stat");
	real_fstat = (int (*)(int, struct stat *))dlsym(RTLD_NEXT, "fstat");
	for (int i = 0; i < MAX_FDS; i++)
		emu.fds[i].fd = -1;
	emu.log = getenv("V4L2EMU_LOG") != NULL;
	snprintf(emu.path, sizeof(emu.path), "%s", (s = getenv("V4L2EMU_PATH")) ? s : "/dev/video0");
	snprintf(emu.replug_path, sizeof(emu.replug_path), "%s",
		 (s = getenv("V4L2EMU_REPLUG_PATH")) ? s : emu.path);
	snprintf(emu.card, sizeof(emu.card), "%s", (s = getenv("V4L2EMU_CARD")) ? s : "Emulated UVC Camera");
	snprintf(emu.bus, sizeof(emu.bus), "%s", (s = getenv("V4L2EMU_BUS")) ? s : "usb-0000:00:14.0-1");
	if (!file || emu_clip_load(&emu.clip, file, (unsigned)env_long("V4L2EMU_MAX_FRAMES", 48)) < 0) {
		if (!file)
			fprintf(stderr, "v4l2emu: V4L2EMU_FILE is not set; no camera\n");
		return;
	}
	if ((s = getenv("V4L2EMU_MODES")))
		parse_modes(s);
	if (!emu.n_fmts) {
		char spec[512];
		unsigned w = emu.clip.width, h = emu.clip.height;
		snprintf(spec, sizeof(spec),
			 "MJPG:%ux%u@30/15;YUYV:%ux%u@30/15;UYVY:%ux%u@30/15;GREY:%ux%u@30/15;"
			 "NV12:%ux%u@30/15;YU12:%ux%u@30/15", w, h, w, h, w, h, w, h, w, h, w, h);
		parse_modes(spec);
	}
	parse_list("V4L2EMU_DROP", emu.drop);
	parse_list("V4L2EMU_ERROR", emu.error);
	parse_list("V4L2EMU_CORRUPT", emu.corrupt);
	parse_list("V4L2EMU_TRUNCATE", emu.truncate_);
	emu.slow_tick = -1;
	if ((s = getenv("V4L2EMU_SLOW")))
		sscanf(s, "%ld:%ld", &emu.slow_tick, &emu.slow_ms);
	emu.unplug_at = env_long("V4L2EMU_UNPLUG_AT", -1);
	emu.replug_ms = env_long("V4L2EMU_REPLUG_MS", -1);
	emu.unplug_eio = env_long("V4L2EMU_UNPLUG_EIO", 0) != 0;
	emu.no_dht = env_long("V4L2EMU_NO_DHT", 0) != 0;
	emu.no_sparm = env_long("V4L2EMU_NO_SPARM", 0) != 0;
	add_ctrl(V4L2_CID_BRIGHTNESS, "Brightness", V4L2_CTRL_TYPE_INTEGER, -64, 64, 1, 0);
	add_ctrl(V4L2_CID_AUTO_WHITE_BALANCE, "White Balance Temperature, Auto", V4L2_CTRL_TYPE_BOOLEAN, 0, 1, 1, 1);
	add_ctrl(V4L2_CID_POWER_LINE_FREQUENCY, "Power Line Frequency", V4L2_CTRL_TYPE_MENU, 0, 2, 1, 1);
	add_ctrl(V4L2_CID_WHITE_BALANCE_TEMPERATURE, "White Balance Temperature", V4L2_CTRL_TYPE_INTEGER, 2800, 6500, 1, 4600);
	add_ctrl(V4L2_CID_EXPOSURE_AUTO, "Exposure, Auto", V4L2_CTRL_TYPE_MENU, 0, 3, 1, 3);
	add_ctrl(V4L2_CID_EXPOSURE_ABSOLUTE, "Exposure (Absolute)", V4L2_CTRL_TYPE_INTEGER, 3, 2047, 1, 250);
	emu.ready = true;
	trace("camera %s at %s: %s, %ux%u, %u frames", emu.card, emu.path, file, emu.clip.width,
	      emu.clip.height, emu.clip.n_frames);
}

static void ensure_init(void)
{
	pthread_once(&emu_once, init);
}

static struct emu_fd *find_fd(int fd)
{
	for (int i = 0; i < MAX_FDS; i++)
		if (emu.fds[i].fd == fd && fd >= 0)
			return &emu.fds[i];
	return NULL;
}

static const char *current_path(void)
{
	return emu.unplug_done && emu.replug_ms >= 0 ? emu.replug_path : emu.path;
}

/* ---- streaming ------------------------------------------------------------------------- */

static void free_buffers(void)
{
	if (emu.memfd >= 0)
		real_close(emu.memfd);
	emu.memfd = -1;
	emu.n_bufs = 0;
	emu.streaming = false;
	emu.owner = -1;
}

static void do_unplug(int64_t now)
{
	trace("unplug at tick %ld", emu.tick);
	emu.unplugged = true;
	emu.unplug_done = true;
	emu.unplug_ns = now;
	emu.generation++;
	for (int i = 0; i < MAX_FDS; i++)
		if (emu.fds[i].fd >= 0 && emu.fds[i].generation != emu.generation)
			emu.fds[i].eio_pending = emu.unplug_eio;
	/* The old buffers stay mapped in the client (munmap still works), but the device is gone. */
	free_buffers();
}

static int64_t tick_time(long k)
{
	int64_t period = 1000000000LL / (emu.fps ? emu.fps : 30);
	return emu.start_ns + k * period + (emu.slow_tick >= 0 && k >= emu.slow_tick ? emu.slow_ms * 1000000LL : 0);
}

static struct emu_buf *oldest(enum buf_state st)
{
	struct emu_buf *best = NULL;

	for (unsigned i = 0; i < emu.n_bufs; i++)
		if (emu.bufs[i].state == st && (!best || emu.bufs[i].order < best->order))
			best = &emu.bufs[i];
	return best;
}

static void fill(struct emu_buf *b, long k, int64_t t)
{
	uint8_t *dst = real_mmap(NULL, emu.buf_stride, PROT_READ | PROT_WRITE, MAP_SHARED, emu.memfd,
				 (off_t)(b->info.index * emu.buf_stride));
	long kk = k % MAX_TICKS;
	enum emu_fault fault = emu.corrupt[kk] ? EMU_CORRUPT : emu.truncate_[kk] ? EMU_TRUNCATE : EMU_OK;
	size_t n = 0;

	if (dst != MAP_FAILED) {
		n = emu_render(&emu.clip, (unsigned)(k % emu.clip.n_frames), emu.fourcc, emu.width,
			       emu.height, emu.bytesperline, dst, emu.sizeimage, emu.no_dht, fault);
		munmap(dst, emu.buf_stride);
	}
	b->info.bytesused = (uint32_t)n;
	b->info.flags = V4L2_BUF_FLAG_MAPPED | V4L2_BUF_FLAG_DONE | V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC |
			V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
	if (emu.error[kk])
		b->info.flags |= V4L2_BUF_FLAG_ERROR;
	b->info.field = V4L2_FIELD_NONE;
	b->info.sequence = (uint32_t)k;
	b->info.timestamp.tv_sec = t / 1000000000;
	b->info.timestamp.tv_usec = (t % 1000000000) / 1000;
	b->state = BUF_DONE;
	b->order = emu.order++;
}

/* Brings the device up to now: unplug/replug, and every frame whose time has come. */
static void advance(void)
{
	int64_t now = now_ns();

	if (emu.unplugged) {
		if (emu.replug_ms >= 0 && now - emu.unplug_ns >= emu.replug_ms * 1000000LL) {
			trace("replug as %s", current_path());
			emu.unplugged = false;
		}
		return;
	}
	while (emu.streaming) {
		int64_t t = tick_time(emu.tick);
		struct emu_buf *b;

		if (t > now)
			break;
		if (emu.tick == emu.unplug_at && !emu.unplug_done) {
			do_unplug(now);
			return;
		}
		b = oldest(BUF_QUEUED);
		if (b && !emu.drop[emu.tick % MAX_TICKS])
			fill(b, emu.tick, t);
		else
			trace("tick %ld dropped (%s)", emu.tick, b ? "fault" : "no buffer queued");
		emu.tick++; /* a lost frame still takes its sequence number, as in real drivers */
	}
}

static int64_t next_event_ns(void)
{
	if (emu.unplugged)
		return emu.replug_ms >= 0 ? emu.unplug_ns + emu.replug_ms * 1000000LL : now_ns() + 1000000000LL;
	if (emu.streaming)
		return tick_time(emu.tick);
	return now_ns() + 1000000000LL;
}

/* ---- ioctls ---------------------------------------------------------------------------- */

static struct emu_format *find_format(uint32_t fourcc)
{
	for (unsigned i = 0; i < emu.n_fmts; i++)
		if (emu.fmts[i].fourcc == fourcc)
			return &emu.fmts[i];
	return NULL;
}

static struct emu_size *find_size(struct emu_format *f, unsigned w, unsigned h)
{
	struct emu_size *best = &f->sizes[0];
	long best_d = -1;

	for (unsigned i = 0; i < f->n_sizes; i++) {
		long d = labs((long)f->sizes[i].w - (long)w) + labs((long)f->sizes[i].h - (long)h);
		if (best_d < 0 || d < best_d) {
			best = &f->sizes[i];
			best_d = d;
		}
	}
	return best;
}

static void fill_pix(struct v4l2_pix_format *p, uint32_t fourcc, unsigned w, unsigned h)
{
	memset(p, 0, sizeof(*p));
	p->width = w;
	p->height = h;
	p->pixelformat = fourcc;
	p->field = V4L2_FIELD_NONE;
	p->colorspace = V4L2_COLORSPACE_SRGB;
	switch (fourcc) {
	case V4L2_PIX_FMT_YUYV:
	case V4L2_PIX_FMT_UYVY:
		p->bytesperline = 2 * w;
		p->sizeimage = 2 * w * h;
		break;
	case V4L2_PIX_FMT_GREY:
		p->bytesperline = w;
		p->sizeimage = w * h;
		break;
	case V4L2_PIX_FMT_MJPEG:
		p->bytesperline = 0;
		p->sizeimage = w * h * 2 + 4096; /* worst case, as UVC drivers report */
		break;
	default: /* NV12, YU12 */
		p->bytesperline = (w + 1) & ~1u;
		p->sizeimage = p->bytesperline * h + p->bytesperline * ((h + 1) / 2);
		break;
	}
}

static int try_fmt(struct v4l2_format *f)
{
	struct emu_format *fmt;
	struct emu_size *sz;

	if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE)
		return -EINVAL;
	/* An unknown format is not an error: the driver picks one (V4L2 spec, VIDIOC_S_FMT). */
	fmt = find_format(f->fmt.pix.pixelformat);
	if (!fmt)
		fmt = &emu.fmts[0];
	sz = find_size(fmt, f->fmt.pix.width, f->fmt.pix.height);
	fill_pix(&f->fmt.pix, fmt->fourcc, sz->w, sz->h);
	return 0;
}

static int s_fmt(struct emu_fd *e, struct v4l2_format *f)
{
	int err;

	if (emu.n_bufs && emu.owner != e->fd)
		return -EBUSY;
	if (emu.n_bufs)
		return -EBUSY; /* buffers allocated: the format is locked until REQBUFS(0) */
	err = try_fmt(f);
	if (err)
		return err;
	emu.fourcc = f->fmt.pix.pixelformat;
	emu.width = f->fmt.pix.width;
	emu.height = f->fmt.pix.height;
	emu.bytesperline = f->fmt.pix.bytesperline;
	emu.sizeimage = f->fmt.pix.sizeimage;
	{
		struct emu_size *sz = find_size(find_format(emu.fourcc), emu.width, emu.height);
		bool ok = false;
		for (unsigned i = 0; i < sz->n_fps; i++)
			ok |= sz->fps[i] == emu.fps;
		if (!ok)
			emu.fps = sz->fps[0];
	}
	trace("S_FMT %.4s %ux%u @%u", (char *)&emu.fourcc, emu.width, emu.height, emu.fps);
	return 0;
}

static void default_format(void)
{
	struct v4l2_format f = { .type = V4L2_BUF_TYPE_VIDEO_CAPTURE };

	if (emu.fourcc)
		return;
	f.fmt.pix.pixelformat = emu.fmts[0].fourcc;
	f.fmt.pix.width = emu.fmts[0].sizes[0].w;
	f.fmt.pix.height = emu.fmts[0].sizes[0].h;
	try_fmt(&f);
	emu.fourcc = f.fmt.pix.pixelformat;
	emu.width = f.fmt.pix.width;
	emu.height = f.fmt.pix.height;
	emu.bytesperline = f.fmt.pix.bytesperline;
	emu.sizeimage = f.fmt.pix.sizeimage;
	emu.fps = emu.fmts[0].sizes[0].fps[0];
}

static int reqbufs(struct emu_fd *e, struct v4l2_requestbuffers *rb)
{
	long page = sysconf(_SC_PAGESIZE);

	if (rb->type != V4L2_BUF_TYPE_VIDEO_CAPTURE)
		return -EINVAL;
	rb->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
	if (rb->memory != V4L2_MEMORY_MMAP)
		return -EINVAL;
	if (emu.owner >= 0 && emu.owner != e->fd)
		return -EBUSY;
	if (emu.streaming)
		return -EBUSY;
	free_buffers();
	if (rb->count == 0)
		return 0;
	if (rb->count > MAX_BUFS)
		rb->count = MAX_BUFS;
	if (rb->count < 2)
		rb->count = 2;
	emu.buf_stride = (emu.sizeimage + (size_t)page - 1) & ~((size_t)page - 1);
	emu.memfd = memfd_create("v4l2emu", MFD_CLOEXEC);
	if (emu.memfd < 0 || ftruncate(emu.memfd, (off_t)(emu.buf_stride * rb->count)) < 0)
		return -ENOMEM;
	emu.n_bufs = rb->count;
	for (unsigned i = 0; i < emu.n_bufs; i++) {
		struct emu_buf *b = &emu.bufs[i];
		memset(b, 0, sizeof(*b));
		b->state = BUF_USER;
		b->info.index = i;
		b->info.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
		b->info.memory = V4L2_MEMORY_MMAP;
		b->info.length = (uint32_t)emu.sizeimage;
		b->info.m.offset = (uint32_t)(i * emu.buf_stride);
	}
	emu.owner = e->fd;
	trace("REQBUFS %u x %zu", rb->count, emu.sizeimage);
	return 0;
}

static int check_buf(struct v4l2_buffer *b, bool owner_ok)
{
	if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP)
		return -EINVAL;
	if (!owner_ok)
		return -EBUSY;
	if (b->index >= emu.n_bufs)
		return -EINVAL;
	return 0;
}

static void buf_out(const struct emu_buf *eb, struct v4l2_buffer *b)
{
	*b = eb->info;
	b->flags &= ~(V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE);
	b->flags |= V4L2_BUF_FLAG_MAPPED | V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
	if (eb->state == BUF_QUEUED)
		b->flags |= V4L2_BUF_FLAG_QUEUED;
	if (eb->state == BUF_DONE)
		b->flags |= V4L2_BUF_FLAG_DONE;
}

static void sleep_until(int64_t t)
{
	struct timespec ts = { .tv_sec = t / 1000000000, .tv_nsec = t % 1000000000 };
	clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
}

/* Called with the lock held; may drop it while a blocking DQBUF waits. */
static int dqbuf(struct emu_fd *e, struct v4l2_buffer *b)
{
	int err = check_buf(b, emu.owner == e->fd);
	struct emu_buf *eb;
	unsigned gen = e->generation;

	if (err && err != -EINVAL)
		return err;
	if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP)
		return -EINVAL;
	for (;;) {
		if (e->generation != emu.generation) {
			if (e->eio_pending) {
				e->eio_pending = false;
				return -EIO;
			}
			return -ENODEV;
		}
		if (!emu.streaming)
			return -EINVAL;
		eb = oldest(BUF_DONE);
		if (eb)
			break;
		if (!oldest(BUF_QUEUED))
			return -EINVAL; /* nothing queued: would block forever */
		if (e->nonblock)
			return -EAGAIN;
		{
			int64_t t = next_event_ns();
			pthread_mutex_unlock(&emu_lock);
			sleep_until(t);
			pthread_mutex_lock(&emu_lock);
			advance();
			if (gen != emu.generation) {
				e->eio_pending = false;
				return -EIO; /* blocked at the moment of the unplug */
			}
		}
	}
	eb->state = BUF_USER;
	buf_out(eb, b);
	b->flags &= ~V4L2_BUF_FLAG_DONE;
	if (eb->info.flags & V4L2_BUF_FLAG_ERROR)
		b->flags |= V4L2_BUF_FLAG_ERROR;
	return 0;
}

static struct emu_ctrl *find_ctrl(uint32_t id, bool next)
{
	struct emu_ctrl *best = NULL;

	for (unsigned i = 0; i < emu.n_ctrls; i++) {
		if (!next && emu.ctrls[i].id == id)
			return &emu.ctrls[i];
		if (next && emu.ctrls[i].id > id && (!best || emu.ctrls[i].id < best->id))
			best = &emu.ctrls[i];
	}
	return best;
}

/* Auto exposure and white balance "drift" while they are on, as a real camera's do. */
static int32_t ctrl_value(const struct emu_ctrl *c)
{
	const struct emu_ctrl *ae = find_ctrl(V4L2_CID_EXPOSURE_AUTO, false);
	const struct emu_ctrl *awb = find_ctrl(V4L2_CID_AUTO_WHITE_BALANCE, false);

	if (c->id == V4L2_CID_EXPOSURE_ABSOLUTE && ae->value != V4L2_EXPOSURE_MANUAL)
		return c->value + (int32_t)(emu.tick % 16);
	if (c->id == V4L2_CID_WHITE_BALANCE_TEMPERATURE && awb->value)
		return c->value + (int32_t)(emu.tick % 32) * 10;
	return c->value;
}

static uint32_t ctrl_flags(const struct emu_ctrl *c)
{
	const struct emu_ctrl *ae = find_ctrl(V4L2_CID_EXPOSURE_AUTO, false);
	const struct emu_ctrl *awb = find_ctrl(V4L2_CID_AUTO_WHITE_BALANCE, false);

	if ((c->id == V4L2_CID_EXPOSURE_ABSOLUTE && ae->value != V4L2_EXPOSURE_MANUAL) ||
	    (c->id == V4L2_CID_WHITE_BALANCE_TEMPERATURE && awb->value))
		return V4L2_CTRL_FLAG_INACTIVE;
	return 0;
}

static int set_ctrl(uint32_t id, int32_t value)
{
	struct emu_ctrl *c = find_ctrl(id, false);

	if (!c)
		return -EINVAL;
	if (value < c->min || value > c->max)
		return -ERANGE;
	/* uvcvideo: exposure modes the camera lacks (0 auto, 2 shutter priority) are EINVAL. */
	if (id == V4L2_CID_EXPOSURE_AUTO && value != V4L2_EXPOSURE_MANUAL && value != V4L2_EXPOSURE_APERTURE_PRIORITY)
		return -EINVAL;
	if (ctrl_flags(c) & V4L2_CTRL_FLAG_INACTIVE)
		return -EACCES;
	c->value = value;
	trace("control %s = %d", c->name, value);
	return 0;
}

static int queryctrl(struct v4l2_queryctrl *q)
{
	bool next = q->id & V4L2_CTRL_FLAG_NEXT_CTRL;
	struct emu_ctrl *c = find_ctrl(q->id & ~(V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND), next);

	if (!c)
		return -EINVAL;
	memset(q, 0, sizeof(*q));
	q->id = c->id;
	q->type = c->type;
	snprintf((char *)q->name, sizeof(q->name), "%s", c->name);
	q->minimum = c->min;
	q->maximum = c->max;
	q->step = c->step;
	q->default_value = c->def;
	q->flags = ctrl_flags(c);
	return 0;
}

static int query_ext_ctrl(struct v4l2_query_ext_ctrl *q)
{
	struct v4l2_queryctrl qc = { .id = q->id };
	int err = queryctrl(&qc);

	if (err)
		return err;
	memset(q, 0, sizeof(*q));
	q->id = qc.id;
	q->type = qc.type;
	memcpy(q->name, qc.name, sizeof(q->name));
	q->minimum = qc.minimum;
	q->maximum = qc.maximum;
	q->step = (uint64_t)qc.step;
	q->default_value = qc.default_value;
	q->flags = qc.flags;
	q->elem_size = 4;
	q->elems = 1;
	return 0;
}

static int querymenu(struct v4l2_querymenu *m)
{
	static const char *const plf[] = { "Disabled", "50 Hz", "60 Hz" };
	static const char *const ae[] = { NULL, "Manual Mode", NULL, "Aperture Priority Mode" };
	const char *name = NULL;

	if (m->id == V4L2_CID_POWER_LINE_FREQUENCY && m->index < 3)
		name = plf[m->index];
	else if (m->id == V4L2_CID_EXPOSURE_AUTO && m->index < 4)
		name = ae[m->index];
	if (!name)
		return -EINVAL;
	snprintf((char *)m->name, sizeof(m->name), "%s", name);
	return 0;
}

static int ext_ctrls(struct v4l2_ext_controls *ec, bool set, bool try_only)
{
	for (unsigned i = 0; i < ec->count; i++) {
		struct emu_ctrl *c = find_ctrl(ec->controls[i].id, false);
		int err;

		if (!c) {
			ec->error_idx = i;
			return -EINVAL;
		}
		if (!set) {
			ec->controls[i].value = ctrl_value(c);
			continue;
		}
		if (try_only)
			continue;
		err = set_ctrl(c->id, ec->controls[i].value);
		if (err) {
			ec->error_idx = i;
			return err;
		}
	}
	return 0;
}

static int parm(struct v4l2_streamparm *p, bool set)
{
	struct emu_size *sz;
	unsigned want;

	if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE)
		return -EINVAL;
	default_format();
	sz = find_size(find_format(emu.fourcc), emu.width, emu.height);
	if (set) {
		struct v4l2_fract t = p->parm.capture.timeperframe;
		if (emu.no_sparm)
			return -EINVAL;
		if (emu.streaming)
			return -EBUSY;
		want = t.numerator ? (t.denominator + t.numerator / 2) / t.numerator : sz->fps[0];
		emu.fps = sz->fps[0];
		for (unsigned i = 0; i < sz->n_fps; i++)
			if (abs((int)sz->fps[i] - (int)want) < abs((int)emu.fps - (int)want))
				emu.fps = sz->fps[i];
		trace("S_PARM %u fps (asked %u)", emu.fps, want);
	}
	memset(&p->parm, 0, sizeof(p->parm));
	p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
	p->parm.capture.timeperframe.numerator = 1;
	p->parm.capture.timeperframe.denominator = emu.fps;
	p->parm.capture.readbuffers = 0;
	return 0;
}

static int do_ioctl(struct emu_fd *e, unsigned long req, void *arg)
{
	if (e->generation != emu.generation) {
		if (req == VIDIOC_DQBUF && e->eio_pending) {
			e->eio_pending = false;
			return -EIO;
		}
		return -ENODEV;
	}
	default_format();
	switch (req) {
	case VIDIOC_QUERYCAP: {
		struct v4l2_capability *c = arg;
		memset(c, 0, sizeof(*c));
		snprintf((char *)c->driver, sizeof(c->driver), "uvcvideo");
		snprintf((char *)c->card, sizeof(c->card), "%s", emu.card);
		snprintf((char *)c->bus_info, sizeof(c->bus_info), "%s", emu.bus);
		c->version = (6 << 16) | (1 << 8);
		c->device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING | V4L2_CAP_EXT_PIX_FORMAT;
		c->capabilities = c->device_caps | V4L2_CAP_DEVICE_CAPS | V4L2_CAP_META_CAPTURE;
		return 0;
	}
	case VIDIOC_ENUM_FMT: {
		struct v4l2_fmtdesc *d = arg;
		uint32_t idx = d->index, type = d->type;
		if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE || idx >= emu.n_fmts)
			return -EINVAL;
		memset(d, 0, sizeof(*d));
		d->index = idx;
		d->type = type;
		d->pixelformat = emu.fmts[idx].fourcc;
		d->flags = d->pixelformat == V4L2_PIX_FMT_MJPEG ? V4L2_FMT_FLAG_COMPRESSED : 0;
		snprintf((char *)d->description, sizeof(d->description), "%.4s", (char *)&d->pixelformat);
		return 0;
	}
	case VIDIOC_ENUM_FRAMESIZES: {
		struct v4l2_frmsizeenum *s = arg;
		struct emu_format *f = find_format(s->pixel_format);
		if (!f || s->index >= f->n_sizes)
			return -EINVAL;
		s->type = V4L2_FRMSIZE_TYPE_DISCRETE;
		s->discrete.width = f->sizes[s->index].w;
		s->discrete.height = f->sizes[s->index].h;
		return 0;
	}
	case VIDIOC_ENUM_FRAMEINTERVALS: {
		struct v4l2_frmivalenum *iv = arg;
		struct emu_format *f = find_format(iv->pixel_format);
		struct emu_size *sz = NULL;
		for (unsigned i = 0; f && i < f->n_sizes; i++)
			if (f->sizes[i].w == iv->width && f->sizes[i].h == iv->height)
				sz = &f->sizes[i];
		if (!sz || iv->index >= sz->n_fps)
			return -EINVAL;
		iv->type = V4L2_FRMIVAL_TYPE_DISCRETE;
		iv->discrete.numerator = 1;
		iv->discrete.denominator = sz->fps[iv->index];
		return 0;
	}
	case VIDIOC_G_FMT: {
		struct v4l2_format *f = arg;
		if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE)
			return -EINVAL;
		fill_pix(&f->fmt.pix, emu.fourcc, emu.width, emu.height);
		return 0;
	}
	case VIDIOC_TRY_FMT:
		return try_fmt(arg);
	case VIDIOC_S_FMT:
		return s_fmt(e, arg);
	case VIDIOC_G_PARM:
		return parm(arg, false);
	case VIDIOC_S_PARM:
		return parm(arg, true);
	case VIDIOC_REQBUFS:
		return reqbufs(e, arg);
	case VIDIOC_QUERYBUF: {
		struct v4l2_buffer *b = arg;
		int err = check_buf(b, true);
		if (err)
			return err;
		buf_out(&emu.bufs[b->index], b);
		return 0;
	}
	case VIDIOC_QBUF: {
		struct v4l2_buffer *b = arg;
		int err = check_buf(b, emu.owner == e->fd);
		if (err)
			return err;
		if (emu.bufs[b->index].state != BUF_USER)
			return -EINVAL;
		emu.bufs[b->index].state = BUF_QUEUED;
		emu.bufs[b->index].order = emu.order++;
		buf_out(&emu.bufs[b->index], b);
		return 0;
	}
	case VIDIOC_DQBUF:
		return dqbuf(e, arg);
	case VIDIOC_STREAMON:
	case VIDIOC_STREAMOFF: {
		int *type = arg;
		if (*type != V4L2_BUF_TYPE_VIDEO_CAPTURE)
			return -EINVAL;
		if (emu.owner != e->fd)
			return emu.n_bufs ? -EBUSY : -EINVAL;
		if (req == VIDIOC_STREAMON) {
			if (!emu.streaming) {
				emu.streaming = true;
				emu.start_ns = now_ns();
				emu.tick = 0;
				trace("STREAMON %.4s %ux%u @%u", (char *)&emu.fourcc, emu.width, emu.height, emu.fps);
			}
			return 0;
		}
		emu.streaming = false;
		for (unsigned i = 0; i < emu.n_bufs; i++)
			emu.bufs[i].state = BUF_USER;
		return 0;
	}
	case VIDIOC_QUERYCTRL:
		return queryctrl(arg);
	case VIDIOC_QUERY_EXT_CTRL:
		return query_ext_ctrl(arg);
	case VIDIOC_QUERYMENU:
		return querymenu(arg);
	case VIDIOC_G_CTRL: {
		struct v4l2_control *c = arg;
		struct emu_ctrl *ec = find_ctrl(c->id, false);
		if (!ec)
			return -EINVAL;
		c->value = ctrl_value(ec);
		return 0;
	}
	case VIDIOC_S_CTRL: {
		struct v4l2_control *c = arg;
		return set_ctrl(c->id, c->value);
	}
	case VIDIOC_G_EXT_CTRLS:
		return ext_ctrls(arg, false, false);
	case VIDIOC_S_EXT_CTRLS:
		return ext_ctrls(arg, true, false);
	case VIDIOC_TRY_EXT_CTRLS:
		return ext_ctrls(arg, true, true);
	case VIDIOC_ENUMINPUT: {
		struct v4l2_input *in = arg;
		if (in->index != 0)
			return -EINVAL;
		memset(in, 0, sizeof(*in));
		snprintf((char *)in->name, sizeof(in->name), "Camera 1");
		in->type = V4L2_INPUT_TYPE_CAMERA;
		return 0;
	}
	case VIDIOC_G_INPUT:
		*(int *)arg = 0;
		return 0;
	case VIDIOC_S_INPUT:
		return *(int *)arg == 0 ? 0 : -EINVAL;
	default:
		return -ENOTTY;
	}
}

/* ---- the interposed calls ------------------------------------------------------------- */

static int emu_open(const char *path, int flags)
{
	int fd;

	pthread_mutex_lock(&emu_lock);
	advance();
	if (strcmp(path, current_path()) != 0 || emu.unplugged) {
		pthread_mutex_unlock(&emu_lock);
		errno = ENOENT;
		return -1;
	}
	fd = real_open("/dev/null", O_RDWR | (flags & O_CLOEXEC));
	if (fd >= 0) {
		struct emu_fd *slot = NULL;
		for (int i = 0; !slot && i < MAX_FDS; i++)
			if (emu.fds[i].fd < 0)
				slot = &emu.fds[i];
		if (!slot) {
			real_close(fd);
			pthread_mutex_unlock(&emu_lock);
			errno = EMFILE;
			return -1;
		}
		*slot = (struct emu_fd){ .fd = fd, .generation = emu.generation,
					 .nonblock = (flags & O_NONBLOCK) != 0 };
	}
	trace("open %s -> %d", path, fd);
	pthread_mutex_unlock(&emu_lock);
	return fd;
}

static bool is_video_path(const char *path)
{
	ensure_init();
	return emu.ready && path && !strncmp(path, "/dev/video", 10);
}

static int route_open(const char *path, int flags, mode_t mode)
{
	if (is_video_path(path)) {
		/* Our node (when present) is the emulator; other /dev/video* do not exist. */
		return emu_open(path, flags);
	}
	if (!real_open)
		real_open = (int (*)(const char *, int, ...))dlsym(RTLD_NEXT, "open");
	return real_open(path, flags, mode);
}

int open(const char *path, int flags, ...)
{
	mode_t mode = 0;

	if (flags & (O_CREAT | __O_TMPFILE)) {
		va_list ap;
		va_start(ap, flags);
		mode = va_arg(ap, mode_t);
		va_end(ap);
	}
	return route_open(path, flags, mode);
}

int open64(const char *path, int flags, ...) __attribute__((alias("open")));

int __open_2(const char *path, int flags);
int __open_2(const char *path, int flags)
{
	return route_open(path, flags, 0);
}
int __open64_2(const char *path, int flags) __attribute__((alias("__open_2")));

int openat(int dirfd, const char *path, int flags, ...)
{
	mode_t mode = 0;
	static int (*real_openat)(int, const char *, int, ...);

	if (flags & (O_CREAT | __O_TMPFILE)) {
		va_list ap;
		va_start(ap, flags);
		mode = va_arg(ap, mode_t);
		va_end(ap);
	}
	if (path[0] == '/' && is_video_path(path))
		return emu_open(path, flags);
	if (!real_openat)
		real_openat = (int (*)(int, const char *, int, ...))dlsym(RTLD_NEXT, "openat");
	return real_openat(dirfd, path, flags, mode);
}
int openat64(int dirfd, const char *path, int flags, ...) __attribute__((alias("openat")));

int close(int fd)
{
	struct emu_fd *e;

	ensure_init();
	if (!emu.ready)
		return real_close(fd);
	pthread_mutex_lock(&emu_lock);
	e = find_fd(fd);
	if (e) {
		trace("close %d", fd);
		if (emu.owner == fd && e->generation == emu.generation)
			free_buffers(); /* the last user of the buffers: the driver releases them */
		e->fd = -1;
	}
	pthread_mutex_unlock(&emu_lock);
	return real_close(fd);
}

int ioctl(int fd, unsigned long req, ...)
{
	va_list ap;
	void *arg;
	struct emu_fd *e;
	int r;

	va_start(ap, req);
	arg = va_arg(ap, void *);
	va_end(ap);
	ensure_init();
	if (!emu.ready)
		return real_ioctl(fd, req, arg);
	pthread_mutex_lock(&emu_lock);
	e = find_fd(fd);
	if (!e) {
		pthread_mutex_unlock(&emu_lock);
		return real_ioctl(fd, req, arg);
	}
	advance();
	r = do_ioctl(e, req, arg);
	trace("ioctl %d %08lx -> %d", fd, req, r);
	pthread_mutex_unlock(&emu_lock);
	if (r < 0) {
		errno = -r;
		return -1;
	}
	return 0;
}

void *mmap(void *addr, size_t len, int prot, int flags, int fd, off_t off)
{
	struct emu_fd *e;
	void *p;

	if (!real_mmap)
		real_mmap = (void *(*)(void *, size_t, int, int, int, off_t))dlsym(RTLD_NEXT, "mmap");
	if (fd < 0)
		return real_mmap(addr, len, prot, flags, fd, off);
	ensure_init();
	if (!emu.ready)
		return real_mmap(addr, len, prot, flags, fd, off);
	pthread_mutex_lock(&emu_lock);
	e = find_fd(fd);
	if (!e) {
		pthread_mutex_unlock(&emu_lock);
		return real_mmap(addr, len, prot, flags, fd, off);
	}
	if (e->generation != emu.generation) {
		pthread_mutex_unlock(&emu_lock);
		errno = ENODEV;
		return MAP_FAILED;
	}
	if (emu.memfd < 0 || !(flags & MAP_SHARED) || off < 0 || off % (off_t)emu.buf_stride ||
	    (size_t)off / emu.buf_stride >= emu.n_bufs || len > emu.buf_stride) {
		pthread_mutex_unlock(&emu_lock);
		errno = EINVAL;
		return MAP_FAILED;
	}
	p = real_mmap(addr, len, prot, flags, emu.memfd, off);
	trace("mmap offset %ld -> %p", (long)off, p);
	pthread_mutex_unlock(&emu_lock);
	return p;
}
void *mmap64(void *addr, size_t len, int prot, int flags, int fd, off_t off) __attribute__((alias("mmap")));

static short emu_revents(struct emu_fd *e, short events)
{
	if (e->generation != emu.generation)
		return POLLERR | POLLHUP;
	if (!emu.streaming || (!oldest(BUF_QUEUED) && !oldest(BUF_DONE)))
		return POLLERR; /* V4L2: nothing streaming or nothing queued */
	if (oldest(BUF_DONE))
		return (short)(events & (POLLIN | POLLRDNORM));
	return 0;
}

int poll(struct pollfd *fds, nfds_t n, int timeout_ms)
{
	int64_t deadline;
	bool any = false;

	ensure_init();
	if (!emu.ready)
		return real_poll(fds, n, timeout_ms);
	pthread_mutex_lock(&emu_lock);
	for (nfds_t i = 0; i < n; i++)
		any |= find_fd(fds[i].fd) != NULL;
	pthread_mutex_unlock(&emu_lock);
	if (!any)
		return real_poll(fds, n, timeout_ms);
	deadline = timeout_ms < 0 ? -1 : now_ns() + (int64_t)timeout_ms * 1000000;
	for (;;) {
		int ready = 0;
		int64_t wake, now;

		pthread_mutex_lock(&emu_lock);
		advance();
		for (nfds_t i = 0; i < n; i++) {
			struct emu_fd *e = find_fd(fds[i].fd);
			if (e)
				fds[i].revents = emu_revents(e, fds[i].events);
			else if (fds[i].fd >= 0) {
				struct pollfd one = fds[i];
				fds[i].revents = real_poll(&one, 1, 0) > 0 ? one.revents : 0;
			} else
				fds[i].revents = 0;
			ready += fds[i].revents != 0;
		}
		wake = next_event_ns();
		pthread_mutex_unlock(&emu_lock);
		now = now_ns();
		if (ready || (deadline >= 0 && now >= deadline))
			return ready;
		if (n > 1 && wake > now + 2000000)
			wake = now + 2000000; /* other fds: look again soon */
		if (deadline >= 0 && wake > deadline)
			wake = deadline;
		sleep_until(wake);
	}
}

int select(int nfds, fd_set *rd, fd_set *wr, fd_set *ex, struct timeval *tv)
{
	struct pollfd pfds[FD_SETSIZE];
	nfds_t n = 0;
	bool any = false;
	int r, count = 0;

	ensure_init();
	if (!emu.ready || nfds > FD_SETSIZE)
		return real_select(nfds, rd, wr, ex, tv);
	pthread_mutex_lock(&emu_lock);
	for (int fd = 0; fd < nfds; fd++) {
		short ev = (short)((rd && FD_ISSET(fd, rd) ? POLLIN : 0) | (wr && FD_ISSET(fd, wr) ? POLLOUT : 0) |
				   (ex && FD_ISSET(fd, ex) ? POLLPRI : 0));
		if (!ev)
			continue;
		any |= find_fd(fd) != NULL;
		pfds[n++] = (struct pollfd){ .fd = fd, .events = ev };
	}
	pthread_mutex_unlock(&emu_lock);
	if (!any)
		return real_select(nfds, rd, wr, ex, tv);
	r = poll(pfds, n, tv ? (int)(tv->tv_sec * 1000 + tv->tv_usec / 1000) : -1);
	if (r < 0)
		return r;
	if (rd)
		FD_ZERO(rd);
	if (wr)
		FD_ZERO(wr);
	if (ex)
		FD_ZERO(ex);
	for (nfds_t i = 0; i < n; i++) {
		short re = pfds[i].revents;
		if (rd && (re & (POLLIN | POLLERR | POLLHUP))) {
			FD_SET(pfds[i].fd, rd);
			count++;
		}
		if (wr && (re & POLLOUT)) {
			FD_SET(pfds[i].fd, wr);
			count++;
		}
		if (ex && (re & (POLLPRI | POLLERR))) {
			FD_SET(pfds[i].fd, ex);
			count++;
		}
	}
	return count;
}

/* Clients check that the node is a character device of the video4linux major (81). */
static void fake_stat(struct stat *st)
{
	memset(st, 0, sizeof(*st));
	st->st_mode = S_IFCHR | 0660;
	st->st_rdev = makedev(81, 0);
	st->st_nlink = 1;
}

int stat(const char *path, struct stat *st)
{
	if (is_video_path(path)) {
		bool here;
		pthread_mutex_lock(&emu_lock);
		advance();
		here = !emu.unplugged && !strcmp(path, current_path());
		pthread_mutex_unlock(&emu_lock);
		if (!here) {
			errno = ENOENT;
			return -1;
		}
		fake_stat(st);
		return 0;
	}
	return real_stat(path, st);
}
int stat64(const char *path, struct stat64 *st)
{
	return stat(path, (struct stat *)st); /* the same layout on 64-bit Linux */
}

int fstat(int fd, struct stat *st)
{
	bool ours;

	ensure_init();
	if (!emu.ready)
		return real_fstat(fd, st);
	pthread_mutex_lock(&emu_lock);
	ours = find_fd(fd) != NULL;
	pthread_mutex_unlock(&emu_lock);
	if (!ours)
		return real_fstat(fd, st);
	fake_stat(st);
	return 0;
}
int fstat64(int fd, struct stat64 *st)
{
	return fstat(fd, (struct stat *)st);
}

/* ... and look the node up in sysfs (v4l-utils' media-info reads the uevent file). */
FILE *fopen(const char *path, const char *mode)
{
	static FILE *(*real_fopen)(const char *, const char *);
	static const char uevent[] = "MAJOR=81\nMINOR=0\nDEVNAME=video0\n";

	if (!real_fopen)
		real_fopen = (FILE * (*)(const char *, const char *)) dlsym(RTLD_NEXT, "fopen");
	/* Not ensure_init() first: init itself reads the clip with fopen. */
	if (!strcmp(path, "/sys/dev/char/81:0/uevent") && (ensure_init(), emu.ready))
	{
		/* A real fd: libstdc++'s ifstream reads through fileno(). */
		int fd = memfd_create("uevent", MFD_CLOEXEC);
		if (fd >= 0 && write(fd, uevent, sizeof(uevent) - 1) == (ssize_t)sizeof(uevent) - 1 &&
		    lseek(fd, 0, SEEK_SET) == 0)
			return fdopen(fd, "r");
		if (fd >= 0)
			real_close(fd);
		return NULL;
	}
	return real_fopen(path, mode);
}
FILE *fopen64(const char *path, const char *mode)
{
	return fopen(path, mode);
}
