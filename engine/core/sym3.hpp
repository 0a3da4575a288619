#pragma once
// Symmetric 3x3 blocks stored as (xx, xy, xz, yy, yz, zz): products and the inverse, for the
// block preconditioners of the implicit lubrication solves.
namespace grains::sym3 {

// y = B x.
inline void mul(const double* m, const double* x, double* y) {
  y[0] = m[0] * x[0] + m[1] * x[1] + m[2] * x[2];
  y[1] = m[1] * x[0] + m[3] * x[1] + m[4] * x[2];
  y[2] = m[2] * x[0] + m[4] * x[1] + m[5] * x[2];
}

// d := d^-1 for a symmetric positive definite block (by cofactors).
inline void invert(double* d) {
  const double a = d[0], b = d[1], c = d[2], e = d[3], f = d[4], g = d[5];
  const double c00 = e * g - f * f, c01 = c * f - b * g, c02 = b * f - c * e;
  const double c11 = a * g - c * c, c12 = b * c - a * f, c22 = a * e - b * b;
  const double inv_det = 1.0 / (a * c00 + b * c01 + c * c02);
  d[0] = c00 * inv_det;
  d[1] = c01 * inv_det;
  d[2] = c02 * inv_det;
  d[3] = c11 * inv_det;
  d[4] = c12 * inv_det;
  d[5] = c22 * inv_det;
}

// d += s (I - n n^T).
inline void add_transverse(double* d, double s, double nx, double ny, double nz) {
  d[0] += s * (1 - nx * nx);
  d[1] -= s * nx * ny;
  d[2] -= s * nx * nz;
  d[3] += s * (1 - ny * ny);
  d[4] -= s * ny * nz;
  d[5] += s * (1 - nz * nz);
}

}  // namespace grains::sym3
