/* SPDX-License-Identifier: MIT */
/* disp_private: what the files of display/ share: small vector math, the GL context seam,
 * the renderer, text and the 2D batch. Private to display/. */
#pragma once
#define GL_GLEXT_PROTOTYPES 1
#include <GL/gl.h>
#include <GL/glext.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>

#include "display/display.h"

/* ---- math: column-major 4x4 like GL ---------------------------------------------------- */

struct vec3 { float x, y, z; };
struct mat4 { float m[16]; };

static inline struct vec3 v3(float x, float y, float z) { return (struct vec3){ x, y, z }; }
static inline struct vec3 v3_add(struct vec3 a, struct vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline struct vec3 v3_sub(struct vec3 a, struct vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline struct vec3 v3_scale(struct vec3 a, float s) { return v3(a.x * s, a.y * s, a.z * s); }
static inline float v3_dot(struct vec3 a, struct vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline struct vec3 v3_cross(struct vec3 a, struct vec3 b)
{
	return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float v3_len(struct vec3 a) { return sqrtf(v3_dot(a, a)); }
static inline struct vec3 v3_norm(struct vec3 a)
{
	float l = v3_len(a);
	return l > 1e-12f ? v3_scale(a, 1.0f / l) : v3(0, 1, 0);
}

struct mat4 m4_mul(struct mat4 a, struct mat4 b);
struct mat4 m4_perspective(float fovy_rad, float aspect, float znear, float zfar);
struct mat4 m4_look_at(struct vec3 eye, struct vec3 target, struct vec3 up);
/* Clip coordinates of a point. */
void m4_apply(const struct mat4 *m, struct vec3 p, float out[4]);

/* ---- GL context (disp_context.c) ------------------------------------------------------- */

struct disp_context;
struct GLFWwindow;
/* Window: GLFW; offscreen: EGL surfaceless, else a hidden GLFW window. -ENODEV (logged)
 * when neither works. */
int ctx_open(enum disp_mode mode, unsigned width, unsigned height, const char *title,
	     bool fullscreen, struct disp_context **out);
void ctx_close(struct disp_context *c);
struct GLFWwindow *ctx_window(struct disp_context *c);   /* NULL offscreen via EGL */
const char *ctx_backend(const struct disp_context *c);   /* "glfw", "egl", "glfw-hidden" */

/* ---- shaders (disp_shader.c) ----------------------------------------------------------- */

/* Compiles and links; the sources are written for GLSL 330 core and GLSL ES 300, the
 * version line is prepended here. Returns the program or 0 (logged). */
GLuint shader_program(const char *name, const char *vs, const char *fs);

/* ---- 2D batch: solid shapes and text in pixel coordinates (disp_2d.c) ------------------ */

struct batch2d;
struct batch2d *batch_create(void);
void batch_destroy(struct batch2d *b);
/* Starts a frame of w x h pixels (y down). */
void batch_begin(struct batch2d *b, unsigned w, unsigned h);
void batch_rect(struct batch2d *b, float x, float y, float w, float h, const float rgba[4]);
void batch_line(struct batch2d *b, float x0, float y0, float x1, float y1, float width,
		const float rgba[4]);
void batch_disc(struct batch2d *b, float x, float y, float r, const float rgba[4]);
void batch_ring(struct batch2d *b, float x, float y, float r, float width, const float rgba[4]);
/* Text at the baseline (x, y) in the font of the given pixel size (rounded to one of the
 * atlases kept). Returns the advance in pixels. */
float batch_text(struct batch2d *b, float x, float y, float size_px, const float rgba[4],
		 const char *text);
float batch_text_width(struct batch2d *b, float size_px, const char *text);
/* Draws everything queued, then forgets it. */
void batch_flush(struct batch2d *b);
bool batch_has_font(const struct batch2d *b);

/* ---- the 3D scene renderer (disp_scene.c) ---------------------------------------------- */

struct scene_renderer;
struct scene_renderer *scene_create(void);
void scene_destroy(struct scene_renderer *r);

/* One instance of the sphere or cylinder mesh: a 3x4 affine matrix (rows) and a colour. */
struct instance {
	float m[12];
	float rgba[4];
};

struct scene_frame {
	struct mat4 view_proj;
	struct vec3 eye, target;
	struct vec3 light_dir;      /* towards the light */
	const struct instance *spheres, *cylinders;
	int n_spheres, n_cylinders;
	float blobs[8][3];          /* soft contact shadows on the floor: x, z, radius */
	int n_blobs;
	float floor_y;
	float floor_fade;           /* distance where the grid fades out */
};
/* Draws background, floor grid, planar shadows and the figures into the viewport (x, y from
 * the bottom left, GL style) of the bound framebuffer. */
void scene_draw(struct scene_renderer *r, const struct scene_frame *f, int x, int y, unsigned w,
		unsigned h);
/* The 2D camera image (luma and optional chroma) fitted into a rectangle of the viewport. */
struct image_renderer;
struct image_renderer *image_create(void);
void image_destroy(struct image_renderer *r);
void image_draw(struct image_renderer *r, const struct frame *f, float x, float y, float w,
		float h, unsigned vw, unsigned vh);

/* ---- the view (disp_view.c, disp_hud.c, disp_window.c) --------------------------------- */

/* A figure: a motion placed in the scene (metres, Y up, its lowest point on the floor). */
struct figure {
	const struct mo_motion *m;
	char *name;
	float rgb[3];
	float scale;              /* file units -> metres */
	double floor_y;           /* lowest joint height over the take, file units */
	double start_x, start_z;  /* centroid at frame 0, file units: placed at the offset */
	struct vec3 offset;       /* side-by-side placement, metres */
	float *bone_r;            /* per joint: radius of the bone from its parent, 0 none */
	float *joint_r;           /* per joint: sphere radius, 0 not drawn */
	int head;                 /* joint drawn with a head sphere, or -1 */
	int head_tip;             /* joint the head points at (End Site or child), or -1 */
	float (*track)[2];        /* per frame: smoothed centroid x, z (metres, placed) */
	struct mo_xform *world;   /* scratch for mo_fk */
	struct vec3 *pos;         /* placed joint positions at the current time */
	size_t frame;             /* frame shown */
	bool valid;               /* pos holds a pose */
	bool ground_each_pose;    /* live: no take to find the floor in, stand each pose on it */
};

struct orbit {
	float yaw, pitch;         /* radians, added to the framing's */
	float zoom;               /* distance factor */
};

struct disp_view {
	struct disp_config cfg;
	struct disp_context *ctx;
	struct scene_renderer *scene;
	struct image_renderer *image;
	struct batch2d *batch;
	GLuint fbo_ms, rb_ms_color, rb_ms_depth, fbo_rs, rb_rs_color;
	unsigned fb_w, fb_h;      /* size of the framebuffers above */
	unsigned w, h;            /* size drawn: the image, or the window's framebuffer */
	int samples;

	struct figure *fig;
	int n_fig;
	enum disp_layout layout;
	struct vec3 travel_axis;  /* unit, horizontal: where the figures walk, or +Z */

	double time, duration;
	bool playing, loop, help;
	double speed;
	struct orbit orbit;

	/* camera of the last frame drawn (the 3D viewport of it) */
	struct mat4 view_proj;
	struct vec3 eye, target;
	int vp_x, vp_y;           /* 3D viewport, GL convention (from the bottom) */
	unsigned vp_w, vp_h;

	struct instance *spheres, *cylinders;
	int cap_spheres, cap_cylinders;

	/* live view */
	struct figure live_fig;
	uint64_t live_skeleton_id;                /* what live_fig was built for, 0 none */
	uint64_t live_pose_serial;
	double live_fps_shown;

	struct input *input;      /* window event state (disp_window.c), NULL offscreen */
};

/* disp_figure.c */
void figure_init(struct figure *f, const struct mo_motion *m, const char *name);
void figure_free(struct figure *f);     /* and zeroes it */
/* Floor height, start position and the smoothed centroid track over the take. */
void figure_analyse(struct figure *f);
/* Forward kinematics of one frame's values into f->pos (placed, metres). */
void figure_pose(struct disp_view *v, struct figure *f, const double *values);

/* disp_view.c */
int view_draw(struct disp_view *v);       /* into fbo_ms, resolved into fbo_rs */
/* Pixel (y down) of a world point in the last frame drawn; -ERANGE behind the camera. */
int view_project(const struct disp_view *v, struct vec3 p, float px[2], float *depth);
void view_reset_camera(struct disp_view *v);
void view_seek_clamped(struct disp_view *v, double t);
size_t view_frame_count(const struct disp_view *v);

/* disp_window.c */
void window_input_free(struct disp_view *v);

/* disp_hud.c: the 2D layer over the 3D view; live view panels. */
void hud_draw_3d(struct disp_view *v);
void hud_draw_live(struct disp_view *v, const struct disp_live_frame *lf,
		   const struct disp_live_pose *lp, const struct disp_status *st,
		   float img_rect[4]);
/* One HUD unit: 1 pixel at 720 lines, scaled with the window (not below 0.75). */
float hud_unit(const struct disp_view *v);
/* Timeline geometry (pixels, y down) shared with the mouse handling. */
void hud_timeline_rect(const struct disp_view *v, float r[4]);
