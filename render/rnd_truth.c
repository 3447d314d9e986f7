/* SPDX-License-Identifier: MIT */
/* rnd_truth: the ground-truth JSON written beside a render (DESIGN.md "Ground truth"). */
#include "render/render.h"

#include <math.h>
#include <stdio.h>

#include "common/json.h"

static void json_vec(FILE *fp, const double *v, int n, const char *fmt)
{
	fputc('[', fp);
	for (int i = 0; i < n; i++) {
		if (i)
			fputc(',', fp);
		/* JSON has no NaN or infinity; such a number means "unknown". */
		if (isfinite(v[i]))
			fprintf(fp, fmt, v[i] == 0 ? 0.0 : v[i]);
		else
			fputs("null", fp);
	}
	fputc(']', fp);
}

void rnd_truth_write_camera(void *fpv, const struct rnd_camera *cam)
{
	FILE *fp = fpv;
	fprintf(fp, "{\"model\":\"%s\",\"width\":%u,\"height\":%u,", rnd_projection_name(cam->proj),
		cam->width, cam->height);
	fputs("\"R\":", fp);
	json_vec(fp, cam->r, 9, "%.15g");
	fputs(",\"position\":", fp);
	json_vec(fp, cam->pos, 3, "%.15g");
	if (cam->proj == RND_PERSP)
		fprintf(fp, ",\"focal_px\":%.15g", cam->focal_px);
	else
		fprintf(fp, ",\"scale_px\":%.15g", cam->scale_px);
	fprintf(fp, ",\"principal_px\":[%.15g,%.15g],", cam->cx, cam->cy);
	fputs("\"world_to_camera\":\"x_cam = R (X - position); x right, y down, z forward\",", fp);
	if (cam->proj == RND_PERSP)
		fputs("\"projection\":\"u = cx + focal_px * x_cam.x / x_cam.z, "
		      "v = cy + focal_px * x_cam.y / x_cam.z\",",
		      fp);
	else
		fputs("\"projection\":\"u = cx + scale_px * x_cam.x, v = cy + scale_px * x_cam.y "
		      "(thesis eq 2.14)\",",
		      fp);
	fputs("\"pixels\":\"pixel centres at integer (u, v); (0, 0) is the top-left pixel's "
	      "centre, v grows down\"}",
	      fp);
}

void rnd_truth_begin(void *fpv, const struct rnd_truth_info *info, const struct mo_motion *m,
		     const struct rnd_body *body, const struct rnd_camera *cam)
{
	FILE *fp = fpv;
	fputs("{\n\"format\":\"mocap-render-truth\",\"version\":1,\n\"source\":", fp);
	json_write_string(fp, info->source);
	fputs(",\n\"video\":{\"file\":", fp);
	json_write_string(fp, info->video);
	fprintf(fp, ",\"width\":%u,\"height\":%u,\"fps_num\":%u,\"fps_den\":%u,\"color\":\"%s\"",
		cam->width, cam->height, info->fps_num, info->fps_den,
		info->color ? "420" : "mono");
	fprintf(fp, ",\"frame_time\":%.15g,\"frames\":%zu", info->frame_time, info->n_frames);
	fputs(",\"labels\":", fp);
	if (info->labels)
		json_write_string(fp, info->labels);
	else
		fputs("null", fp);
	fputs("},\n\"units\":\"BVH file units\",\n\"camera\":", fp);
	rnd_truth_write_camera(fp, cam);
	fputs(",\n\"render\":", fp);
	fputs(info->settings_json ? info->settings_json : "{}", fp);
	fputs(",\n\"joints\":[", fp);
	for (int j = 0; j < m->n_joints; j++) {
		const struct mo_joint *jt = &m->joints[j];

		fputs(j ? ",\n " : "\n ", fp);
		fputs("{\"name\":", fp);
		json_write_string(fp, jt->name);
		fprintf(fp, ",\"parent\":%d,\"end_site\":%s,\"offset\":", jt->parent,
			jt->end_site ? "true" : "false");
		json_vec(fp, jt->offset, 3, "%.9g");
		fputs(",\"channels\":[", fp);
		for (int k = 0; k < jt->n_channels; k++)
			fprintf(fp, "%s\"%s\"", k ? "," : "", mo_channel_name(jt->channels[k]));
		fputs("]}", fp);
	}
	fprintf(fp, "],\n\"stature\":%.9g,\n\"segments\":[", body->stature);
	for (int s = 0; s < body->n_segments; s++) {
		const struct rnd_segment *sg = &body->seg[s];

		fprintf(fp,
			"%s{\"label\":%d,\"joint\":%d,\"child\":%d,\"part\":\"%s\",\"radius\":%.9g,"
			"\"a\":",
			s ? ",\n " : "\n ", s + 1 < 255 ? s + 1 : 255, sg->joint, sg->child,
			sg->part, sg->radius);
		json_vec(fp, sg->a, 3, "%.9g");
		fputs(",\"b\":", fp);
		json_vec(fp, sg->b, 3, "%.9g");
		fputc('}', fp);
	}
	fputs("],\n\"frames\":[", fp);
}

void rnd_truth_frame(void *fpv, const struct mo_motion *m, const struct rnd_body *body,
		     const struct rnd_camera *cam, const struct mo_xform *world, size_t index,
		     size_t source_frame, double time_s, bool first)
{
	FILE *fp = fpv;
	const double *values = mo_frame(m, source_frame);

	fprintf(fp, "%s{\"index\":%zu,\"source_frame\":%zu,\"time\":%.9g,\n \"uv\":[",
		first ? "\n" : ",\n", index, source_frame, time_s);
	for (int j = 0; j < m->n_joints; j++) {
		double uv[2];

		if (j)
			fputc(',', fp);
		if (rnd_project(cam, world[j].t, uv, NULL))
			json_vec(fp, uv, 2, "%.4f");
		else
			fputs("null", fp);
	}
	fputs("],\n \"xyz\":[", fp);
	for (int j = 0; j < m->n_joints; j++) {
		if (j)
			fputc(',', fp);
		json_vec(fp, world[j].t, 3, "%.6g");
	}
	fputs("],\n \"visible\":[", fp);
	for (int j = 0; j < m->n_joints; j++)
		fprintf(fp, "%s%d", j ? "," : "", rnd_joint_visible(body, cam, world, j) ? 1 : 0);
	fputs("],\n \"channels\":", fp);
	json_vec(fp, values, m->n_channels, "%.6g");
	fputc('}', fp);
}

void rnd_truth_end(void *fpv)
{
	FILE *fp = fpv;

	fputs("\n]\n}\n", fp);
}
