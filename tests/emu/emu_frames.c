/* SPDX-License-Identifier: MIT */
/* emu_frames: the emulated camera's picture: a Y4M clip rendered in the V4L2 pixel formats. */
#include "tests/emu/emu.h"

#include <linux/videodev2.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <turbojpeg.h>

int emu_clip_load(struct emu_clip *clip, const char *path, unsigned max_frames)
{
	FILE *fp = fopen(path, "rb");
	char line[1024];
	unsigned w = 0, h = 0, cw, ch;
	int chroma = 420; /* 0 mono, 420, 422, 444 */
	size_t luma, src_chroma;
	uint8_t *buf;

	memset(clip, 0, sizeof(*clip));
	if (!fp || !fgets(line, sizeof(line), fp) || strncmp(line, "YUV4MPEG2 ", 10)) {
		fprintf(stderr, "v4l2emu: %s: cannot read a YUV4MPEG2 header\n", path);
		if (fp)
			fclose(fp);
		return -1;
	}
	for (char *t = strtok(line + 10, " \n"); t; t = strtok(NULL, " \n")) {
		if (t[0] == 'W')
			w = (unsigned)atoi(t + 1);
		else if (t[0] == 'H')
			h = (unsigned)atoi(t + 1);
		else if (t[0] == 'C')
			chroma = !strncmp(t + 1, "mono", 4) ? 0 : atoi(t + 1);
	}
	if (!w || !h || w > 8192 || h > 8192) {
		fprintf(stderr, "v4l2emu: %s: bad size\n", path);
		fclose(fp);
		return -1;
	}
	cw = (w + 1) / 2;
	ch = (h + 1) / 2;
	luma = (size_t)w * h;
	src_chroma = chroma == 0 ? 0 : chroma == 420 ? (size_t)cw * ch : chroma == 422 ? (size_t)cw * h : luma;
	buf = malloc(2 * src_chroma + 1);
	clip->width = w;
	clip->height = h;
	clip->y = calloc(max_frames, sizeof(uint8_t *));
	clip->u = calloc(max_frames, sizeof(uint8_t *));
	clip->v = calloc(max_frames, sizeof(uint8_t *));
	while (clip->n_frames < max_frames && fgets(line, sizeof(line), fp) && !strncmp(line, "FRAME", 5)) {
		unsigned i = clip->n_frames;
		uint8_t *y = malloc(luma), *u = malloc((size_t)cw * ch), *v = malloc((size_t)cw * ch);

		if (fread(y, 1, luma, fp) != luma || fread(buf, 1, 2 * src_chroma, fp) != 2 * src_chroma) {
			free(y);
			free(u);
			free(v);
			break;
		}
		for (unsigned r = 0; r < ch; r++) {
			for (unsigned c = 0; c < cw; c++) {
				size_t o = (size_t)r * cw + c, si;
				if (chroma == 0) {
					u[o] = v[o] = 128;
					continue;
				}
				si = chroma == 420 ? o : chroma == 422 ? (size_t)(2 * r) * cw + c
						       : (size_t)(2 * r) * w + 2 * c;
				u[o] = buf[si];
				v[o] = buf[src_chroma + si];
			}
		}
		clip->y[i] = y;
		clip->u[i] = u;
		clip->v[i] = v;
		clip->n_frames++;
	}
	free(buf);
	fclose(fp);
	if (!clip->n_frames) {
		fprintf(stderr, "v4l2emu: %s: no frames\n", path);
		return -1;
	}
	return 0;
}

static void strip_dht(uint8_t *j, size_t *len)
{
	size_t off = 2;

	while (off + 4 <= *len && j[off] == 0xff && j[off + 1] != 0xda) {
		size_t seg = 2 + (((size_t)j[off + 2] << 8) | j[off + 3]);
		if (j[off + 1] == 0xc4) {
			memmove(j + off, j + off + seg, *len - off - seg);
			*len -= seg;
			continue;
		}
		off += seg;
	}
}

static size_t find_sos_data(const uint8_t *j, size_t len)
{
	size_t off = 2;

	while (off + 4 <= len && j[off] == 0xff) {
		size_t seg = 2 + (((size_t)j[off + 2] << 8) | j[off + 3]);
		if (j[off + 1] == 0xda)
			return off + seg;
		off += seg;
	}
	return 0;
}

static size_t emu_render_planar(const struct emu_clip *clip, unsigned index, unsigned w, unsigned h,
				uint8_t *dst, size_t cap);

static size_t render_mjpeg(const struct emu_clip *clip, unsigned index, unsigned w, unsigned h,
			   uint8_t *dst, size_t cap, bool no_dht, enum emu_fault fault)
{
	unsigned cw = (w + 1) / 2, chh = (h + 1) / 2;
	size_t plane_bytes = (size_t)w * h + 2 * (size_t)cw * chh;
	uint8_t *yuv = malloc(plane_bytes);
	const unsigned char *cplanes[3] = { yuv, yuv + (size_t)w * h, yuv + (size_t)w * h + (size_t)cw * chh };
	int strides[3] = { (int)w, (int)cw, (int)cw };
	unsigned char *jpeg = NULL;
	unsigned long jlen = 0;
	size_t len;
	tjhandle tj = tjInitCompress();

	emu_render_planar(clip, index, w, h, yuv, plane_bytes);
	/* Standard Huffman tables (no TJFLAG_OPTIMIZE), like a UVC camera's encoder. */
	if (tjCompressFromYUVPlanes(tj, cplanes, (int)w, strides, (int)h, TJSAMP_420, &jpeg, &jlen, 90, 0) < 0) {
		fprintf(stderr, "v4l2emu: tjCompressFromYUVPlanes: %s\n", tjGetErrorStr2(tj));
		jlen = 0;
	}
	free(yuv);
	len = jlen;
	if (len && no_dht)
		strip_dht(jpeg, &len);
	if (len && fault == EMU_CORRUPT) {
		/* An RST marker in a scan with no restart interval: libjpeg reports corrupt data. */
		size_t data = find_sos_data(jpeg, len);
		size_t mid = data + (len - data) / 3;
		jpeg[mid] = 0xff;
		jpeg[mid + 1] = 0xd5;
	}
	if (len && fault == EMU_TRUNCATE)
		len = len * 3 / 5;
	if (len > cap)
		len = 0;
	if (len)
		memcpy(dst, jpeg, len);
	tjFree(jpeg);
	tjDestroy(tj);
	return len;
}

size_t emu_render(const struct emu_clip *clip, unsigned index, uint32_t fourcc, unsigned w,
		  unsigned h, size_t bpl, uint8_t *dst, size_t cap, bool no_dht, enum emu_fault fault)
{
	const uint8_t *Y = clip->y[index], *U = clip->u[index], *V = clip->v[index];
	unsigned sw = clip->width, sh = clip->height, scw = (sw + 1) / 2, sch = (sh + 1) / 2;
	unsigned cw = (w + 1) / 2, chh = (h + 1) / 2;
	bool packed = fourcc == V4L2_PIX_FMT_YUYV || fourcc == V4L2_PIX_FMT_UYVY;
	size_t need;
	unsigned *lx, *cx;

	if (fourcc == V4L2_PIX_FMT_MJPEG)
		return render_mjpeg(clip, index, w, h, dst, cap, no_dht, fault);
	need = fourcc == V4L2_PIX_FMT_GREY || packed ? bpl * h : bpl * h + 2 * (bpl / 2) * chh;
	if (need > cap)
		return 0;
	/* Nearest-neighbour column maps, once per frame: the emulator must be cheap enough not
	 * to dominate the latency it is used to measure. */
	lx = malloc(w * sizeof(*lx));
	cx = malloc(cw * sizeof(*cx));
	for (unsigned x = 0; x < w; x++)
		lx[x] = (unsigned)((uint64_t)x * sw / w);
	for (unsigned x = 0; x < cw; x++)
		cx[x] = (unsigned)((uint64_t)x * scw / cw);
	for (unsigned y = 0; y < h; y++) {
		uint8_t *row = dst + (size_t)y * bpl;
		const uint8_t *ys = Y + (size_t)((uint64_t)y * sh / h) * sw;
		size_t crow = (size_t)((uint64_t)(y / 2) * sch / chh) * scw;

		if (!packed) {
			for (unsigned x = 0; x < w; x++)
				row[x] = ys[lx[x]];
			continue;
		}
		for (unsigned x = 0; x < w; x++) {
			uint8_t c = (x & 1) ? V[crow + cx[x / 2]] : U[crow + cx[x / 2]];
			if (fourcc == V4L2_PIX_FMT_YUYV) {
				row[2 * x] = ys[lx[x]];
				row[2 * x + 1] = c;
			} else {
				row[2 * x + 1] = ys[lx[x]];
				row[2 * x] = c;
			}
		}
	}
	if (fourcc == V4L2_PIX_FMT_NV12) {
		uint8_t *uv = dst + bpl * h;
		for (unsigned y = 0; y < chh; y++) {
			size_t crow = (size_t)((uint64_t)y * sch / chh) * scw;
			for (unsigned x = 0; x < cw; x++) {
				uv[(size_t)y * bpl + 2 * x] = U[crow + cx[x]];
				uv[(size_t)y * bpl + 2 * x + 1] = V[crow + cx[x]];
			}
		}
	} else if (fourcc == V4L2_PIX_FMT_YUV420) {
		uint8_t *u = dst + bpl * h, *v = u + (bpl / 2) * chh;
		for (unsigned y = 0; y < chh; y++) {
			size_t crow = (size_t)((uint64_t)y * sch / chh) * scw;
			for (unsigned x = 0; x < cw; x++) {
				u[(size_t)y * (bpl / 2) + x] = U[crow + cx[x]];
				v[(size_t)y * (bpl / 2) + x] = V[crow + cx[x]];
			}
		}
	}
	free(lx);
	free(cx);
	return need;
}

/* YU12 with tight planes (chroma at half width): what the JPEG encoder takes. */
static size_t emu_render_planar(const struct emu_clip *clip, unsigned index, unsigned w, unsigned h,
				uint8_t *dst, size_t cap)
{
	return emu_render(clip, index, V4L2_PIX_FMT_YUV420, w, h, w, dst, cap, false, EMU_OK);
}
