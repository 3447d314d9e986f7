/* SPDX-License-Identifier: MIT */
/* disp_gl: matrices and shader compilation shared by the renderers. */
#include "display/disp_private.h"

#include <stdio.h>
#include <string.h>

#define LOG_TAG "display"
#include "common/log.h"

struct mat4 m4_mul(struct mat4 a, struct mat4 b)
{
	struct mat4 r;

	for (int c = 0; c < 4; c++)
		for (int row = 0; row < 4; row++) {
			float s = 0;
			for (int k = 0; k < 4; k++)
				s += a.m[k * 4 + row] * b.m[c * 4 + k];
			r.m[c * 4 + row] = s;
		}
	return r;
}

struct mat4 m4_perspective(float fovy_rad, float aspect, float znear, float zfar)
{
	struct mat4 r = { { 0 } };
	float f = 1.0f / tanf(fovy_rad / 2);

	r.m[0] = f / aspect;
	r.m[5] = f;
	r.m[10] = (zfar + znear) / (znear - zfar);
	r.m[11] = -1;
	r.m[14] = 2 * zfar * znear / (znear - zfar);
	return r;
}

struct mat4 m4_look_at(struct vec3 eye, struct vec3 target, struct vec3 up)
{
	struct vec3 f = v3_norm(v3_sub(target, eye));
	struct vec3 s = v3_norm(v3_cross(f, up));
	struct vec3 u = v3_cross(s, f);
	struct mat4 r = { { s.x, u.x, -f.x, 0, s.y, u.y, -f.y, 0, s.z, u.z, -f.z, 0,
			    -v3_dot(s, eye), -v3_dot(u, eye), v3_dot(f, eye), 1 } };
	return r;
}

void m4_apply(const struct mat4 *m, struct vec3 p, float out[4])
{
	for (int row = 0; row < 4; row++)
		out[row] = m->m[row] * p.x + m->m[4 + row] * p.y + m->m[8 + row] * p.z +
			   m->m[12 + row];
}

static GLuint compile(const char *name, GLenum type, const char *src)
{
	/* The same bodies compile as GLSL 330 core (desktop) and GLSL ES 300 (kiosk boards). */
	const char *version = strstr((const char *)glGetString(GL_VERSION), "OpenGL ES") ?
				      "#version 300 es\nprecision highp float;\n" :
				      "#version 330 core\n";
	const char *parts[2] = { version, src };
	GLuint s = glCreateShader(type);
	GLint ok = 0;

	glShaderSource(s, 2, parts, NULL);
	glCompileShader(s);
	glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
	if (!ok) {
		char info[1024];
		glGetShaderInfoLog(s, sizeof(info), NULL, info);
		log_error("shader %s (%s): %s", name, type == GL_VERTEX_SHADER ? "vertex" : "fragment",
			  info);
		glDeleteShader(s);
		return 0;
	}
	return s;
}

GLuint shader_program(const char *name, const char *vs, const char *fs)
{
	GLuint v = compile(name, GL_VERTEX_SHADER, vs);
	GLuint f = v ? compile(name, GL_FRAGMENT_SHADER, fs) : 0;
	GLint ok = 0;

	if (!f) {
		glDeleteShader(v);
		return 0;
	}
	GLuint p = glCreateProgram();
	glAttachShader(p, v);
	glAttachShader(p, f);
	glLinkProgram(p);
	glDeleteShader(v);
	glDeleteShader(f);
	glGetProgramiv(p, GL_LINK_STATUS, &ok);
	if (!ok) {
		char info[1024];
		glGetProgramInfoLog(p, sizeof(info), NULL, info);
		log_error("shader %s: link: %s", name, info);
		glDeleteProgram(p);
		return 0;
	}
	return p;
}
