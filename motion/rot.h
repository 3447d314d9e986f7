/* SPDX-License-Identifier: MIT */
/* rot: rotations and rigid motions for kinematics, tracking and synthesis.
 *
 * Matrices are row-major 3x3 (double r[9]); a point maps as x' = R x. Angles here are in
 * radians (BVH values are degrees; convert at the BVH boundary). An Euler order names
 * the axes in the order they are listed and applied as BVH does: order ZXY with angles
 * (a, b, c) means R = Rz(a) * Rx(b) * Ry(c). Quaternions are (w, x, y, z). A twist is
 * xi = (v, w) in R^6 (thesis eq 2.10-2.12): w the axis, v = -w x q for an axis through q. */
#pragma once
#include <stdbool.h>

enum mo_rot_order {
	MO_ORDER_XYZ, MO_ORDER_XZY, MO_ORDER_YXZ,
	MO_ORDER_YZX, MO_ORDER_ZXY, MO_ORDER_ZYX,
};

/* "XYZ".."ZYX" (case-insensitive) -> order, or -1. */
int mo_rot_order_parse(const char *s);
const char *mo_rot_order_name(enum mo_rot_order order);
/* The axis (0 = X, 1 = Y, 2 = Z) applied i-th (0..2) in an order. */
int mo_rot_order_axis(enum mo_rot_order order, int i);
/* The order with these three distinct axes, or -1. */
int mo_rot_order_from_axes(int a0, int a1, int a2);

/* Elementary rotation about axis 0/1/2. */
void mo_rot_axis(int axis, double angle, double r[9]);
void mo_euler_to_mat(enum mo_rot_order order, const double angles[3], double r[9]);
/* Decomposes r (orthonormal) into angles of the order. With near != NULL the solution
 * of the two (and its 2*pi shifts) closest to near is returned, so a curve stays
 * continuous and unwrapped; otherwise the principal one (middle angle in [-pi/2, pi/2]).
 * At gimbal lock the first angle is taken from near (or 0) and the last absorbs the rest. */
void mo_mat_to_euler(enum mo_rot_order order, const double r[9], const double *near,
		     double angles[3]);

void mo_mat_mul(const double a[9], const double b[9], double out[9]);      /* out may alias */
void mo_mat_transpose(const double a[9], double out[9]);
void mo_mat_vec(const double r[9], const double v[3], double out[3]);
void mo_mat_identity(double r[9]);

/* Axis-angle: axis need not be unit (it is normalized; a zero axis gives identity). */
void mo_axis_angle_to_mat(const double axis[3], double angle, double r[9]);
/* Rotation vector (axis * angle, angle in [0, pi]) of r. Stable near 0 and pi. */
void mo_mat_to_rotvec(const double r[9], double rotvec[3]);
void mo_rotvec_to_mat(const double rotvec[3], double r[9]);

void mo_quat_from_mat(const double r[9], double q[4]);   /* w >= 0 */
void mo_quat_to_mat(const double q[4], double r[9]);
/* Shortest-arc slerp between unit quaternions, t in [0, 1]. */
void mo_quat_slerp(const double a[4], const double b[4], double t, double out[4]);

/* Exponential map of a twist: exp(xi^ theta) as rotation r and translation t
 * (thesis eq 2.12, Murray-Li-Sastry 2.36). xi = (v[0..2], w[3..5]). w may be zero
 * (pure translation) or any length. */
void mo_twist_exp(const double xi[6], double theta, double r[9], double t[3]);
/* Inverse of mo_twist_exp with theta = 1: the twist xi with exp(xi^) = (r, t), rotation
 * angle in [0, pi]. */
void mo_twist_log(const double r[9], const double t[3], double xi[6]);
