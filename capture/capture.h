/* SPDX-License-Identifier: MIT */
/* capture: frames from a V4L2 device, libcamera, or a recorded clip; Y4M reading and writing;
 * pixel-format conversion to luma; the frame ring between the capture thread and its consumer. */
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "common/frame.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- sources ------------------------------------------------------------------------- */

struct cap_source; /* opaque; defined in cap_backend.h */

enum cap_pixfmt {
	CAP_FMT_ANY = 0, /* let the source choose */
	CAP_FMT_GREY,
	CAP_FMT_YUYV,
	CAP_FMT_UYVY,
	CAP_FMT_NV12,
	CAP_FMT_YU12,
	CAP_FMT_MJPEG,
};

struct cap_config {
	/* "v4l2:/dev/video0?size=640x480&fps=30&format=mjpeg", "libcamera:<id>",
	 * "file:take.y4m?realtime=1&loop=1". URI parameters override the fields below. */
	const char *uri;
	unsigned width, height, fps;   /* 0: what the source offers (v4l2: 640x480 at 30) */
	enum cap_pixfmt format;        /* CAP_FMT_ANY: best match for size and fps */
	unsigned n_buffers;            /* v4l2 mmap buffers, 0: 4 */
	bool half_scale;               /* MJPEG decoded at 1/2 scale ("half=1") */
	bool lock_exposure;            /* lock auto exposure and white balance after settling ("lock=1") */
	unsigned settle_ms;            /* how long auto exposure runs before the lock, 0: 1500 ("settle_ms=") */
	const char *controls;          /* "name=value,name=value" set after opening ("controls=") */
	unsigned reconnect_ms;         /* how often a lost device is looked for, 0: 200 */
};

/* Counters since cap_open; every skipped frame lands in exactly one of them. */
struct cap_stats {
	uint64_t frames;        /* frames handed out */
	uint64_t dropped;       /* sequence gaps (frames the driver or the ring never delivered) */
	uint64_t corrupt;       /* undecodable (corrupt or truncated JPEG) frames skipped */
	uint64_t error_buffers; /* buffers the driver flagged as errors, or empty ones, skipped */
	uint64_t disconnects;   /* times the device vanished */
	uint64_t reconnects;    /* times it came back and streaming resumed */
};

/* Returns 0 and sets *out, or a negative errno (logged). */
int cap_open(const struct cap_config *cfg, struct cap_source **out);
/* Waits up to timeout_ms (-1: forever) for the next good frame. The frame is borrowed until
 * cap_release(); at most one frame is out at a time.
 * Returns 0; -EAGAIN on timeout; -ENODEV once when the device vanished (the source keeps
 * looking for it; the first frame after its return has FRAME_GAP set); -ENODATA at the end of
 * a clip; or another negative errno (logged). Thread: the one capture thread. */
int cap_next(struct cap_source *src, int timeout_ms, const struct frame **out);
void cap_release(struct cap_source *src, const struct frame *frame);
void cap_close(struct cap_source *src); /* NULL is fine */

void cap_get_stats(const struct cap_source *src, struct cap_stats *out);
/* What was opened, e.g. "v4l2 /dev/video0 (UVC Camera) MJPEG 640x480 30/1 fps". */
const char *cap_describe(const struct cap_source *src);
/* True for cameras and paced clips (frames come whether or not they are taken), false for
 * clips read as fast as they are asked for. */
bool cap_is_live(const struct cap_source *src);
/* Nominal frame rate as a fraction; 0/0 when unknown. */
void cap_frame_rate(const struct cap_source *src, unsigned *num, unsigned *den);

/* Sets a control by name ("exposure_auto", "power_line_frequency", ...).
 * Returns 0, -ENOENT (no such control), -ENOTSUP (the source has no controls), or a negative errno. */
int cap_set_control(struct cap_source *src, const char *name, long value);
int cap_get_control(struct cap_source *src, const char *name, long *value);

const char *cap_pixfmt_name(enum cap_pixfmt fmt);
/* "mjpeg", "yuyv", "grey"/"gray", "uyvy", "nv12", "yu12"/"i420"; CAP_FMT_ANY if unknown. */
enum cap_pixfmt cap_pixfmt_parse(const char *name);

/* ---- devices ------------------------------------------------------------------------- */

/* Writes a human-readable listing of every camera (V4L2 devices /dev/video0..63 with card,
 * bus, formats, sizes, intervals and controls; libcamera cameras) to fp.
 * Returns the number of cameras found, or a negative errno. */
struct cap_listing_options {
	bool controls;  /* list controls too */
};
int cap_list_devices(void *fp /* FILE * */, const struct cap_listing_options *opt);

/* ---- pixel formats ------------------------------------------------------------------- */

/* Luma from packed 4:2:2 (YUYV: Y at even bytes; UYVY: Y at odd bytes), copied exactly. */
void cap_luma_from_yuyv(const uint8_t *src, size_t src_stride, unsigned width, unsigned height,
			uint8_t *dst, size_t dst_stride);
void cap_luma_from_uyvy(const uint8_t *src, size_t src_stride, unsigned width, unsigned height,
			uint8_t *dst, size_t dst_stride);
/* Copies a plane (GREY, or the Y plane of NV12/YU12). */
void cap_copy_plane(const uint8_t *src, size_t src_stride, unsigned width, unsigned height,
		    uint8_t *dst, size_t dst_stride);

struct cap_mjpeg; /* opaque JPEG decoder with its scratch memory */
struct cap_mjpeg *cap_mjpeg_create(void);
void cap_mjpeg_destroy(struct cap_mjpeg *dec);
/* Decodes a JPEG (with or without Huffman tables) straight to its luma at 1/scale_den
 * (1 or 2) into dst. *width, *height in: capacity of dst (dst_stride x *height); out: size.
 * Returns 0, -EBADMSG (corrupt or truncated: the caller skips the frame), or -EOVERFLOW
 * (bigger than dst). Never logs: the caller counts. */
int cap_mjpeg_decode_gray(struct cap_mjpeg *dec, const uint8_t *jpeg, size_t len, unsigned scale_den,
			  uint8_t *dst, size_t dst_stride, unsigned *width, unsigned *height);
/* Size of the image in a JPEG header (fast, no decode). Returns 0 or -EBADMSG. */
int cap_mjpeg_peek_size(struct cap_mjpeg *dec, const uint8_t *jpeg, size_t len, unsigned *width,
			unsigned *height);
/* True if the JPEG has no DHT segment before its first scan (typical of UVC webcams). */
bool cap_mjpeg_lacks_huffman(const uint8_t *jpeg, size_t len);

/* ---- YUV4MPEG2 ----------------------------------------------------------------------- */

enum cap_y4m_chroma {
	CAP_Y4M_MONO,
	CAP_Y4M_420, /* 420jpeg, 420mpeg2, 420paldv, 420 */
	CAP_Y4M_422,
	CAP_Y4M_444,
	CAP_Y4M_444ALPHA,
};

struct cap_y4m_header {
	unsigned width, height;
	unsigned fps_num, fps_den;     /* F; 25:1 when absent */
	unsigned aspect_num, aspect_den; /* A; 0:0 unknown */
	char interlace;                /* I: 'p', 't', 'b', 'm', or '?' */
	enum cap_y4m_chroma chroma;
	size_t header_bytes;           /* including the '\n' */
	size_t frame_bytes;            /* one frame's planes, without its FRAME line */
	size_t chroma_width, chroma_height; /* of each chroma plane; 0 for mono */
};

/* Parses the stream header at the start of data. Returns 0; -EAGAIN if data ends before the
 * header's newline (read more); -EINVAL with a message in err ("byte 17: ...") naming the
 * byte offset. Unknown X tokens are ignored. */
int cap_y4m_parse_header(const uint8_t *data, size_t len, struct cap_y4m_header *hdr, char *err,
			 size_t err_len);
/* Parses a "FRAME[ params]\n" line at data. Sets *line_bytes and, if the frame carries
 * "Xts=<ns>", *ts_ns and *has_ts. Returns 0, -EAGAIN (no newline yet), or -EINVAL (message in
 * err with the offset relative to data). */
int cap_y4m_parse_frame_line(const uint8_t *data, size_t len, size_t *line_bytes, int64_t *ts_ns,
			     bool *has_ts, char *err, size_t err_len);

/* Walks a whole clip in memory: header, then each frame. Calls fn for each complete frame
 * (luma points into data); a truncated last frame is reported in err and not passed.
 * Returns the number of complete frames, or -EINVAL (message in err: byte offset, frame). */
typedef int cap_y4m_frame_fn(void *ctx, const struct cap_y4m_header *hdr, const uint8_t *planes,
			     int64_t ts_ns, bool has_ts);
long cap_y4m_scan(const uint8_t *data, size_t len, cap_y4m_frame_fn *fn, void *ctx, char *err,
		  size_t err_len);

/* Writer: mono or 4:2:0 with per-frame "FRAME Xts=<ns>" timestamps. The file is written
 * under a temporary name beside path and renamed on close, so a failed recording never
 * replaces an existing file; each frame is flushed when written, so after a crash the
 * temporary file (".<name>.tmp.XXXXXX") is readable up to the last complete frame.
 * path "-" writes to stdout. */
struct cap_y4m_writer;
struct cap_y4m_writer_config {
	unsigned width, height;
	unsigned fps_num, fps_den;     /* 0/0: 30/1 */
	bool color;                    /* 4:2:0 (chroma from the frame, or neutral 128) instead of mono */
	bool timestamps;               /* write Xts=<ns> on every FRAME line */
};
/* Returns 0 or a negative errno (logged). */
int cap_y4m_writer_open(const char *path, const struct cap_y4m_writer_config *cfg,
			struct cap_y4m_writer **out);
/* The frame must have the writer's size. Returns 0 or a negative errno (logged). */
int cap_y4m_writer_write(struct cap_y4m_writer *w, const struct frame *f);
/* Commits the file (flush, fsync, rename). Returns 0 or a negative errno (logged); always frees w. */
int cap_y4m_writer_close(struct cap_y4m_writer *w);
/* Removes the temporary file and frees w; NULL is fine. */
void cap_y4m_writer_abort(struct cap_y4m_writer *w);
uint64_t cap_y4m_writer_frames(const struct cap_y4m_writer *w);

/* ---- between threads ----------------------------------------------------------------- */

/* A bounded single-producer/single-consumer ring of frames with preallocated luma (and
 * optional chroma) storage. The producer never waits for the consumer: when the ring is full
 * the oldest queued frame is dropped and counted (and added to the next frame's `dropped`).
 * The lock is held only to move indices, never while copying or while the consumer works.
 * No allocation after create. */
struct cap_ring;
struct cap_ring *cap_ring_create(unsigned capacity, unsigned max_width, unsigned max_height,
				 bool chroma);
void cap_ring_destroy(struct cap_ring *ring); /* NULL is fine */
/* Copies f into the ring. Returns 0, or -EOVERFLOW if f is larger than the ring's frames.
 * Thread: producer. */
int cap_ring_push(struct cap_ring *ring, const struct frame *f);
/* For clips, where every frame counts: waits up to timeout_ms while the ring is full instead
 * of dropping. Returns 0, -EAGAIN (still full), or -EOVERFLOW. Thread: producer. */
int cap_ring_push_wait(struct cap_ring *ring, const struct frame *f, int timeout_ms);
/* Marks the end of the stream: cap_ring_pop returns -EPIPE once the ring is empty. */
void cap_ring_close_producer(struct cap_ring *ring);
/* Waits up to timeout_ms (-1 forever) for the oldest frame; borrowed until cap_ring_release.
 * Returns 0, -EAGAIN on timeout, -EPIPE after the producer closed and the ring drained.
 * Thread: consumer. */
int cap_ring_pop(struct cap_ring *ring, int timeout_ms, const struct frame **out);
void cap_ring_release(struct cap_ring *ring, const struct frame *f);
uint64_t cap_ring_dropped(const struct cap_ring *ring);

#ifdef __cplusplus
}
#endif
