/* SPDX-License-Identifier: MIT */
/* cap_y4m: YUV4MPEG2 parsing on byte buffers (fuzzable, errors with byte offsets) and the
 * recording writer (mono or 4:2:0, "FRAME Xts=<ns>" timestamps, flushed frame by frame). */
#include "capture/capture.h"

#include <errno.h>
#include <inttypes.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "capture"
#include "common/atomic_file.h"
#include "common/log.h"
#include "common/xalloc.h"

#define Y4M_MAGIC "YUV4MPEG2"
#define Y4M_MAX_DIM 16384
#define Y4M_MAX_LINE 4096 /* a header or FRAME line longer than this is malformed */

static int fail(char *err, size_t err_len, size_t offset, const char *fmt, ...)
	__attribute__((format(printf, 4, 5)));
static int fail(char *err, size_t err_len, size_t offset, const char *fmt, ...)
{
	va_list ap;
	int n;

	if (err && err_len) {
		n = snprintf(err, err_len, "byte %zu: ", offset);
		if (n >= 0 && (size_t)n < err_len) {
			va_start(ap, fmt);
			vsnprintf(err + n, err_len - (size_t)n, fmt, ap);
			va_end(ap);
		}
	}
	return -EINVAL;
}

/* Parses a decimal number of at most 9 digits from [p, end). */
static bool parse_num(const uint8_t *p, const uint8_t *end, unsigned *out, const uint8_t **next)
{
	unsigned v = 0;
	const uint8_t *s = p;

	while (p < end && *p >= '0' && *p <= '9' && p - s < 9)
		v = v * 10 + (unsigned)(*p++ - '0');
	if (p == s || (p < end && *p >= '0' && *p <= '9'))
		return false;
	*out = v;
	*next = p;
	return true;
}

static bool parse_ratio(const uint8_t *p, const uint8_t *end, unsigned *num, unsigned *den)
{
	const uint8_t *q;

	if (!parse_num(p, end, num, &q) || q >= end || *q != ':')
		return false;
	return parse_num(q + 1, end, den, &q) && q == end;
}

static bool token_is(const uint8_t *p, const uint8_t *end, const char *s)
{
	size_t n = strlen(s);

	return (size_t)(end - p) == n && !memcmp(p, s, n);
}

static int parse_chroma(const uint8_t *p, const uint8_t *end, struct cap_y4m_header *h)
{
	static const struct { const char *name; enum cap_y4m_chroma c; } tab[] = {
		{ "mono", CAP_Y4M_MONO }, { "420jpeg", CAP_Y4M_420 }, { "420mpeg2", CAP_Y4M_420 },
		{ "420paldv", CAP_Y4M_420 }, { "420", CAP_Y4M_420 }, { "422", CAP_Y4M_422 },
		{ "444", CAP_Y4M_444 }, { "444alpha", CAP_Y4M_444ALPHA },
	};
	for (size_t i = 0; i < sizeof(tab) / sizeof(tab[0]); i++) {
		if (token_is(p, end, tab[i].name)) {
			h->chroma = tab[i].c;
			return 0;
		}
	}
	return -1;
}

static void compute_sizes(struct cap_y4m_header *h)
{
	size_t w = h->width, ht = h->height, luma = w * ht;

	switch (h->chroma) {
	case CAP_Y4M_MONO:
		h->chroma_width = h->chroma_height = 0;
		h->frame_bytes = luma;
		break;
	case CAP_Y4M_420:
		h->chroma_width = (w + 1) / 2;
		h->chroma_height = (ht + 1) / 2;
		h->frame_bytes = luma + 2 * h->chroma_width * h->chroma_height;
		break;
	case CAP_Y4M_422:
		h->chroma_width = (w + 1) / 2;
		h->chroma_height = ht;
		h->frame_bytes = luma + 2 * h->chroma_width * h->chroma_height;
		break;
	case CAP_Y4M_444:
		h->chroma_width = w;
		h->chroma_height = ht;
		h->frame_bytes = 3 * luma;
		break;
	case CAP_Y4M_444ALPHA:
		h->chroma_width = w;
		h->chroma_height = ht;
		h->frame_bytes = 4 * luma;
		break;
	}
}

/* A line that starts with tag and ends in '\n' within Y4M_MAX_LINE bytes: 0 with *nl at its
 * '\n', -EAGAIN while data is a prefix of such a line, else -EINVAL with bad_tag (data starts
 * otherwise) or "<what> longer than ..." in err. */
static int find_line(const uint8_t *data, size_t len, const char *tag, const char *bad_tag,
		     const char *what, const uint8_t **nl, char *err, size_t err_len)
{
	const size_t tag_len = strlen(tag);

	if (len < tag_len) {
		if (memcmp(data, tag, len))
			return fail(err, err_len, 0, "%s", bad_tag);
		return -EAGAIN;
	}
	if (memcmp(data, tag, tag_len))
		return fail(err, err_len, 0, "%s", bad_tag);
	*nl = memchr(data, '\n', len < Y4M_MAX_LINE ? len : Y4M_MAX_LINE);
	if (!*nl) {
		if (len >= Y4M_MAX_LINE)
			return fail(err, err_len, 0, "%s longer than %d bytes", what, Y4M_MAX_LINE);
		return -EAGAIN;
	}
	return 0;
}

int cap_y4m_parse_header(const uint8_t *data, size_t len, struct cap_y4m_header *hdr, char *err,
			 size_t err_len)
{
	const size_t magic_len = strlen(Y4M_MAGIC);
	const uint8_t *nl, *p, *end;
	bool have_w = false, have_h = false;
	struct cap_y4m_header h = { .fps_num = 25, .fps_den = 1, .interlace = '?',
				    .chroma = CAP_Y4M_420 };
	int r = find_line(data, len, Y4M_MAGIC, "not a YUV4MPEG2 file (no 'YUV4MPEG2' signature)",
			  "stream header", &nl, err, err_len);

	if (r < 0)
		return r;
	p = data + magic_len;
	end = nl;
	if (p < end && *p != ' ')
		return fail(err, err_len, magic_len, "expected a space after YUV4MPEG2");
	while (p < end) {
		const uint8_t *tok, *tok_end;
		size_t off;
		unsigned v;
		const uint8_t *q;

		while (p < end && *p == ' ')
			p++;
		if (p == end)
			break;
		tok = p;
		while (p < end && *p != ' ')
			p++;
		tok_end = p;
		off = (size_t)(tok - data);
		switch (*tok) {
		case 'W':
		case 'H':
			if (!parse_num(tok + 1, tok_end, &v, &q) || q != tok_end || v == 0 ||
			    v > Y4M_MAX_DIM)
				return fail(err, err_len, off, "bad %s '%.*s' (1..%d)",
					    *tok == 'W' ? "width" : "height",
					    (int)(tok_end - tok), (const char *)tok, Y4M_MAX_DIM);
			if (*tok == 'W') {
				h.width = v;
				have_w = true;
			} else {
				h.height = v;
				have_h = true;
			}
			break;
		case 'F':
			if (!parse_ratio(tok + 1, tok_end, &h.fps_num, &h.fps_den) || !h.fps_num ||
			    !h.fps_den)
				return fail(err, err_len, off, "bad frame rate '%.*s' (expected F<num>:<den>)",
					    (int)(tok_end - tok), (const char *)tok);
			break;
		case 'A':
			if (!parse_ratio(tok + 1, tok_end, &h.aspect_num, &h.aspect_den))
				return fail(err, err_len, off, "bad aspect '%.*s' (expected A<num>:<den>)",
					    (int)(tok_end - tok), (const char *)tok);
			break;
		case 'I':
			if (tok_end - tok != 2 || !strchr("ptbm?", tok[1]))
				return fail(err, err_len, off, "bad interlacing '%.*s' (Ip, It, Ib, Im, I?)",
					    (int)(tok_end - tok), (const char *)tok);
			h.interlace = (char)tok[1];
			break;
		case 'C':
			if (parse_chroma(tok + 1, tok_end, &h) < 0)
				return fail(err, err_len, off,
					    "unsupported colour space '%.*s' (mono, 420*, 422, 444, 444alpha)",
					    (int)(tok_end - tok > 40 ? 40 : tok_end - tok), (const char *)tok);
			break;
		case 'X':
			break; /* extensions (XYSCSS=, XCOLORRANGE=) carry nothing we need */
		default:
			return fail(err, err_len, off, "unknown header token '%c'", *tok >= ' ' && *tok < 127 ? *tok : '?');
		}
	}
	if (!have_w || !have_h)
		return fail(err, err_len, (size_t)(nl - data), "header has no %s", have_w ? "height (H)" : "width (W)");
	h.header_bytes = (size_t)(nl - data) + 1;
	compute_sizes(&h);
	*hdr = h;
	return 0;
}

int cap_y4m_parse_frame_line(const uint8_t *data, size_t len, size_t *line_bytes, int64_t *ts_ns,
			     bool *has_ts, char *err, size_t err_len)
{
	const uint8_t *nl, *p, *end;
	int r;

	*has_ts = false;
	r = find_line(data, len, "FRAME", "expected 'FRAME'", "FRAME line", &nl, err, err_len);
	if (r < 0)
		return r;
	p = data + 5;
	end = nl;
	if (p < end && *p != ' ')
		return fail(err, err_len, 5, "expected a space or newline after FRAME");
	while (p < end) {
		const uint8_t *tok;

		while (p < end && *p == ' ')
			p++;
		tok = p;
		while (p < end && *p != ' ')
			p++;
		if (p - tok > 4 && !memcmp(tok, "Xts=", 4)) {
			const uint8_t *q = tok + 4;
			bool neg = q < p && *q == '-';
			uint64_t v = 0;

			if (neg)
				q++;
			if (q == p)
				return fail(err, err_len, (size_t)(tok - data), "bad timestamp (Xts=<ns>)");
			for (; q < p; q++) {
				if (*q < '0' || *q > '9' || v > (uint64_t)INT64_MAX / 10)
					return fail(err, err_len, (size_t)(tok - data),
						    "bad timestamp (Xts=<ns>)");
				v = v * 10 + (uint64_t)(*q - '0');
			}
			if (v > (uint64_t)INT64_MAX)
				return fail(err, err_len, (size_t)(tok - data), "bad timestamp (Xts=<ns>)");
			*ts_ns = neg ? -(int64_t)v : (int64_t)v;
			*has_ts = true;
		}
		/* Other frame parameters (I, A, X...) do not change the luma we read. */
	}
	*line_bytes = (size_t)(nl - data) + 1;
	return 0;
}

long cap_y4m_scan(const uint8_t *data, size_t len, cap_y4m_frame_fn *fn, void *ctx, char *err,
		  size_t err_len)
{
	struct cap_y4m_header h;
	size_t off;
	long n = 0;
	int rc = cap_y4m_parse_header(data, len, &h, err, err_len);

	if (rc == -EAGAIN)
		return fail(err, err_len, len, "file ends inside the stream header");
	if (rc < 0)
		return rc;
	off = h.header_bytes;
	if (err && err_len)
		err[0] = '\0';
	while (off < len) {
		size_t line;
		int64_t ts = 0;
		bool has_ts;
		char sub[160];

		rc = cap_y4m_parse_frame_line(data + off, len - off, &line, &ts, &has_ts, sub, sizeof(sub));
		if (rc == -EAGAIN) {
			snprintf(err, err_len, "frame %ld: truncated FRAME line at byte %zu, ignored", n, off);
			break;
		}
		if (rc < 0)
			return fail(err, err_len, off, "frame %ld: %s", n, strchr(sub, ':') ? strchr(sub, ':') + 2 : sub);
		if (len - off - line < h.frame_bytes) {
			snprintf(err, err_len, "frame %ld: truncated (%zu of %zu bytes), ignored", n,
				 len - off - line, h.frame_bytes);
			break;
		}
		if (fn && fn(ctx, &h, data + off + line, ts, has_ts) < 0)
			return n;
		off += line + h.frame_bytes;
		n++;
	}
	return n;
}

/* ---- writer ---------------------------------------------------------------------------- */

struct cap_y4m_writer {
	struct atomic_file af;
	struct cap_y4m_writer_config cfg;
	uint8_t *neutral;  /* 128-filled chroma plane for frames without chroma */
	uint64_t frames;
	int64_t last_ts;
};

int cap_y4m_writer_open(const char *path, const struct cap_y4m_writer_config *cfg,
			struct cap_y4m_writer **out)
{
	struct cap_y4m_writer *w;
	unsigned num = cfg->fps_num, den = cfg->fps_den;
	int err;

	*out = NULL;
	if (!cfg->width || !cfg->height || cfg->width > Y4M_MAX_DIM || cfg->height > Y4M_MAX_DIM) {
		log_error("%s: bad frame size %ux%u", path, cfg->width, cfg->height);
		return -EINVAL;
	}
	if (!num || !den) {
		num = 30;
		den = 1;
	}
	w = xcalloc(1, sizeof(*w));
	w->cfg = *cfg;
	err = atomic_file_open(&w->af, path);
	if (err < 0) {
		free(w);
		return err;
	}
	if (cfg->color) {
		size_t cw = (cfg->width + 1) / 2, ch = (cfg->height + 1) / 2;
		w->neutral = xmalloc(cw * ch);
		memset(w->neutral, 128, cw * ch);
	}
	/* Cmono is full-range luma as the camera sent it; 420 frames say nothing about range. */
	fprintf(w->af.fp, "YUV4MPEG2 W%u H%u F%u:%u Ip A1:1 %s\n", cfg->width, cfg->height, num, den,
		cfg->color ? "C420jpeg XYSCSS=420JPEG" : "Cmono XCOLORRANGE=FULL");
	if (fflush(w->af.fp) != 0) {
		err = -errno;
		log_error("%s: %s", path, strerror(errno));
		cap_y4m_writer_abort(w);
		return err;
	}
	*out = w;
	return 0;
}

static bool write_plane(FILE *fp, const uint8_t *p, size_t stride, size_t w, size_t h)
{
	if (stride == w)
		return fwrite(p, 1, w * h, fp) == w * h;
	for (size_t y = 0; y < h; y++)
		if (fwrite(p + y * stride, 1, w, fp) != w)
			return false;
	return true;
}

int cap_y4m_writer_write(struct cap_y4m_writer *w, const struct frame *f)
{
	FILE *fp = w->af.fp;
	bool ok;

	if (f->width != w->cfg.width || f->height != w->cfg.height) {
		log_error("%s: frame %" PRIu64 " is %ux%u, the recording %ux%u", w->af.path, w->frames,
			  f->width, f->height, w->cfg.width, w->cfg.height);
		return -EINVAL;
	}
	if (w->cfg.timestamps)
		ok = fprintf(fp, "FRAME Xts=%" PRId64 "\n", f->timestamp_ns) > 0;
	else
		ok = fputs("FRAME\n", fp) >= 0;
	ok = ok && write_plane(fp, f->luma, f->stride, f->width, f->height);
	if (ok && w->cfg.color) {
		size_t cw = (f->width + 1) / 2, ch = (f->height + 1) / 2;
		bool have = f->cb && f->cr && f->chroma_stride >= cw;

		ok = write_plane(fp, have ? f->cb : w->neutral, have ? f->chroma_stride : cw, cw, ch) &&
		     write_plane(fp, have ? f->cr : w->neutral, have ? f->chroma_stride : cw, cw, ch);
	}
	/* Flushed per frame: after a crash the file holds every frame written before it. */
	if (!ok || fflush(fp) != 0) {
		int err = errno ? -errno : -EIO;
		log_error("%s: writing frame %" PRIu64 ": %s", w->af.path, w->frames, strerror(-err));
		return err;
	}
	w->frames++;
	return 0;
}

int cap_y4m_writer_close(struct cap_y4m_writer *w)
{
	int err;

	if (!w)
		return 0;
	err = atomic_file_commit(&w->af);
	free(w->neutral);
	free(w);
	return err;
}

void cap_y4m_writer_abort(struct cap_y4m_writer *w)
{
	if (!w)
		return;
	atomic_file_abort(&w->af);
	free(w->neutral);
	free(w);
}

uint64_t cap_y4m_writer_frames(const struct cap_y4m_writer *w)
{
	return w->frames;
}
