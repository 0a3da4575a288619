#pragma once
// Orthorhombic periodic box with Lees-Edwards shear boundaries in y (flow x, gradient y,
// vorticity z). Positions live in [0,Lx) x [0,Ly) x [0,Lz). The image of a particle one box
// up in y is shifted by +offset in x and moves faster by +shear_rate*Ly in x, so that the
// imposed flow is u = (shear_rate * y, 0, 0) with the bottom layer at rest.
#include <cmath>

#include "core/vec3.hpp"

namespace grains {

struct LeesEdwardsBox {
  double lx = 1, ly = 1, lz = 1;
  double offset = 0;      // x shift of the image above, in [0, lx)
  double shear_rate = 0;  // true shear rate dv_x/dy

  double volume() const { return lx * ly * lz; }
  double velocity_jump() const { return shear_rate * ly; }

  // Minimum image of d = x_i - x_j, and the matching correction of v_i - v_j:
  // when j is taken from the image above (below), dv_x loses (gains) shear_rate*ly.
  Vec3 minimum_image(Vec3 d, double& dvx_shift) const {
    dvx_shift = 0;
    if (d.y > 0.5 * ly) {
      d.y -= ly;
      d.x -= offset;
      dvx_shift = -velocity_jump();
    } else if (d.y < -0.5 * ly) {
      d.y += ly;
      d.x += offset;
      dvx_shift = velocity_jump();
    }
    d.x -= lx * std::nearbyint(d.x / lx);
    d.z -= lz * std::nearbyint(d.z / lz);
    return d;
  }

  // Brings a particle back into the primary box. Crossing y carries the Lees-Edwards shift
  // of position and velocity: leaving through the top, it re-enters at the bottom with
  // x - offset and v_x - shear_rate*ly (and the reverse through the bottom).
  void wrap(double& x, double& y, double& z, double& vx) const {
    const double k = std::floor(y / ly);  // images crossed: +1 through the top, -1 the bottom
    if (k != 0) {
      y -= k * ly;
      x -= k * offset;
      vx -= k * velocity_jump();
      if (y >= ly) y = std::nextafter(ly, 0.0);  // round-off: stay in [0, ly)
    }
    x -= lx * std::floor(x / lx);
    z -= lz * std::floor(z / lz);
    // floor can leave x == lx for tiny negative inputs; keep the half-open interval.
    if (x >= lx) x = 0;
    if (z >= lz) z = 0;
  }

  // Advances the offset by the shear over dt (the true shear rate times ly, mod lx).
  void advance(double dt) {
    offset += shear_rate * ly * dt;
    offset -= lx * std::floor(offset / lx);
  }
};

}  // namespace grains
