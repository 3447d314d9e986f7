/* SPDX-License-Identifier: MIT */
/* disp_view: the 3D preview of BVH figures and the frame loop shared by window and images.
 *
 * Design: every figure is normalised once when added (metres from its bone lengths, its
 * lowest point over the take on the floor, its start at the origin of its lane), so takes
 * in centimetres and in CMU units stand side by side at the same size, and a sketch and
 * its enhanced take (same skeleton) keep exactly the same scale. The camera is a function
 * of the playback time only (it follows the figures' smoothed centroid), so a snapshot of
 * frame N is the same picture whichever way it was reached. Each frame is drawn into one
 * multisampled framebuffer of the output size and resolved; the window blits that to the
 * screen, the offscreen path reads it back, so both show the same pixels.
 *
 * Threads: all of it on the thread that opened the view (GL). */
#include "display/disp_private.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#define LOG_TAG "display"
#include "common/log.h"
#include "common/xalloc.h"

#define LANE_SPACING_M 1.05f
#define TARGET_HEIGHT_M 0.88f
#define FOV_Y_RAD 0.70f

/* Sketch blue and enhanced purple first (thesis fig 5.16), then distinct warm/green hues. */
static const float palette[][3] = {
	{ 0.26f, 0.55f, 1.00f }, { 0.70f, 0.36f, 0.95f }, { 1.00f, 0.58f, 0.20f },
	{ 0.30f, 0.82f, 0.45f }, { 0.95f, 0.35f, 0.45f }, { 0.25f, 0.85f, 0.85f },
};

/* Where the figures stand: lanes across the direction the first one travels. */
static void layout(struct disp_view *v)
{
	struct vec3 axis = v3(0, 0, 1);

	if (v->n_fig && v->fig[0].m->n_frames > 1) {
		const struct figure *f = &v->fig[0];
		size_t last = f->m->n_frames - 1;
		struct vec3 d = v3(f->track[last][0] - f->track[0][0], 0,
				   f->track[last][1] - f->track[0][1]);
		if (v3_len(d) > 0.5f)
			axis = v3_norm(d);
	}
	v->travel_axis = axis;
	struct vec3 side = v3(axis.z, 0, -axis.x);
	for (int i = 0; i < v->n_fig; i++) {
		float k = v->layout == DISP_OVERLAID ? 0 : (float)i - (float)(v->n_fig - 1) / 2;
		v->fig[i].offset = v3_scale(side, k * LANE_SPACING_M);
	}
}

/* ---- public: figures and time --------------------------------------------------------- */

int disp_add_figure(struct disp_view *v, const struct mo_motion *m, const char *name,
		    const float rgb[3])
{
	if (!m || m->n_joints <= 0)
		return -EINVAL;
	v->fig = xreallocarray(v->fig, (size_t)v->n_fig + 1, sizeof(*v->fig));
	struct figure *f = &v->fig[v->n_fig];
	memset(f, 0, sizeof(*f));
	figure_init(f, m, name);
	memcpy(f->rgb, rgb ? rgb : palette[v->n_fig % (int)(sizeof(palette) / sizeof(palette[0]))],
	       sizeof(f->rgb));
	figure_analyse(f);
	v->n_fig++;
	double d = m->n_frames ? (double)(m->n_frames - 1) * m->frame_time : 0;
	if (d > v->duration)
		v->duration = d;

	int ns = 0, nc = 0;
	for (int i = 0; i < v->n_fig; i++)
		ns += v->fig[i].m->n_joints + 1, nc += v->fig[i].m->n_joints;
	v->spheres = xreallocarray(v->spheres, (size_t)ns, sizeof(*v->spheres));
	v->cylinders = xreallocarray(v->cylinders, (size_t)nc, sizeof(*v->cylinders));
	v->cap_spheres = ns, v->cap_cylinders = nc;
	layout(v);
	return v->n_fig - 1;
}

int disp_figure_count(const struct disp_view *v)
{
	return v->n_fig;
}

void disp_figure_color(const struct disp_view *v, int figure, float rgb[3])
{
	memcpy(rgb, v->fig[figure].rgb, sizeof(v->fig[figure].rgb));
}

void disp_set_layout(struct disp_view *v, enum disp_layout l)
{
	v->layout = l;
	layout(v);
}

void disp_seek(struct disp_view *v, double t)
{
	v->time = t < 0 ? 0 : t;
}

void disp_set_speed(struct disp_view *v, double speed)
{
	v->speed = speed < 0.125 ? 0.125 : speed > 4 ? 4 : speed;
}

double disp_time(const struct disp_view *v)
{
	return v->time;
}

double disp_duration(const struct disp_view *v)
{
	return v->duration;
}

void view_seek_clamped(struct disp_view *v, double t)
{
	if (t < 0)
		t = 0;
	if (t > v->duration)
		t = v->duration;
	v->time = t;
}

size_t view_frame_count(const struct disp_view *v)
{
	return v->n_fig ? v->fig[0].m->n_frames : 0;
}

static size_t frame_at(const struct figure *f, double t)
{
	if (!f->m->n_frames)
		return 0;
	/* Nearest frame; the small bias keeps t = N * frame_time on frame N despite rounding. */
	double x = f->m->frame_time > 0 ? t / f->m->frame_time + 1e-6 : 0;
	size_t i = x <= 0 ? 0 : (size_t)floor(x + 0.5);
	return i >= f->m->n_frames ? f->m->n_frames - 1 : i;
}

size_t disp_figure_frame(const struct disp_view *v, int figure)
{
	return frame_at(&v->fig[figure], v->time);
}

void disp_size(const struct disp_view *v, unsigned *width, unsigned *height)
{
	*width = v->w;
	*height = v->h;
}

/* ---- camera and instances ------------------------------------------------------------- */

void view_reset_camera(struct disp_view *v)
{
	v->orbit.yaw = 0;
	v->orbit.pitch = 0;
	v->orbit.zoom = 1;
}

/* Camera looking at centre from the three-quarter front of the travel direction, far
 * enough back that every figure (at the spots[] given, n of them) fits the viewport. */
static void frame_camera(struct disp_view *v, struct vec3 centre, const struct vec3 *spots,
			 int n, float aspect)
{
	float base_yaw = 0.55f;   /* a three-quarter view reads limbs better than the front */
	float yaw = base_yaw + v->orbit.yaw;
	float pitch = 0.16f + v->orbit.pitch;
	struct vec3 fwd = v->travel_axis, side = v3(fwd.z, 0, -fwd.x);
	struct vec3 dir_h = v3_add(v3_scale(fwd, cosf(yaw)), v3_scale(side, sinf(yaw)));
	struct vec3 right = v3(-dir_h.z, 0, dir_h.x);
	float half_w = 0.7f, near = 0, height = 2.1f;
	float t = tanf(FOV_Y_RAD / 2);

	for (int i = 0; i < n; i++) {
		struct vec3 d = v3_sub(spots[i], centre);
		float s = fabsf(v3_dot(d, right)) + 0.7f, f = v3_dot(d, dir_h);
		if (s > half_w)
			half_w = s;
		if (f > near)
			near = f;   /* a figure nearer the camera than the centre: step back */
	}
	float dist = fmaxf(height / 2 / t, half_w / (t * aspect)) + 0.8f + 1.3f * near;
	dist *= v->orbit.zoom;
	v->target = v3(centre.x, TARGET_HEIGHT_M, centre.z);
	v->eye = v3_add(v->target, v3_add(v3_scale(dir_h, dist * cosf(pitch)),
					  v3(0, dist * sinf(pitch), 0)));
	struct mat4 proj = m4_perspective(FOV_Y_RAD, aspect, 0.05f, 200.0f);
	/* Lift the picture by half the timeline panel so the feet stay clear of it. */
	if (!v->cfg.live) {
		float k = 76.0f * hud_unit(v) / (float)v->h;
		for (int c = 0; c < 4; c++)
			proj.m[c * 4 + 1] += k * proj.m[c * 4 + 3];
	}
	v->view_proj = m4_mul(proj, m4_look_at(v->eye, v->target, v3(0, 1, 0)));
}

static struct instance sphere_at(struct vec3 c, float r, const float rgb[3])
{
	struct instance in = { { r, 0, 0, c.x, 0, r, 0, c.y, 0, 0, r, c.z },
			       { rgb[0], rgb[1], rgb[2], 1 } };
	return in;
}

/* Unit cylinder (z 0..1, radius 1) from a to b. */
static struct instance cylinder_from(struct vec3 a, struct vec3 b, float r, const float rgb[3])
{
	struct vec3 d = v3_sub(b, a);
	struct vec3 z = v3_norm(d);
	struct vec3 helper = fabsf(z.y) < 0.9f ? v3(0, 1, 0) : v3(1, 0, 0);
	struct vec3 x = v3_norm(v3_cross(helper, z)), y = v3_cross(z, x);
	struct instance in = { { x.x * r, y.x * r, d.x, a.x, x.y * r, y.y * r, d.y, a.y,
				 x.z * r, y.z * r, d.z, a.z },
			       { rgb[0], rgb[1], rgb[2], 1 } };
	return in;
}

static void head_sphere(const struct figure *f, struct vec3 *c, float *r)
{
	struct vec3 h = f->pos[f->head], dir;

	if (f->head_tip >= 0)
		dir = v3_norm(v3_sub(f->pos[f->head_tip], h));
	else if (f->m->joints[f->head].parent >= 0)
		dir = v3_norm(v3_sub(h, f->pos[f->m->joints[f->head].parent]));
	else
		dir = v3(0, 1, 0);
	*r = 0.105f;
	*c = v3_add(h, v3_scale(dir, 0.065f));
}

/* Appends the figure's spheres and cylinders. */
static void figure_instances(const struct figure *f, struct instance *s, int *ns,
			     struct instance *c, int *nc)
{
	const struct mo_motion *m = f->m;

	for (int j = 0; j < m->n_joints; j++) {
		if (f->joint_r[j] > 0)
			s[(*ns)++] = sphere_at(f->pos[j], f->joint_r[j], f->rgb);
		if (f->bone_r[j] > 0)
			c[(*nc)++] = cylinder_from(f->pos[m->joints[j].parent], f->pos[j],
						   f->bone_r[j], f->rgb);
	}
	if (f->head >= 0) {
		struct vec3 hc;
		float hr;
		head_sphere(f, &hc, &hr);
		s[(*ns)++] = sphere_at(hc, hr, f->rgb);
	}
}

static struct vec3 light_dir(const struct disp_view *v)
{
	struct vec3 fwd = v->travel_axis, side = v3(fwd.z, 0, -fwd.x);

	return v3_norm(v3_add(v3_add(v3_scale(fwd, 0.45f), v3_scale(side, 0.55f)), v3(0, 1.3f, 0)));
}

static void fill_scene(struct disp_view *v, struct scene_frame *sf, struct figure *figs, int n,
		       struct instance *spheres, struct instance *cylinders)
{
	memset(sf, 0, sizeof(*sf));
	for (int i = 0; i < n; i++) {
		if (!figs[i].valid)
			continue;
		figure_instances(&figs[i], spheres, &sf->n_spheres, cylinders, &sf->n_cylinders);
		if (sf->n_blobs < 8) {
			/* Contact shadow under the body: the centroid of the pose. */
			float sx = 0, sz = 0;
			int k = 0;
			for (int j = 0; j < figs[i].m->n_joints; j++)
				if (figs[i].joint_r[j] > 0)
					sx += figs[i].pos[j].x, sz += figs[i].pos[j].z, k++;
			if (k) {
				sf->blobs[sf->n_blobs][0] = sx / (float)k;
				sf->blobs[sf->n_blobs][1] = sz / (float)k;
				sf->blobs[sf->n_blobs][2] = 0.38f;
				sf->n_blobs++;
			}
		}
	}
	sf->spheres = spheres;
	sf->cylinders = cylinders;
	sf->view_proj = v->view_proj;
	sf->eye = v->eye;
	sf->target = v->target;
	sf->light_dir = light_dir(v);
	sf->floor_y = 0;
	sf->floor_fade = 14.0f;
}

/* Poses, camera and viewport for the current time; no GL. */
static void view_update(struct disp_view *v)
{
	struct vec3 centre = v3(0, 0, 0), spots[16];
	int n_spots = 0;

	for (int i = 0; i < v->n_fig; i++) {
		struct figure *f = &v->fig[i];
		if (!f->m->n_frames) {
			f->valid = false;
			continue;
		}
		f->frame = frame_at(f, v->time);
		figure_pose(v, f, mo_frame(f->m, f->frame));
		struct vec3 c = v3_add(v3(f->track[f->frame][0], 0, f->track[f->frame][1]), f->offset);
		centre = v3_add(centre, c);
		if (n_spots < 16)
			spots[n_spots++] = c;
	}
	if (n_spots)
		centre = v3_scale(centre, 1.0f / (float)n_spots);
	if (v->cfg.live) {
		/* Camera image on the left (60%), the pose in 3D on the right. */
		unsigned left = (unsigned)((float)v->w * 0.6f);
		v->vp_x = (int)left, v->vp_y = 0, v->vp_w = v->w - left, v->vp_h = v->h;
		centre = v3(0, 0, 0);
		n_spots = 0;
		if (v->live_fig.valid) {
			for (int j = 0; j < v->live_fig.m->n_joints; j++)
				centre = v3_add(centre, v->live_fig.pos[j]);
			centre = v3_scale(centre, 1.0f / (float)v->live_fig.m->n_joints);
			centre.y = 0;
		}
	} else {
		v->vp_x = 0, v->vp_y = 0, v->vp_w = v->w, v->vp_h = v->h;
	}
	frame_camera(v, centre, spots, n_spots, (float)v->vp_w / (float)v->vp_h);
}

int view_project(const struct disp_view *v, struct vec3 p, float px[2], float *depth)
{
	float c[4];

	m4_apply(&v->view_proj, p, c);
	if (c[3] <= 1e-6f)
		return -ERANGE;
	px[0] = (float)v->vp_x + (c[0] / c[3] * 0.5f + 0.5f) * (float)v->vp_w;
	px[1] = (float)(v->h - (unsigned)v->vp_y - v->vp_h) + (0.5f - c[1] / c[3] * 0.5f) * (float)v->vp_h;
	if (depth)
		*depth = v3_len(v3_sub(p, v->eye));
	return 0;
}

int disp_project_joint(struct disp_view *v, int figure, int joint, double px[2], double *depth)
{
	float p[2], d;

	if (figure < 0 || figure >= v->n_fig || joint < 0 || joint >= v->fig[figure].m->n_joints)
		return -EINVAL;
	view_update(v);
	int err = view_project(v, v->fig[figure].pos[joint], p, &d);
	if (err < 0)
		return err;
	px[0] = p[0], px[1] = p[1];
	if (depth)
		*depth = d;
	return 0;
}

/* ---- framebuffers and drawing ------------------------------------------------------------ */

static void free_fbos(struct disp_view *v)
{
	glDeleteFramebuffers(1, &v->fbo_ms);
	glDeleteFramebuffers(1, &v->fbo_rs);
	glDeleteRenderbuffers(1, &v->rb_ms_color);
	glDeleteRenderbuffers(1, &v->rb_ms_depth);
	glDeleteRenderbuffers(1, &v->rb_rs_color);
	v->fbo_ms = v->fbo_rs = v->rb_ms_color = v->rb_ms_depth = v->rb_rs_color = 0;
	v->fb_w = v->fb_h = 0;
}

static int ensure_fbos(struct disp_view *v)
{
	if (v->fb_w == v->w && v->fb_h == v->h && v->fbo_ms)
		return 0;
	free_fbos(v);
	GLsizei w = (GLsizei)v->w, h = (GLsizei)v->h;
	glGenRenderbuffers(1, &v->rb_ms_color);
	glBindRenderbuffer(GL_RENDERBUFFER, v->rb_ms_color);
	glRenderbufferStorageMultisample(GL_RENDERBUFFER, v->samples, GL_RGBA8, w, h);
	glGenRenderbuffers(1, &v->rb_ms_depth);
	glBindRenderbuffer(GL_RENDERBUFFER, v->rb_ms_depth);
	glRenderbufferStorageMultisample(GL_RENDERBUFFER, v->samples, GL_DEPTH24_STENCIL8, w, h);
	glGenFramebuffers(1, &v->fbo_ms);
	glBindFramebuffer(GL_FRAMEBUFFER, v->fbo_ms);
	glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, v->rb_ms_color);
	glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
				  v->rb_ms_depth);
	GLenum st = glCheckFramebufferStatus(GL_FRAMEBUFFER);
	glGenRenderbuffers(1, &v->rb_rs_color);
	glBindRenderbuffer(GL_RENDERBUFFER, v->rb_rs_color);
	glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
	glGenFramebuffers(1, &v->fbo_rs);
	glBindFramebuffer(GL_FRAMEBUFFER, v->fbo_rs);
	glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, v->rb_rs_color);
	GLenum st2 = glCheckFramebufferStatus(GL_FRAMEBUFFER);
	if (st != GL_FRAMEBUFFER_COMPLETE || st2 != GL_FRAMEBUFFER_COMPLETE) {
		log_error("framebuffer %ux%u with %d samples incomplete (0x%x, 0x%x)", v->w, v->h,
			  v->samples, st, st2);
		free_fbos(v);
		return -EIO;
	}
	v->fb_w = v->w, v->fb_h = v->h;
	return 0;
}

/* The live pose as a figure: rebuilt when the skeleton changes (a new take). */
static void live_figure(struct disp_view *v, const struct disp_live_pose *lp)
{
	if (!lp) {
		v->live_fig.valid = false;
		return;
	}
	if (lp->skeleton_id != v->live_skeleton_id) {
		figure_free(&v->live_fig);
		figure_init(&v->live_fig, lp->skeleton, "live");
		memcpy(v->live_fig.rgb, palette[0], sizeof(v->live_fig.rgb));
		v->live_fig.ground_each_pose = true;
		v->live_skeleton_id = lp->skeleton_id;
		int n = lp->skeleton->n_joints + 1;
		if (n > v->cap_spheres) {
			v->spheres = xreallocarray(v->spheres, (size_t)n, sizeof(*v->spheres));
			v->cap_spheres = n;
		}
		if (n > v->cap_cylinders) {
			v->cylinders = xreallocarray(v->cylinders, (size_t)n, sizeof(*v->cylinders));
			v->cap_cylinders = n;
		}
	}
	/* Same id, same joints: but the copy may live in another slot now, and the one the
	 * figure was built from may be recycled by the producer. */
	v->live_fig.m = lp->skeleton;
	figure_pose(v, &v->live_fig, lp->values);
}

int view_draw(struct disp_view *v)
{
	struct scene_frame sf;
	int err = ensure_fbos(v);

	if (err < 0)
		return err;
	glBindFramebuffer(GL_FRAMEBUFFER, v->fbo_ms);
	glViewport(0, 0, (GLsizei)v->w, (GLsizei)v->h);
	glClearColor(0.075f, 0.08f, 0.105f, 1);
	glClearStencil(0);
	glClearDepth(1);
	glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);

	if (v->cfg.live) {
		const struct disp_live_frame *lf;
		const struct disp_live_pose *lp;
		struct disp_status st;
		float rect[4];
		disp_live_latest(v->cfg.live, &lf, &lp, &st);
		live_figure(v, lp);
		view_update(v);
		fill_scene(v, &sf, &v->live_fig, 1, v->spheres, v->cylinders);
		scene_draw(v->scene, &sf, v->vp_x, v->vp_y, v->vp_w, v->vp_h);
		hud_draw_live(v, lf, lp, &st, rect);
	} else {
		view_update(v);
		fill_scene(v, &sf, v->fig, v->n_fig, v->spheres, v->cylinders);
		scene_draw(v->scene, &sf, 0, 0, v->w, v->h);
		hud_draw_3d(v);
	}
	glBindFramebuffer(GL_READ_FRAMEBUFFER, v->fbo_ms);
	glBindFramebuffer(GL_DRAW_FRAMEBUFFER, v->fbo_rs);
	glBlitFramebuffer(0, 0, (GLint)v->w, (GLint)v->h, 0, 0, (GLint)v->w, (GLint)v->h,
			  GL_COLOR_BUFFER_BIT, GL_NEAREST);
	GLenum e = glGetError();
	if (e != GL_NO_ERROR) {
		log_error("OpenGL error 0x%x while drawing", e);
		return -EIO;
	}
	return 0;
}

int disp_render_rgb(struct disp_view *v, uint8_t *rgb)
{
	int err = view_draw(v);

	if (err < 0)
		return err;
	if (!rgb) {
		glFinish();
		return glGetError() == GL_NO_ERROR ? 0 : -EIO;
	}
	glBindFramebuffer(GL_READ_FRAMEBUFFER, v->fbo_rs);
	glPixelStorei(GL_PACK_ALIGNMENT, 1);
	glReadPixels(0, 0, (GLsizei)v->w, (GLsizei)v->h, GL_RGB, GL_UNSIGNED_BYTE, rgb);
	/* GL's rows run bottom-up; images top-down. */
	size_t row = (size_t)v->w * 3;
	uint8_t tmp[4096 * 3];
	for (unsigned y = 0; y < v->h / 2; y++) {
		uint8_t *a = rgb + y * row, *b = rgb + (v->h - 1 - y) * row;
		for (size_t x = 0; x < row; x += sizeof(tmp)) {
			size_t n = row - x < sizeof(tmp) ? row - x : sizeof(tmp);
			memcpy(tmp, a + x, n);
			memcpy(a + x, b + x, n);
			memcpy(b + x, tmp, n);
		}
	}
	return glGetError() == GL_NO_ERROR ? 0 : -EIO;
}

/* ---- open/close --------------------------------------------------------------------------- */

int disp_open(const struct disp_config *cfg, struct disp_view **out)
{
	struct disp_view *v = xcalloc(1, sizeof(*v));
	int err;

	v->cfg = *cfg;
	v->w = cfg->width ? cfg->width : 1280;
	v->h = cfg->height ? cfg->height : 720;
	if (v->w > 8192 || v->h > 8192) {
		log_error("view size %ux%u too large (8192 at most)", v->w, v->h);
		free(v);
		return -EINVAL;
	}
	err = ctx_open(cfg->mode, v->w, v->h, cfg->title ? cfg->title : "mocap view",
		       cfg->fullscreen, &v->ctx);
	if (err < 0) {
		free(v);
		return err;
	}
	GLint max_samples = 0;
	glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
	v->samples = cfg->samples > 0 ? cfg->samples : 4;
	const char *renderer = (const char *)glGetString(GL_RENDERER);
	if (cfg->samples <= 0 && cfg->mode == DISP_WINDOW && renderer &&
	    (strstr(renderer, "llvmpipe") || strstr(renderer, "softpipe") ||
	     strstr(renderer, "swrast"))) {
		/* On a CPU renderer 4x multisampling costs ~3x the frame time (bench/
		 * display_bench.c); a smooth window matters more there than smooth edges. */
		v->samples = 1;
		log_info("software OpenGL (%s): multisampling off in the window", renderer);
	}
	if (v->samples > max_samples)
		v->samples = max_samples > 0 ? max_samples : 1;
	if (v->samples == 1)
		v->samples = 0;
	v->scene = scene_create();
	v->image = image_create();
	v->batch = batch_create();
	if (!v->scene || !v->image || !v->batch) {
		disp_close(v);
		return -EIO;
	}
	v->speed = 1;
	v->loop = true;
	view_reset_camera(v);
	v->travel_axis = v3(0, 0, 1);
	*out = v;
	return 0;
}

void disp_close(struct disp_view *v)
{
	if (!v)
		return;
	window_input_free(v);
	if (v->ctx) {
		free_fbos(v);
		scene_destroy(v->scene);
		image_destroy(v->image);
		batch_destroy(v->batch);
	}
	for (int i = 0; i < v->n_fig; i++)
		figure_free(&v->fig[i]);
	figure_free(&v->live_fig);
	free(v->fig);
	free(v->spheres);
	free(v->cylinders);
	ctx_close(v->ctx);
	free(v);
}
