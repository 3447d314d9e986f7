/* SPDX-License-Identifier: MIT */
/* disp_2d: a batch of 2D triangles in pixel coordinates for the overlay, the timeline and
 * text. Text comes from FreeType glyph atlases rendered at the exact pixel size asked for
 * (one atlas per size, made on first use), so it stays sharp at kiosk sizes; every atlas
 * has a white block so solid shapes share its texture and one draw call. */
#include "display/disp_private.h"

#include <ft2build.h>
#include FT_FREETYPE_H
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "display"
#include "common/log.h"
#include "common/xalloc.h"

#define FIRST_CHAR 32
#define N_CHARS 95
#define MAX_ATLASES 6
#define ATLAS_W 1024

struct glyph {
	float u0, v0, u1, v1;     /* in the atlas, 0..1 */
	int w, h, left, top;      /* bitmap size and bearing, pixels */
	float advance;
};

struct atlas {
	int size_px;
	GLuint tex;
	int tex_h;
	struct glyph g[N_CHARS];
	float white_u, white_v;
};

struct vertex {
	float x, y, u, v;
	float rgba[4];
};

struct batch2d {
	GLuint prog, vao, vbo;
	GLint u_size;
	FT_Library ft;
	FT_Face face;
	struct atlas atlases[MAX_ATLASES];
	int n_atlases;
	struct atlas *cur;        /* texture of the queued triangles */
	GLuint white_tex;         /* solid shapes without any font */
	struct vertex *v;
	size_t n, cap;
	unsigned w, h;
};

static const char vs[] =
	"layout(location=0) in vec2 a_pos;\n"
	"layout(location=1) in vec2 a_uv;\n"
	"layout(location=2) in vec4 a_rgba;\n"
	"uniform vec2 u_size;\n"
	"out vec2 v_uv; out vec4 v_rgba;\n"
	"void main() {\n"
	"  v_uv = a_uv; v_rgba = a_rgba;\n"
	"  gl_Position = vec4(a_pos.x / u_size.x * 2.0 - 1.0, 1.0 - a_pos.y / u_size.y * 2.0, 0.0, 1.0);\n"
	"}\n";

static const char fs[] =
	"in vec2 v_uv; in vec4 v_rgba;\n"
	"uniform sampler2D u_tex;\n"
	"out vec4 o_color;\n"
	"void main() { o_color = vec4(v_rgba.rgb, v_rgba.a * texture(u_tex, v_uv).r); }\n";

/* Fonts tried in order; MOCAP_FONT overrides. DejaVu comes with Debian's fonts-dejavu-core. */
static const char *const font_paths[] = {
	"/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
	"/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
	"/usr/share/fonts/truetype/liberation/LiberationSans-Bold.ttf",
	"/usr/share/fonts/truetype/freefont/FreeSansBold.ttf",
};

static void load_font(struct batch2d *b)
{
	const char *env = getenv("MOCAP_FONT");

	if (FT_Init_FreeType(&b->ft)) {
		b->ft = NULL;
		log_warn("FreeType did not start: no text in the view");
		return;
	}
	if (env && !FT_New_Face(b->ft, env, 0, &b->face))
		return;
	for (size_t i = 0; i < sizeof(font_paths) / sizeof(font_paths[0]); i++)
		if (!FT_New_Face(b->ft, font_paths[i], 0, &b->face))
			return;
	b->face = NULL;
	log_warn("no font found (install fonts-dejavu-core or set MOCAP_FONT): no text in the view");
}

static GLuint make_texture(int w, int h, const uint8_t *pixels)
{
	GLuint t;

	glGenTextures(1, &t);
	glBindTexture(GL_TEXTURE_2D, t);
	glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
	glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, w, h, 0, GL_RED, GL_UNSIGNED_BYTE, pixels);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
	glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
	return t;
}

/* Renders the printable ASCII glyphs at size_px into one texture, shelf-packed. */
static void build_atlas(struct batch2d *b, struct atlas *a, int size_px)
{
	int pad = 2, x = 8, y = 0, row_h = 8;
	int tex_h = 64;
	uint8_t *pix;

	a->size_px = size_px;
	FT_Set_Pixel_Sizes(b->face, 0, (FT_UInt)size_px);
	/* First pass for the height, second to draw. */
	for (int pass = 0; pass < 2; pass++) {
		x = 8, y = 0, row_h = 8;
		pix = pass ? xcalloc((size_t)ATLAS_W * (size_t)tex_h, 1) : NULL;
		if (pix)
			for (int yy = 1; yy < 5; yy++)
				memset(pix + yy * ATLAS_W + 1, 255, 4);
		for (int c = 0; c < N_CHARS; c++) {
			if (FT_Load_Char(b->face, (FT_ULong)(FIRST_CHAR + c), FT_LOAD_RENDER))
				continue;
			FT_GlyphSlot g = b->face->glyph;
			int gw = (int)g->bitmap.width, gh = (int)g->bitmap.rows;
			if (x + gw + pad > ATLAS_W) {
				x = 0;
				y += row_h + pad;
				row_h = 0;
			}
			if (pix) {
				for (int r = 0; r < gh; r++)
					memcpy(pix + (size_t)(y + r) * ATLAS_W + x,
					       g->bitmap.buffer + r * g->bitmap.pitch, (size_t)gw);
				struct glyph *gl = &a->g[c];
				gl->u0 = (float)x / ATLAS_W;
				gl->v0 = (float)y / (float)tex_h;
				gl->u1 = (float)(x + gw) / ATLAS_W;
				gl->v1 = (float)(y + gh) / (float)tex_h;
				gl->w = gw, gl->h = gh;
				gl->left = g->bitmap_left, gl->top = g->bitmap_top;
				gl->advance = (float)g->advance.x / 64.0f;
			}
			x += gw + pad;
			if (gh > row_h)
				row_h = gh;
		}
		if (!pass)
			tex_h = y + row_h + pad;
	}
	a->tex = make_texture(ATLAS_W, tex_h, pix);
	a->tex_h = tex_h;
	a->white_u = 3.0f / ATLAS_W;
	a->white_v = 3.0f / (float)tex_h;
	free(pix);
}

struct batch2d *batch_create(void)
{
	struct batch2d *b = xcalloc(1, sizeof(*b));
	static const uint8_t white = 255;

	b->prog = shader_program("2d", vs, fs);
	if (!b->prog) {
		free(b);
		return NULL;
	}
	b->u_size = glGetUniformLocation(b->prog, "u_size");
	glGenVertexArrays(1, &b->vao);
	glBindVertexArray(b->vao);
	glGenBuffers(1, &b->vbo);
	glBindBuffer(GL_ARRAY_BUFFER, b->vbo);
	glEnableVertexAttribArray(0);
	glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(struct vertex), (void *)0);
	glEnableVertexAttribArray(1);
	glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, sizeof(struct vertex),
			      (void *)(2 * sizeof(float)));
	glEnableVertexAttribArray(2);
	glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, sizeof(struct vertex),
			      (void *)(4 * sizeof(float)));
	glBindVertexArray(0);
	b->white_tex = make_texture(1, 1, &white);
	b->cap = 4096;
	b->v = xreallocarray(NULL, b->cap, sizeof(*b->v));
	load_font(b);
	return b;
}

void batch_destroy(struct batch2d *b)
{
	if (!b)
		return;
	for (int i = 0; i < b->n_atlases; i++)
		glDeleteTextures(1, &b->atlases[i].tex);
	glDeleteTextures(1, &b->white_tex);
	glDeleteBuffers(1, &b->vbo);
	glDeleteVertexArrays(1, &b->vao);
	glDeleteProgram(b->prog);
	if (b->face)
		FT_Done_Face(b->face);
	if (b->ft)
		FT_Done_FreeType(b->ft);
	free(b->v);
	free(b);
}

bool batch_has_font(const struct batch2d *b)
{
	return b->face != NULL;
}

void batch_begin(struct batch2d *b, unsigned w, unsigned h)
{
	b->w = w, b->h = h;
	b->n = 0;
}

void batch_flush(struct batch2d *b)
{
	if (!b->n)
		return;
	glViewport(0, 0, (GLsizei)b->w, (GLsizei)b->h);
	glDisable(GL_DEPTH_TEST);
	glEnable(GL_BLEND);
	glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
	glUseProgram(b->prog);
	glUniform2f(b->u_size, (float)b->w, (float)b->h);
	glActiveTexture(GL_TEXTURE0);
	glBindTexture(GL_TEXTURE_2D, b->cur ? b->cur->tex : b->white_tex);
	glBindVertexArray(b->vao);
	glBindBuffer(GL_ARRAY_BUFFER, b->vbo);
	glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(b->n * sizeof(*b->v)), b->v, GL_STREAM_DRAW);
	glDrawArrays(GL_TRIANGLES, 0, (GLsizei)b->n);
	glBindVertexArray(0);
	glDisable(GL_BLEND);
	b->n = 0;
}

static struct vertex *reserve(struct batch2d *b, size_t n)
{
	if (b->n + n > b->cap) {
		/* Grows during the first frames only; later frames reuse the space. */
		while (b->n + n > b->cap)
			b->cap *= 2;
		b->v = xreallocarray(b->v, b->cap, sizeof(*b->v));
	}
	struct vertex *v = b->v + b->n;
	b->n += n;
	return v;
}

static void white_uv(const struct batch2d *b, float *u, float *v)
{
	*u = b->cur ? b->cur->white_u : 0.5f;
	*v = b->cur ? b->cur->white_v : 0.5f;
}

static void put(struct vertex *v, float x, float y, float u, float t, const float rgba[4])
{
	v->x = x, v->y = y, v->u = u, v->v = t;
	memcpy(v->rgba, rgba, sizeof(v->rgba));
}

/* A solid triangle. */
static void tri(struct batch2d *b, float x0, float y0, float x1, float y1, float x2, float y2,
		const float rgba[4])
{
	float u, t;
	struct vertex *v = reserve(b, 3);

	white_uv(b, &u, &t);
	put(v, x0, y0, u, t, rgba);
	put(v + 1, x1, y1, u, t, rgba);
	put(v + 2, x2, y2, u, t, rgba);
}

void batch_rect(struct batch2d *b, float x, float y, float w, float h, const float rgba[4])
{
	tri(b, x, y, x + w, y, x, y + h, rgba);
	tri(b, x + w, y, x + w, y + h, x, y + h, rgba);
}

void batch_line(struct batch2d *b, float x0, float y0, float x1, float y1, float width,
		const float rgba[4])
{
	float dx = x1 - x0, dy = y1 - y0, l = sqrtf(dx * dx + dy * dy);

	if (l < 1e-6f)
		return;
	float nx = -dy / l * width / 2, ny = dx / l * width / 2;
	tri(b, x0 + nx, y0 + ny, x1 + nx, y1 + ny, x0 - nx, y0 - ny, rgba);
	tri(b, x1 + nx, y1 + ny, x1 - nx, y1 - ny, x0 - nx, y0 - ny, rgba);
}

void batch_disc(struct batch2d *b, float x, float y, float r, const float rgba[4])
{
	int n = r > 12 ? 32 : 16;

	for (int i = 0; i < n; i++) {
		float a0 = 2 * (float)M_PI * (float)i / (float)n;
		float a1 = 2 * (float)M_PI * (float)(i + 1) / (float)n;
		tri(b, x, y, x + r * cosf(a0), y + r * sinf(a0), x + r * cosf(a1), y + r * sinf(a1),
		    rgba);
	}
}

void batch_ring(struct batch2d *b, float x, float y, float r, float width, const float rgba[4])
{
	int n = r > 12 ? 32 : 16;
	float ri = r - width;

	for (int i = 0; i < n; i++) {
		float a0 = 2 * (float)M_PI * (float)i / (float)n;
		float a1 = 2 * (float)M_PI * (float)(i + 1) / (float)n;
		float c0 = cosf(a0), s0 = sinf(a0), c1 = cosf(a1), s1 = sinf(a1);
		tri(b, x + r * c0, y + r * s0, x + r * c1, y + r * s1, x + ri * c0, y + ri * s0, rgba);
		tri(b, x + r * c1, y + r * s1, x + ri * c1, y + ri * s1, x + ri * c0, y + ri * s0,
		    rgba);
	}
}

static struct atlas *atlas_for(struct batch2d *b, float size_px)
{
	int px = (int)lroundf(size_px);

	if (!b->face)
		return NULL;
	if (px < 6)
		px = 6;
	for (int i = 0; i < b->n_atlases; i++)
		if (b->atlases[i].size_px == px)
			return &b->atlases[i];
	if (b->n_atlases == MAX_ATLASES) {
		/* A window resized many times: drop the oldest (after drawing what uses it). */
		batch_flush(b);
		glDeleteTextures(1, &b->atlases[0].tex);
		memmove(b->atlases, b->atlases + 1, sizeof(b->atlases[0]) * (MAX_ATLASES - 1));
		b->n_atlases--;
		b->cur = NULL;
	}
	struct atlas *a = &b->atlases[b->n_atlases++];
	build_atlas(b, a, px);
	return a;
}

/* Switches the batch to atlas a: what is queued with the other texture is drawn first, so
 * the drawing order stays the order of the calls. */
static void use_atlas(struct batch2d *b, struct atlas *a)
{
	if (b->cur == a)
		return;
	batch_flush(b);
	b->cur = a;
}

float batch_text_width(struct batch2d *b, float size_px, const char *text)
{
	struct atlas *a = atlas_for(b, size_px);
	float w = 0;

	if (!a)
		return 0;
	for (const char *p = text; *p; p++) {
		int c = (unsigned char)*p - FIRST_CHAR;
		if (c >= 0 && c < N_CHARS)
			w += a->g[c].advance;
	}
	return w;
}

float batch_text(struct batch2d *b, float x, float y, float size_px, const float rgba[4],
		 const char *text)
{
	struct atlas *a = atlas_for(b, size_px);
	float x0 = x;

	if (!a)
		return 0;
	use_atlas(b, a);
	x = roundf(x), y = roundf(y);
	for (const char *p = text; *p; p++) {
		int c = (unsigned char)*p - FIRST_CHAR;
		if (c < 0 || c >= N_CHARS)
			continue;
		const struct glyph *g = &a->g[c];
		if (g->w && g->h) {
			float gx = x + (float)g->left, gy = y - (float)g->top;
			float gw = (float)g->w, gh = (float)g->h;
			struct vertex *v = reserve(b, 6);
			put(v, gx, gy, g->u0, g->v0, rgba);
			put(v + 1, gx + gw, gy, g->u1, g->v0, rgba);
			put(v + 2, gx, gy + gh, g->u0, g->v1, rgba);
			put(v + 3, gx + gw, gy, g->u1, g->v0, rgba);
			put(v + 4, gx + gw, gy + gh, g->u1, g->v1, rgba);
			put(v + 5, gx, gy + gh, g->u0, g->v1, rgba);
		}
		x += g->advance;
	}
	return x - x0;
}
