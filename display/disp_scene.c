/* SPDX-License-Identifier: MIT */
/* disp_scene: draws the 3D scene: a gradient sky, a floor with an anti-aliased grid that
 * fades into the distance, planar shadows of the figures (stencilled so overlapping limbs
 * darken the floor once), then the figures as lit instanced spheres and cylinders. Also
 * the camera-image quad of the live view (YCbCr converted in the shader). */
#include "display/disp_private.h"

#include <stdlib.h>
#include <string.h>

#include "common/xalloc.h"

#define SPHERE_RINGS 14
#define SPHERE_SEGS 24
#define CYL_SEGS 24

struct mesh {
	GLuint vao, vbo, ibo;
	GLsizei n_index;
};

struct scene_renderer {
	GLuint prog_mesh, prog_floor, prog_sky;
	GLint u_mesh_vp, u_mesh_eye, u_mesh_light, u_mesh_shadow, u_mesh_floor;
	GLint u_floor_vp, u_floor_target, u_floor_fade, u_floor_y, u_floor_blobs, u_floor_nblobs;
	struct mesh sphere, cylinder;
	GLuint inst_vbo;            /* per-instance data, refilled every frame */
	GLuint floor_vao, floor_vbo, sky_vao;
};

static const char mesh_vs[] =
	"layout(location=0) in vec3 a_pos;\n"
	"layout(location=1) in vec3 a_nrm;\n"
	"layout(location=2) in vec4 i_r0;\n"
	"layout(location=3) in vec4 i_r1;\n"
	"layout(location=4) in vec4 i_r2;\n"
	"layout(location=5) in vec4 i_rgba;\n"
	"uniform mat4 u_vp;\n"
	"uniform vec3 u_light;\n"
	"uniform int u_shadow;\n"
	"uniform float u_floor;\n"
	"out vec3 v_nrm; out vec3 v_world; out vec4 v_rgba;\n"
	"void main() {\n"
	"  vec4 p = vec4(a_pos, 1.0);\n"
	"  vec3 w = vec3(dot(i_r0, p), dot(i_r1, p), dot(i_r2, p));\n"
	"  v_nrm = vec3(dot(i_r0.xyz, a_nrm), dot(i_r1.xyz, a_nrm), dot(i_r2.xyz, a_nrm));\n"
	"  if (u_shadow != 0) {\n"
	"    float h = max(w.y - u_floor, 0.0);\n"
	"    w.xz -= u_light.xz * h / u_light.y;\n"
	"    w.y = u_floor + 0.002;\n"
	"  }\n"
	"  v_world = w; v_rgba = i_rgba;\n"
	"  gl_Position = u_vp * vec4(w, 1.0);\n"
	"}\n";

static const char mesh_fs[] =
	"in vec3 v_nrm; in vec3 v_world; in vec4 v_rgba;\n"
	"uniform vec3 u_eye; uniform vec3 u_light; uniform int u_shadow;\n"
	"out vec4 o_color;\n"
	"void main() {\n"
	"  if (u_shadow != 0) { o_color = vec4(0.0, 0.0, 0.02, 0.42); return; }\n"
	"  vec3 n = normalize(v_nrm);\n"
	"  vec3 v = normalize(u_eye - v_world);\n"
	"  vec3 l = normalize(u_light);\n"
	"  vec3 base = pow(v_rgba.rgb, vec3(2.2));\n"
	"  float diff = max(dot(n, l), 0.0);\n"
	"  float fill = max(dot(n, normalize(vec3(-l.x, 0.3, -l.z))), 0.0) * 0.25;\n"
	"  float hemi = 0.5 + 0.5 * n.y;\n"
	"  vec3 amb = mix(vec3(0.10, 0.09, 0.11), vec3(0.30, 0.32, 0.38), hemi);\n"
	"  vec3 h = normalize(l + v);\n"
	"  float spec = pow(max(dot(n, h), 0.0), 48.0) * 0.45;\n"
	"  float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.35;\n"
	"  vec3 c = base * (amb + vec3(1.0, 0.97, 0.92) * diff * 0.95 + fill) + spec + rim * base;\n"
	"  o_color = vec4(pow(c, vec3(1.0 / 2.2)), v_rgba.a);\n"
	"}\n";

static const char floor_vs[] =
	"layout(location=0) in vec2 a_xz;\n"
	"uniform mat4 u_vp; uniform vec3 u_target; uniform float u_fade; uniform float u_y;\n"
	"out vec3 v_world;\n"
	"void main() {\n"
	"  v_world = vec3(u_target.x + a_xz.x * u_fade, u_y, u_target.z + a_xz.y * u_fade);\n"
	"  gl_Position = u_vp * vec4(v_world, 1.0);\n"
	"}\n";

/* Grid lines one pixel wide at any distance (fwidth), a metre grid over a quarter-metre
 * one, soft dark blobs under each figure (contact shadows), fading into the sky colour. */
static const char floor_fs[] =
	"in vec3 v_world;\n"
	"uniform vec3 u_target; uniform float u_fade;\n"
	"uniform vec3 u_blobs[8]; uniform int u_nblobs;\n"
	"out vec4 o_color;\n"
	"float grid(vec2 c, float w) {\n"
	"  vec2 g = abs(fract(c - 0.5) - 0.5) / (fwidth(c) * w);\n"
	"  return 1.0 - min(min(g.x, g.y), 1.0);\n"
	"}\n"
	"void main() {\n"
	"  vec2 xz = v_world.xz;\n"
	"  vec3 c = vec3(0.205, 0.215, 0.25);\n"
	"  c = mix(c, vec3(0.27, 0.285, 0.33), grid(xz * 4.0, 1.0) * 0.7);\n"
	"  c = mix(c, vec3(0.40, 0.42, 0.48), grid(xz, 1.5));\n"
	"  vec2 ax = abs(xz) / (fwidth(xz) * 1.5);\n"
	"  c = mix(c, vec3(0.45, 0.30, 0.30), (1.0 - min(ax.y, 1.0)) * 0.6);\n"
	"  c = mix(c, vec3(0.30, 0.42, 0.32), (1.0 - min(ax.x, 1.0)) * 0.6);\n"
	"  for (int i = 0; i < 8; i++) {\n"
	"    if (i >= u_nblobs) break;\n"
	"    float d = length(xz - u_blobs[i].xy) / u_blobs[i].z;\n"
	"    c *= 1.0 - 0.45 * exp(-d * d * 2.5);\n"
	"  }\n"
	"  float f = smoothstep(u_fade * 0.95, u_fade * 0.35, length(xz - u_target.xz));\n"
	"  o_color = vec4(c, f);\n"
	"}\n";

static const char sky_vs[] =
	"out float v_t;\n"
	"void main() {\n"
	"  vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));\n"
	"  v_t = p.y * 0.5 + 0.5;\n"
	"  gl_Position = vec4(p, 1.0, 1.0);\n"
	"}\n";

static const char sky_fs[] =
	"in float v_t;\n"
	"out vec4 o_color;\n"
	"void main() {\n"
	"  vec3 lo = vec3(0.205, 0.215, 0.25), hi = vec3(0.075, 0.08, 0.105);\n"
	"  o_color = vec4(mix(lo, hi, smoothstep(0.2, 1.0, v_t)), 1.0);\n"
	"}\n";

static void upload_mesh(struct mesh *m, const float *verts, size_t n_verts,
			const unsigned short *idx, size_t n_idx)
{
	glGenVertexArrays(1, &m->vao);
	glBindVertexArray(m->vao);
	glGenBuffers(1, &m->vbo);
	glBindBuffer(GL_ARRAY_BUFFER, m->vbo);
	glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(n_verts * 6 * sizeof(float)), verts, GL_STATIC_DRAW);
	glEnableVertexAttribArray(0);
	glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float), (void *)0);
	glEnableVertexAttribArray(1);
	glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, 6 * sizeof(float),
			      (void *)(3 * sizeof(float)));
	glGenBuffers(1, &m->ibo);
	glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m->ibo);
	glBufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)(n_idx * sizeof(*idx)), idx, GL_STATIC_DRAW);
	m->n_index = (GLsizei)n_idx;
}

/* Instance attributes 2..5 from the shared instance buffer, one step per instance. */
static void bind_instances(struct scene_renderer *r, const struct mesh *m)
{
	glBindVertexArray(m->vao);
	glBindBuffer(GL_ARRAY_BUFFER, r->inst_vbo);
	for (int i = 0; i < 4; i++) {
		glEnableVertexAttribArray((GLuint)(2 + i));
		glVertexAttribPointer((GLuint)(2 + i), 4, GL_FLOAT, GL_FALSE, sizeof(struct instance),
				      (void *)(i * 4 * sizeof(float)));
		glVertexAttribDivisor((GLuint)(2 + i), 1);
	}
}

static void build_sphere(struct mesh *m)
{
	size_t nv = (SPHERE_RINGS + 1) * (SPHERE_SEGS + 1);
	float *v = xmalloc(nv * 6 * sizeof(float));
	unsigned short *idx = xmalloc(SPHERE_RINGS * SPHERE_SEGS * 6 * sizeof(*idx));
	size_t k = 0, n = 0;

	for (int i = 0; i <= SPHERE_RINGS; i++) {
		float th = (float)M_PI * (float)i / SPHERE_RINGS;
		for (int j = 0; j <= SPHERE_SEGS; j++) {
			float ph = 2 * (float)M_PI * (float)j / SPHERE_SEGS;
			float x = sinf(th) * cosf(ph), y = cosf(th), z = sinf(th) * sinf(ph);
			float p[6] = { x, y, z, x, y, z };
			memcpy(v + 6 * k++, p, sizeof(p));
		}
	}
	for (int i = 0; i < SPHERE_RINGS; i++)
		for (int j = 0; j < SPHERE_SEGS; j++) {
			unsigned short a = (unsigned short)(i * (SPHERE_SEGS + 1) + j);
			unsigned short b = (unsigned short)(a + SPHERE_SEGS + 1);
			/* Counter-clockwise seen from outside (back faces are culled). */
			unsigned short q[6] = { a, (unsigned short)(a + 1), b,
						(unsigned short)(a + 1), (unsigned short)(b + 1), b };
			memcpy(idx + n, q, sizeof(q));
			n += 6;
		}
	upload_mesh(m, v, nv, idx, n);
	free(v);
	free(idx);
}

/* Open cylinder of radius 1 from z=0 to z=1; the joint spheres close it. */
static void build_cylinder(struct mesh *m)
{
	float v[(CYL_SEGS + 1) * 2 * 6];
	unsigned short idx[CYL_SEGS * 6];
	size_t n = 0;

	for (int j = 0; j <= CYL_SEGS; j++) {
		float ph = 2 * (float)M_PI * (float)j / CYL_SEGS, x = cosf(ph), y = sinf(ph);
		float a[12] = { x, y, 0, x, y, 0, x, y, 1, x, y, 0 };
		memcpy(v + 12 * j, a, sizeof(a));
	}
	for (int j = 0; j < CYL_SEGS; j++) {
		unsigned short a = (unsigned short)(2 * j);
		unsigned short q[6] = { a, (unsigned short)(a + 2), (unsigned short)(a + 1),
					(unsigned short)(a + 1), (unsigned short)(a + 2),
					(unsigned short)(a + 3) };
		memcpy(idx + n, q, sizeof(q));
		n += 6;
	}
	upload_mesh(m, v, (CYL_SEGS + 1) * 2, idx, n);
}

struct scene_renderer *scene_create(void)
{
	struct scene_renderer *r = xcalloc(1, sizeof(*r));

	r->prog_mesh = shader_program("mesh", mesh_vs, mesh_fs);
	r->prog_floor = shader_program("floor", floor_vs, floor_fs);
	r->prog_sky = shader_program("sky", sky_vs, sky_fs);
	if (!r->prog_mesh || !r->prog_floor || !r->prog_sky) {
		scene_destroy(r);
		return NULL;
	}
	r->u_mesh_vp = glGetUniformLocation(r->prog_mesh, "u_vp");
	r->u_mesh_eye = glGetUniformLocation(r->prog_mesh, "u_eye");
	r->u_mesh_light = glGetUniformLocation(r->prog_mesh, "u_light");
	r->u_mesh_shadow = glGetUniformLocation(r->prog_mesh, "u_shadow");
	r->u_mesh_floor = glGetUniformLocation(r->prog_mesh, "u_floor");
	r->u_floor_vp = glGetUniformLocation(r->prog_floor, "u_vp");
	r->u_floor_target = glGetUniformLocation(r->prog_floor, "u_target");
	r->u_floor_fade = glGetUniformLocation(r->prog_floor, "u_fade");
	r->u_floor_y = glGetUniformLocation(r->prog_floor, "u_y");
	r->u_floor_blobs = glGetUniformLocation(r->prog_floor, "u_blobs");
	r->u_floor_nblobs = glGetUniformLocation(r->prog_floor, "u_nblobs");

	glGenBuffers(1, &r->inst_vbo);
	build_sphere(&r->sphere);
	bind_instances(r, &r->sphere);
	build_cylinder(&r->cylinder);
	bind_instances(r, &r->cylinder);

	static const float quad[8] = { -1, -1, 1, -1, -1, 1, 1, 1 };
	glGenVertexArrays(1, &r->floor_vao);
	glBindVertexArray(r->floor_vao);
	glGenBuffers(1, &r->floor_vbo);
	glBindBuffer(GL_ARRAY_BUFFER, r->floor_vbo);
	glBufferData(GL_ARRAY_BUFFER, sizeof(quad), quad, GL_STATIC_DRAW);
	glEnableVertexAttribArray(0);
	glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 0, (void *)0);
	glGenVertexArrays(1, &r->sky_vao);
	glBindVertexArray(0);
	return r;
}

static void free_mesh(struct mesh *m)
{
	glDeleteVertexArrays(1, &m->vao);
	glDeleteBuffers(1, &m->vbo);
	glDeleteBuffers(1, &m->ibo);
}

void scene_destroy(struct scene_renderer *r)
{
	if (!r)
		return;
	free_mesh(&r->sphere);
	free_mesh(&r->cylinder);
	glDeleteBuffers(1, &r->inst_vbo);
	glDeleteBuffers(1, &r->floor_vbo);
	glDeleteVertexArrays(1, &r->floor_vao);
	glDeleteVertexArrays(1, &r->sky_vao);
	glDeleteProgram(r->prog_mesh);
	glDeleteProgram(r->prog_floor);
	glDeleteProgram(r->prog_sky);
	free(r);
}

static void draw_instances(struct scene_renderer *r, const struct mesh *m,
			   const struct instance *inst, int n)
{
	if (n <= 0)
		return;
	glBindBuffer(GL_ARRAY_BUFFER, r->inst_vbo);
	glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)((size_t)n * sizeof(*inst)), inst, GL_STREAM_DRAW);
	glBindVertexArray(m->vao);
	glDrawElementsInstanced(GL_TRIANGLES, m->n_index, GL_UNSIGNED_SHORT, (void *)0, n);
}

static void draw_figures(struct scene_renderer *r, const struct scene_frame *f)
{
	draw_instances(r, &r->sphere, f->spheres, f->n_spheres);
	draw_instances(r, &r->cylinder, f->cylinders, f->n_cylinders);
}

void scene_draw(struct scene_renderer *r, const struct scene_frame *f, int x, int y, unsigned w,
		unsigned h)
{
	glViewport(x, y, (GLsizei)w, (GLsizei)h);
	glScissor(x, y, (GLsizei)w, (GLsizei)h);
	glEnable(GL_SCISSOR_TEST);
	glDisable(GL_DEPTH_TEST);
	glDisable(GL_BLEND);
	glDepthMask(GL_FALSE);
	glUseProgram(r->prog_sky);
	glBindVertexArray(r->sky_vao);
	glDrawArrays(GL_TRIANGLES, 0, 3);

	/* Floor: blended over the sky so its far edge dissolves; writes depth for the figures. */
	glEnable(GL_BLEND);
	glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
	glEnable(GL_DEPTH_TEST);
	glDepthFunc(GL_LESS);
	glDepthMask(GL_TRUE);
	glUseProgram(r->prog_floor);
	glUniformMatrix4fv(r->u_floor_vp, 1, GL_FALSE, f->view_proj.m);
	glUniform3f(r->u_floor_target, f->target.x, f->target.y, f->target.z);
	glUniform1f(r->u_floor_fade, f->floor_fade);
	glUniform1f(r->u_floor_y, f->floor_y);
	glUniform3fv(r->u_floor_blobs, 8, &f->blobs[0][0]);
	glUniform1i(r->u_floor_nblobs, f->n_blobs);
	glBindVertexArray(r->floor_vao);
	glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);

	/* Shadows: each floor pixel darkened once, however many limbs project onto it. */
	glUseProgram(r->prog_mesh);
	glUniformMatrix4fv(r->u_mesh_vp, 1, GL_FALSE, f->view_proj.m);
	glUniform3f(r->u_mesh_eye, f->eye.x, f->eye.y, f->eye.z);
	glUniform3f(r->u_mesh_light, f->light_dir.x, f->light_dir.y, f->light_dir.z);
	glUniform1f(r->u_mesh_floor, f->floor_y);
	glUniform1i(r->u_mesh_shadow, 1);
	glEnable(GL_STENCIL_TEST);
	glStencilFunc(GL_EQUAL, 0, 0xff);
	glStencilOp(GL_KEEP, GL_KEEP, GL_INCR);
	glDepthMask(GL_FALSE);
	draw_figures(r, f);
	glDisable(GL_STENCIL_TEST);

	glDisable(GL_BLEND);
	glDepthMask(GL_TRUE);
	glEnable(GL_CULL_FACE);
	glCullFace(GL_BACK);
	glFrontFace(GL_CCW);
	glUniform1i(r->u_mesh_shadow, 0);
	draw_figures(r, f);
	glDisable(GL_CULL_FACE);
	glDisable(GL_DEPTH_TEST);
	glDisable(GL_SCISSOR_TEST);
	glBindVertexArray(0);
}

/* ---- camera image --------------------------------------------------------------------- */

struct image_renderer {
	GLuint prog, vao, tex[3];
	GLint u_rect, u_chroma;
	unsigned w, h;            /* size of the luma texture, 0 none yet */
	bool chroma_sized;        /* chroma textures hold a frame-sized plane */
};

static const char image_vs[] =
	"uniform vec4 u_rect;\n"   /* x0, y0, x1, y1 in clip space */
	"out vec2 v_uv;\n"
	"void main() {\n"
	"  vec2 t = vec2(float(gl_VertexID & 1), float((gl_VertexID >> 1) & 1));\n"
	"  v_uv = vec2(t.x, 1.0 - t.y);\n"
	"  gl_Position = vec4(mix(u_rect.xy, u_rect.zw, t), 0.0, 1.0);\n"
	"}\n";

/* Full-range BT.601 (what webcams' MJPEG carries). */
static const char image_fs[] =
	"in vec2 v_uv;\n"
	"uniform sampler2D u_y, u_cb, u_cr; uniform int u_chroma;\n"
	"out vec4 o_color;\n"
	"void main() {\n"
	"  float y = texture(u_y, v_uv).r;\n"
	"  vec3 c = vec3(y);\n"
	"  if (u_chroma != 0) {\n"
	"    float cb = texture(u_cb, v_uv).r - 0.5, cr = texture(u_cr, v_uv).r - 0.5;\n"
	"    c = vec3(y + 1.402 * cr, y - 0.344136 * cb - 0.714136 * cr, y + 1.772 * cb);\n"
	"  }\n"
	"  o_color = vec4(clamp(c, 0.0, 1.0), 1.0);\n"
	"}\n";

struct image_renderer *image_create(void)
{
	struct image_renderer *r = xcalloc(1, sizeof(*r));

	r->prog = shader_program("image", image_vs, image_fs);
	if (!r->prog) {
		free(r);
		return NULL;
	}
	r->u_rect = glGetUniformLocation(r->prog, "u_rect");
	r->u_chroma = glGetUniformLocation(r->prog, "u_chroma");
	glUseProgram(r->prog);
	glUniform1i(glGetUniformLocation(r->prog, "u_y"), 0);
	glUniform1i(glGetUniformLocation(r->prog, "u_cb"), 1);
	glUniform1i(glGetUniformLocation(r->prog, "u_cr"), 2);
	glGenVertexArrays(1, &r->vao);
	glGenTextures(3, r->tex);
	for (int i = 0; i < 3; i++) {
		glBindTexture(GL_TEXTURE_2D, r->tex[i]);
		glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
		glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
		glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
		glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
	}
	return r;
}

void image_destroy(struct image_renderer *r)
{
	if (!r)
		return;
	glDeleteTextures(3, r->tex);
	glDeleteVertexArrays(1, &r->vao);
	glDeleteProgram(r->prog);
	free(r);
}

static void upload_plane(GLuint tex, const uint8_t *data, size_t stride, unsigned w, unsigned h,
			 bool realloc_tex)
{
	glBindTexture(GL_TEXTURE_2D, tex);
	glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
	glPixelStorei(GL_UNPACK_ROW_LENGTH, (GLint)stride);
	if (realloc_tex)
		glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, (GLsizei)w, (GLsizei)h, 0, GL_RED,
			     GL_UNSIGNED_BYTE, data);
	else
		glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, (GLsizei)w, (GLsizei)h, GL_RED,
				GL_UNSIGNED_BYTE, data);
	glPixelStorei(GL_UNPACK_ROW_LENGTH, 0);
}

void image_draw(struct image_renderer *r, const struct frame *f, float x, float y, float w,
		float h, unsigned vw, unsigned vh)
{
	bool chroma = f->cb && f->cr;
	bool re = f->width != r->w || f->height != r->h;
	unsigned cw = (f->width + 1) / 2, ch = (f->height + 1) / 2;

	glActiveTexture(GL_TEXTURE0);
	upload_plane(r->tex[0], f->luma, f->stride, f->width, f->height, re);
	if (chroma) {
		bool re_c = re || !r->chroma_sized;
		glActiveTexture(GL_TEXTURE1);
		upload_plane(r->tex[1], f->cb, f->chroma_stride, cw, ch, re_c);
		glActiveTexture(GL_TEXTURE2);
		upload_plane(r->tex[2], f->cr, f->chroma_stride, cw, ch, re_c);
		r->chroma_sized = true;
	} else if (re || r->chroma_sized || !r->w) {
		/* Keep the chroma textures complete even when the shader ignores them. */
		static const uint8_t grey = 128;
		glActiveTexture(GL_TEXTURE1);
		upload_plane(r->tex[1], &grey, 1, 1, 1, true);
		glActiveTexture(GL_TEXTURE2);
		upload_plane(r->tex[2], &grey, 1, 1, 1, true);
		r->chroma_sized = false;
	}
	r->w = f->width;
	r->h = f->height;
	glActiveTexture(GL_TEXTURE0);
	glUseProgram(r->prog);
	glUniform4f(r->u_rect, 2 * x / (float)vw - 1, 1 - 2 * (y + h) / (float)vh,
		    2 * (x + w) / (float)vw - 1, 1 - 2 * y / (float)vh);
	glUniform1i(r->u_chroma, chroma);
	glDisable(GL_DEPTH_TEST);
	glDisable(GL_BLEND);
	glBindVertexArray(r->vao);
	glDrawArrays(GL_TRIANGLE_STRIP, 0, 4);
	for (int i = 2; i >= 0; i--) {
		glActiveTexture((GLenum)(GL_TEXTURE0 + i));
		glBindTexture(GL_TEXTURE_2D, r->tex[i]);
	}
}
