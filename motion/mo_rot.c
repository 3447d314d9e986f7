/* SPDX-License-Identifier: MIT */
/* mo_rot: Euler angles, axis-angle, quaternions and the twist exponential map.
 *
 * Everything is closed-form and allocation-free so it can sit in per-frame paths. The
 * numerically delicate spots get their own care: Euler decomposition at gimbal lock,
 * rotation vectors near 0 and pi (through a Shepperd quaternion, never acos of the
 * trace), slerp of nearly equal quaternions (angle from atan2 of |a-b| and |a+b|), and
 * the twist exp/log near a zero rotation (Taylor series of the coefficients). */
#include "motion/rot.h"

#include <assert.h>
#include <math.h>
#include <string.h>
#include <strings.h>

static const char *const order_names[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};
static const int order_axes[6][3] = {
    {0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0},
};

int mo_rot_order_parse(const char *s)
{
	for (int o = 0; o < 6; o++)
		if (!strcasecmp(s, order_names[o]))
			return o;
	return -1;
}

const char *mo_rot_order_name(enum mo_rot_order order)
{
	return (unsigned)order < 6 ? order_names[order] : "?";
}

int mo_rot_order_axis(enum mo_rot_order order, int i)
{
	assert((unsigned)order < 6 && (unsigned)i < 3);
	return order_axes[order][i];
}

int mo_rot_order_from_axes(int a0, int a1, int a2)
{
	for (int o = 0; o < 6; o++)
		if (order_axes[o][0] == a0 && order_axes[o][1] == a1 && order_axes[o][2] == a2)
			return o;
	return -1;
}

void mo_mat_identity(double r[9])
{
	static const double id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

	memcpy(r, id, sizeof(id));
}

void mo_mat_mul(const double a[9], const double b[9], double out[9])
{
	double o[9];

	for (int i = 0; i < 3; i++)
		for (int j = 0; j < 3; j++)
			o[3 * i + j] =
			    a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
	memcpy(out, o, sizeof(o));
}

void mo_mat_transpose(const double a[9], double out[9])
{
	double o[9] = {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};

	memcpy(out, o, sizeof(o));
}

void mo_mat_vec(const double r[9], const double v[3], double out[3])
{
	double o[3] = {
	    r[0] * v[0] + r[1] * v[1] + r[2] * v[2],
	    r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
	    r[6] * v[0] + r[7] * v[1] + r[8] * v[2],
	};

	memcpy(out, o, sizeof(o));
}

void mo_rot_axis(int axis, double angle, double r[9])
{
	double c = cos(angle), s = sin(angle);
	/* The two axes other than `axis`, in cyclic order, span the plane that turns. */
	int p = (axis + 1) % 3, q = (axis + 2) % 3;

	memset(r, 0, 9 * sizeof(double));
	r[3 * axis + axis] = 1;
	r[3 * p + p] = c;
	r[3 * p + q] = -s;
	r[3 * q + p] = s;
	r[3 * q + q] = c;
}

void mo_euler_to_mat(enum mo_rot_order order, const double angles[3], double r[9])
{
	double e[9];

	mo_rot_axis(order_axes[order][0], angles[0], r);
	for (int i = 1; i < 3; i++) {
		mo_rot_axis(order_axes[order][i], angles[i], e);
		mo_mat_mul(r, e, r);
	}
}

/* Angle of r with near[0..2] in mind: the 2*pi shift of x closest to ref. */
static double unwrap_to(double x, double ref)
{
	return x + 2 * M_PI * round((ref - x) / (2 * M_PI));
}

/* With the first angle fixed, M = R_i(a)^T R = R_j(b) R_k(c) holds b and c exactly: the
 * j-th row of R_j(b) R_k(c) is the j-th row of R_k(c), and its k-th column is the k-th
 * column of R_j(b). This needs no division by cos(b), so it is exact at gimbal lock. */
static void rest_from_first(int i, int j, int k, const double r[9], double a, double *b, double *c)
{
	double ri[9], m[9];
	int p, q;

	mo_rot_axis(i, -a, ri);
	mo_mat_mul(ri, r, m);
	p = (k + 1) % 3; /* R_k(c) turns the plane (p, q) */
	q = (k + 2) % 3;
	if (j == p)
		*c = atan2(-m[3 * j + q], m[3 * j + p]);
	else
		*c = atan2(m[3 * j + p], m[3 * j + q]);
	p = (j + 1) % 3; /* R_j(b) turns the plane (p, q) */
	q = (j + 2) % 3;
	if (k == p)
		*b = atan2(m[3 * q + k], m[3 * p + k]);
	else
		*b = atan2(-m[3 * p + k], m[3 * q + k]);
}

void mo_mat_to_euler(enum mo_rot_order order, const double r[9], const double *near,
		     double angles[3])
{
	int i = order_axes[order][0], j = order_axes[order][1], k = order_axes[order][2];
	/* s = +1 when (i, j, k) is a cyclic permutation of (0, 1, 2). */
	double s = (j == (i + 1) % 3) ? 1.0 : -1.0;
	double cb = hypot(r[3 * i + i], r[3 * i + j]);
	double a, b, c;

	/* cos(b) below 1e-12 leaves a as the atan2 of rounding noise: only a -+ c is
	 * defined (gimbal lock), so a is chosen and c takes the rest. */
	if (cb < 1e-12)
		a = near ? near[0] : 0.0;
	else
		a = atan2(-s * r[3 * j + k], r[3 * k + k]);
	/* b and c from R_i(a)^T R rather than from their own atan2 formulas: near gimbal
	 * lock a carries an error of ~1e-16/cos(b), and taking b, c from what is left after
	 * removing that a makes the product reproduce r to rounding anyway. */
	rest_from_first(i, j, k, r, a, &b, &c);
	if (near && cb >= 1e-12) {
		/* The other solution is (a + pi, pi - b, c + pi); take whichever, after its
		 * 2*pi shifts, lies closest to near. */
		double x[3] = {unwrap_to(a, near[0]), unwrap_to(b, near[1]), unwrap_to(c, near[2])};
		double y[3] = {unwrap_to(a + M_PI, near[0]), unwrap_to(M_PI - b, near[1]),
			       unwrap_to(c + M_PI, near[2])};
		double dx = 0, dy = 0;

		for (int n = 0; n < 3; n++) {
			dx += fabs(x[n] - near[n]);
			dy += fabs(y[n] - near[n]);
		}
		memcpy(angles, dy < dx ? y : x, sizeof(x));
		return;
	}
	if (near) {
		b = unwrap_to(b, near[1]);
		c = unwrap_to(c, near[2]);
	}
	angles[0] = a;
	angles[1] = b;
	angles[2] = c;
}

/* Skew-symmetric matrix of w: hat(w) x = w x x. */
static void hat(const double w[3], double m[9])
{
	m[0] = 0;
	m[1] = -w[2];
	m[2] = w[1];
	m[3] = w[2];
	m[4] = 0;
	m[5] = -w[0];
	m[6] = -w[1];
	m[7] = w[0];
	m[8] = 0;
}

/* R = I + A hat(w) + B hat(w)^2, the shape of Rodrigues' formula and of its relatives. */
static void rodrigues_like(const double w[3], double A, double B, double r[9])
{
	double h[9], h2[9];

	hat(w, h);
	mo_mat_mul(h, h, h2);
	for (int n = 0; n < 9; n++)
		r[n] = A * h[n] + B * h2[n];
	r[0] += 1;
	r[4] += 1;
	r[8] += 1;
}

void mo_rotvec_to_mat(const double rotvec[3], double r[9])
{
	double th2 = rotvec[0] * rotvec[0] + rotvec[1] * rotvec[1] + rotvec[2] * rotvec[2];
	double th = sqrt(th2);
	double A, B;

	/* sin(t)/t and (1-cos t)/t^2 by series below 1e-4: the next terms are < 1e-17. */
	if (th < 1e-4) {
		A = 1 - th2 / 6;
		B = 0.5 - th2 / 24;
	} else {
		A = sin(th) / th;
		B = 2 * sin(th / 2) * sin(th / 2) / th2; /* 1 - cos th without cancellation */
	}
	rodrigues_like(rotvec, A, B, r);
}

void mo_axis_angle_to_mat(const double axis[3], double angle, double r[9])
{
	double n = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
	double v[3] = {0, 0, 0};

	if (n > 0)
		for (int i = 0; i < 3; i++)
			v[i] = axis[i] / n * angle;
	mo_rotvec_to_mat(v, r);
}

void mo_quat_from_mat(const double r[9], double q[4])
{
	double tr = r[0] + r[4] + r[8];
	double n;

	/* Shepperd: divide by the largest of 4w^2, 4x^2, 4y^2, 4z^2 so nothing cancels. */
	if (tr >= r[0] && tr >= r[4] && tr >= r[8]) {
		double t = sqrt(1 + tr) * 2;
		q[0] = t / 4;
		q[1] = (r[7] - r[5]) / t;
		q[2] = (r[2] - r[6]) / t;
		q[3] = (r[3] - r[1]) / t;
	} else if (r[0] >= r[4] && r[0] >= r[8]) {
		double t = sqrt(1 + r[0] - r[4] - r[8]) * 2;
		q[0] = (r[7] - r[5]) / t;
		q[1] = t / 4;
		q[2] = (r[1] + r[3]) / t;
		q[3] = (r[2] + r[6]) / t;
	} else if (r[4] >= r[8]) {
		double t = sqrt(1 + r[4] - r[0] - r[8]) * 2;
		q[0] = (r[2] - r[6]) / t;
		q[1] = (r[1] + r[3]) / t;
		q[2] = t / 4;
		q[3] = (r[5] + r[7]) / t;
	} else {
		double t = sqrt(1 + r[8] - r[0] - r[4]) * 2;
		q[0] = (r[3] - r[1]) / t;
		q[1] = (r[2] + r[6]) / t;
		q[2] = (r[5] + r[7]) / t;
		q[3] = t / 4;
	}
	n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
	if (q[0] < 0)
		n = -n;
	for (int i = 0; i < 4; i++)
		q[i] /= n;
}

void mo_quat_to_mat(const double q[4], double r[9])
{
	double w = q[0], x = q[1], y = q[2], z = q[3];
	double n2 = w * w + x * x + y * y + z * z;
	/* 2/|q|^2 rather than 2, so a slightly denormalized q still gives a rotation. */
	double s = n2 > 0 ? 2 / n2 : 0;

	r[0] = 1 - s * (y * y + z * z);
	r[1] = s * (x * y - w * z);
	r[2] = s * (x * z + w * y);
	r[3] = s * (x * y + w * z);
	r[4] = 1 - s * (x * x + z * z);
	r[5] = s * (y * z - w * x);
	r[6] = s * (x * z - w * y);
	r[7] = s * (y * z + w * x);
	r[8] = 1 - s * (x * x + y * y);
}

void mo_quat_slerp(const double a[4], const double b[4], double t, double out[4])
{
	double bb[4], d = 0, sum2 = 0, diff2 = 0, th, st, wa, wb, n = 0;

	for (int i = 0; i < 4; i++)
		d += a[i] * b[i];
	/* q and -q are the same rotation; the shorter arc goes to the one on a's side. */
	for (int i = 0; i < 4; i++) {
		bb[i] = d < 0 ? -b[i] : b[i];
		sum2 += (a[i] + bb[i]) * (a[i] + bb[i]);
		diff2 += (a[i] - bb[i]) * (a[i] - bb[i]);
	}
	/* Half the angle between a and bb, accurate at every size (acos(d) is not near 1). */
	th = 2 * atan2(sqrt(diff2), sqrt(sum2));
	st = sin(th);
	if (st < 1e-12) {
		wa = 1 - t;
		wb = t;
	} else {
		wa = sin((1 - t) * th) / st;
		wb = sin(t * th) / st;
	}
	for (int i = 0; i < 4; i++) {
		out[i] = wa * a[i] + wb * bb[i];
		n += out[i] * out[i];
	}
	n = sqrt(n);
	for (int i = 0; i < 4; i++)
		out[i] /= n;
}

void mo_mat_to_rotvec(const double r[9], double rotvec[3])
{
	double q[4], s, th, k;

	mo_quat_from_mat(r, q); /* w >= 0, so the angle is in [0, pi] */
	s = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
	th = 2 * atan2(s, q[0]);
	/* rotvec = (x, y, z) * th / s; th/s -> 2/w as s -> 0 (w -> 1 there). */
	k = s < 1e-8 ? 2 / q[0] : th / s;
	for (int i = 0; i < 3; i++)
		rotvec[i] = q[i + 1] * k;
}

/* The rotation and translation parts of exp of the twist (v, w) (theta folded in):
 * R = I + A W + B W^2, t = (I + B W + C W^2) v with W = hat(w), th = |w|,
 * A = sin th / th, B = (1 - cos th) / th^2, C = (th - sin th) / th^3. For a unit w this
 * equals Murray-Li-Sastry 2.36, t = (I - R)(w x v) + w w^T v th; it also covers any
 * length of w, and w = 0 (t = v). */
void mo_twist_exp(const double xi[6], double theta, double r[9], double t[3])
{
	double v[3] = {xi[0] * theta, xi[1] * theta, xi[2] * theta};
	double w[3] = {xi[3] * theta, xi[4] * theta, xi[5] * theta};
	double th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
	double th = sqrt(th2);
	double A, B, C, V[9];

	/* Series below 1e-4 rad: the dropped terms are below 1e-17 relative. */
	if (th < 1e-4) {
		A = 1 - th2 / 6;
		B = 0.5 - th2 / 24;
		C = 1.0 / 6 - th2 / 120;
	} else {
		A = sin(th) / th;
		B = 2 * sin(th / 2) * sin(th / 2) / th2;
		C = (th - sin(th)) / (th2 * th);
	}
	rodrigues_like(w, A, B, r);
	rodrigues_like(w, B, C, V);
	mo_mat_vec(V, v, t);
}

void mo_twist_log(const double r[9], const double t[3], double xi[6])
{
	double w[3], Vinv[9], th2, th, D;

	mo_mat_to_rotvec(r, w);
	th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
	th = sqrt(th2);
	/* V^-1 = I - W/2 + D W^2 with D = (1 - th sin th / (2 (1 - cos th))) / th^2,
	 * written with half angles (th sin th / (2 (1 - cos th)) = (th/2) cot(th/2)) so it
	 * stays finite up to th = pi; D -> 1/12 + th^2/720 as th -> 0. */
	if (th < 1e-4)
		D = 1.0 / 12 + th2 / 720;
	else
		D = (1 - (th / 2) * cos(th / 2) / sin(th / 2)) / th2;
	rodrigues_like(w, -0.5, D, Vinv);
	mo_mat_vec(Vinv, t, xi);
	xi[3] = w[0];
	xi[4] = w[1];
	xi[5] = w[2];
}
