#pragma once
// The log-order lubrication terms of two spheres (MODEL.md §4, optional): the next terms after
// the squeeze term of Jeffrey & Onishi's near-field resistance functions (J. Fluid Mech. 139,
// 261 (1984); Jeffrey, Phys. Fluids A 4, 16 (1992)), all proportional to L = ln(1/xi), with
// xi = 2 h / (r_i + r_j) the gap scaled as Jeffrey & Onishi scale it (so that the squeeze term
// 6 pi eta r_i g1 / xi is the kappa / h of MODEL.md §4), lambda = r_j / r_i:
//   normal (X^A_11):         6 pi eta r_i   g2_XA(lambda) L               on n n . (u_j - u_i)
//   tangential (Y^A_11):     6 pi eta r_i   g2_YA(lambda) L               on (I - n n) . (u_j - u_i)
//   translation-rotation:    4 pi eta r_i^2 g2_YB(lambda) L  (Y^B_11), 4 pi eta r_j^2 g2_YB(1/lambda) L (Y^B_21)
//   rotation (Y^C_11, 12):   8 pi eta r_i^3 g2_YC(lambda) L, pi eta (r_i + r_j)^3 g4_YC(lambda) L
// with g2_XA = lambda (1 + 7 lambda + lambda^2) / (5 (1 + lambda)^3), g2_YA = 4 lambda (2 + lambda
// + 2 lambda^2) / (15 (1 + lambda)^3), g2_YB = -lambda (4 + lambda) / (5 (1 + lambda)^2),
// g2_YC = 2 lambda / (5 (1 + lambda)), g4_YC = 4 lambda^2 / (5 (1 + lambda)^4). The rotation about
// the line of centres (X^C) has no singular term and is left out.
//
// Written with our pair convention, n the unit vector from j to i (n = (x_i - x_j) / |x_i - x_j|)
// and U = u_i - u_j (with the Lees-Edwards velocity of j's image), the forces and torques are
//   F_i = -Y (I - n n) U - b_i (w_i x n) - b_j (w_j x n),        F_j = -F_i,
//   T_i = b_i (U x n) - c_ii (I - n n) w_i - c_ij (I - n n) w_j,
//   T_j = b_j (U x n) - c_jj (I - n n) w_j - c_ij (I - n n) w_i,
// with Y = 6 pi eta r_i g2_YA L, b_i = 4 pi eta r_i^2 g2_YB(lambda) L, b_j = 4 pi eta r_j^2
// g2_YB(1/lambda) L (both negative), c_ii = 8 pi eta r_i^3 g2_YC(lambda) L, c_jj the same with i
// and j exchanged, c_ij = pi eta (r_i + r_j)^3 g4_YC(lambda) L. For equal spheres F_i is
// -(pi eta a L) times the relative slip of the surfaces in the gap, U_t - a (w_i + w_j) x n, the
// classical result; a sphere next to a wall (lambda -> infinity) has Goldman, Cox & Brenner's
// (8/15) ln, (2/15) ln and (2/5) ln (tests/test_lubrication.cpp). The pair's 12 x 12 resistance
// matrix is symmetric positive semi-definite, the forces conserve momentum, and the torques
// conserve angular momentum for spheres at contact distance (tested).
#include <cmath>
#include <numbers>

#include "core/vec3.hpp"

namespace grains {

struct LogOrderCoefficients {
  double normal = 0;  // added to the squeeze coefficient kappa / h on n n
  double y = 0;       // Y on (I - n n) U
  double b_i = 0, b_j = 0;
  double c_ii = 0, c_jj = 0, c_ij = 0;
};

namespace log_order {
inline double g2_xa(double l) { return l * (1 + 7 * l + l * l) / (5 * (1 + l) * (1 + l) * (1 + l)); }
inline double g2_ya(double l) { return 4 * l * (2 + l + 2 * l * l) / (15 * (1 + l) * (1 + l) * (1 + l)); }
inline double g2_yb(double l) { return -l * (4 + l) / (5 * (1 + l) * (1 + l)); }
inline double g2_yc(double l) { return 2 * l / (5 * (1 + l)); }
inline double g4_yc(double l) { return 4 * l * l / (5 * (1 + l) * (1 + l) * (1 + l) * (1 + l)); }
}  // namespace log_order

// The coefficients for radii ri, rj at the (already regularised) gap h.
inline LogOrderCoefficients log_order_coefficients(double eta, double ri, double rj, double h) {
  using namespace log_order;
  const double pi = std::numbers::pi;
  const double l = rj / ri, L = std::log((ri + rj) / (2.0 * h));
  LogOrderCoefficients c;
  c.normal = 6 * pi * eta * ri * g2_xa(l) * L;
  c.y = 6 * pi * eta * ri * g2_ya(l) * L;
  c.b_i = 4 * pi * eta * ri * ri * g2_yb(l) * L;
  c.b_j = 4 * pi * eta * rj * rj * g2_yb(1 / l) * L;
  c.c_ii = 8 * pi * eta * ri * ri * ri * g2_yc(l) * L;
  c.c_jj = 8 * pi * eta * rj * rj * rj * g2_yc(1 / l) * L;
  const double s = ri + rj;
  c.c_ij = pi * eta * s * s * s * g4_yc(l) * L;
  return c;
}

struct LogOrderForces {
  Vec3 f_i, t_i, t_j;  // F_j = -f_i
};

// The tangential and rotational forces of the header's formulas (the normal log term acts
// through the squeeze coefficient instead).
inline LogOrderForces log_order_forces(const LogOrderCoefficients& c, const Vec3& n, const Vec3& u, const Vec3& wi,
                                       const Vec3& wj) {
  const Vec3 ut = u - dot(n, u) * n;
  const Vec3 wit = wi - dot(n, wi) * n, wjt = wj - dot(n, wj) * n;
  const Vec3 un = cross(u, n);
  LogOrderForces f;
  f.f_i = -c.y * ut - c.b_i * cross(wi, n) - c.b_j * cross(wj, n);
  f.t_i = c.b_i * un - c.c_ii * wit - c.c_ij * wjt;
  f.t_j = c.b_j * un - c.c_jj * wjt - c.c_ij * wit;
  return f;
}

}  // namespace grains
