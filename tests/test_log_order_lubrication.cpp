// The log-order lubrication terms (MODEL.md §4, optional; engine/lubrication/log_order_terms.hpp):
// against the published limits (equal spheres: the force resists the relative slip of the
// surfaces; a sphere next to a wall: Goldman, Cox & Brenner's coefficients), the structure any
// pair resistance must have (symmetric, positive semi-definite, momentum and angular momentum
// conserved, no force on a rigidly rotating pair), and the integration of the two-sphere
// problem at a fixed gap against its exact solution v(t) = exp(-M^-1 R t) v(0), with the
// implicit scheme at the dry time step and the explicit one below its limit.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>

#include "core/random.hpp"
#include "lubrication/tangential_lubrication.hpp"
#include "scene/scene.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {
constexpr double kPi = std::numbers::pi;

Vec3 random_unit(Random& rng) {
  while (true) {
    const Vec3 v{2 * rng.uniform() - 1, 2 * rng.uniform() - 1, 2 * rng.uniform() - 1};
    const double r = norm(v);
    if (r > 0.1 && r < 1) return (1.0 / r) * v;
  }
}

Eigen::Matrix<double, 12, 12> resistance(const LogOrderCoefficients& c, const Vec3& n) { return pair_resistance(c, n); }
}  // namespace

TEST(LogOrderLubrication, PairResistanceIsSymmetricPositiveSemiDefinite) {
  Random rng(3);
  for (auto [ri, rj] : {std::pair{1.0, 1.0}, {1.0, 1.4}, {1.4, 1.0}, {1.4, 1.4}, {1.0, 10.0}}) {
    for (double h : {1e-3, 1e-2, 0.05}) {
      const auto c = log_order_coefficients(1.0, ri, rj, h);
      const auto r = resistance(c, random_unit(rng));
      EXPECT_LT((r - r.transpose()).cwiseAbs().maxCoeff(), 1e-12 * r.cwiseAbs().maxCoeff());
      const auto ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>>(0.5 * (r + r.transpose())).eigenvalues();
      EXPECT_GT(ev.minCoeff(), -1e-12 * ev.maxCoeff()) << ri << " " << rj << " " << h;
      EXPECT_GT(ev.maxCoeff(), 0);
    }
  }
}

TEST(LogOrderLubrication, ConservesAngularMomentumAtContactAndIgnoresRigidRotation) {
  Random rng(5);
  for (auto [ri, rj] : {std::pair{1.0, 1.0}, {1.0, 1.4}, {1.4, 1.0}}) {
    const auto c = log_order_coefficients(1.0, ri, rj, 1e-3);
    const Vec3 n = random_unit(rng);
    const Vec3 xi = (ri + rj) * n, xj{0, 0, 0};  // x_i - x_j = (r_i + r_j) n
    auto rnd = [&] { return Vec3{rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5}; };
    const Vec3 ui = rnd(), uj = rnd(), wi = rnd(), wj = rnd();
    const LogOrderForces f = log_order_forces(c, n, ui - uj, wi, wj);
    // Total torque about the origin: T_i + T_j + x_i x F_i + x_j x F_j, F_j = -F_i.
    const Vec3 total = f.t_i + f.t_j + cross(xi, f.f_i) - cross(xj, f.f_i);
    EXPECT_LT(norm(total), 1e-12 * (norm(f.t_i) + norm(f.t_j))) << ri << " " << rj;
    // The pair turning as one rigid body with the fluid at rest relative to it.
    const Vec3 w = rnd();
    const LogOrderForces g = log_order_forces(c, n, cross(w, xi) - cross(w, xj), w, w);
    const double scale = c.y * norm(w);
    EXPECT_LT(norm(g.f_i), 1e-12 * scale);
    EXPECT_LT(norm(g.t_i), 1e-12 * scale * ri);
    EXPECT_LT(norm(g.t_j), 1e-12 * scale * rj);
  }
}

TEST(LogOrderLubrication, EqualSpheresResistTheRelativeSlipOfTheirSurfaces) {
  // F_i = -pi eta a L (U_t - a (w_i + w_j) x n), L = ln(a / h): the classical equal-sphere result
  // (Y^A_11 = L / 6, Y^B_11 = -L / 4), and the normal log term 9/40 L of X^A_11.
  Random rng(7);
  const double a = 1.3, eta = 0.7, h = 2e-3;
  const auto c = log_order_coefficients(eta, a, a, h);
  const double l = std::log(a / h);
  EXPECT_NEAR(c.normal, 6 * kPi * eta * a * 9.0 / 40.0 * l, 1e-12 * c.normal);
  const Vec3 n = random_unit(rng);
  const Vec3 u{0.3, -0.2, 0.5}, wi{0.1, 0.4, -0.3}, wj{-0.2, 0.1, 0.6};
  const Vec3 slip = u - dot(n, u) * n - a * cross(wi + wj, n);
  const Vec3 expected = -(kPi * eta * a * l) * slip;
  const Vec3 got = log_order_forces(c, n, u, wi, wj).f_i;
  EXPECT_LT(norm(got - expected), 1e-12 * norm(expected));
}

TEST(LogOrderLubrication, SphereNextToAWallHasGoldmanCoxBrennerCoefficients) {
  // lambda = r_j / r_i -> infinity: a sphere of radius a translating parallel to a plane feels
  // -6 pi eta a (8/15) ln U, rotating -8 pi eta a^3 (2/5) ln as torque and 6 pi eta a^2 (2/15) ln
  // as force (Goldman, Cox & Brenner, Chem. Eng. Sci. 22, 637 (1967)); approaching it, the
  // squeeze force's log correction is (1/5) ln (Cox & Brenner 1967). Per unit L.
  const double a = 1.0, eta = 1.0, h = 1e-3, big = 1e8;
  const auto c = log_order_coefficients(eta, a, big, h);
  const double l = std::log((a + big) / (2 * h));
  EXPECT_NEAR(c.y / (6 * kPi * eta * a * l), 8.0 / 15.0, 1e-6);
  EXPECT_NEAR(-c.b_i / (6 * kPi * eta * a * a * l), 2.0 / 15.0, 1e-6);
  EXPECT_NEAR(c.c_ii / (8 * kPi * eta * a * a * a * l), 2.0 / 5.0, 1e-6);
  EXPECT_NEAR(c.normal / (6 * kPi * eta * a * l), 1.0 / 5.0, 1e-6);
}

namespace {
// Two spheres (radii 1, 1.4) at a fixed gap, random velocities and spins, no other forces,
// positions held fixed: a linear problem M dx/dt = -R x - b whose exact solution the test
// computes from the eigen-decomposition of M^-1/2 R M^-1/2.
struct TwoSpheres {
  ParticleState p;
  LeesEdwardsBox box{40, 40, 40, 0, 0};
  NeighborList list;
  TwoSpheres() {
    const double gap = 0.01;
    const Vec3 n = Vec3{0.6, 0.48, 0.64};  // unit
    add_particle(p, 20, 20, 20, 1.0);
    add_particle(p, 20 + 2.4 * n.x + gap * n.x, 20 + 2.4 * n.y + gap * n.y, 20 + 2.4 * n.z + gap * n.z, 1.4);
    const double v0[12] = {0.3, -0.1, 0.2, -0.2, 0.05, 0.1, 0.4, -0.3, 0.2, -0.1, 0.25, 0.3};
    for (int k = 0; k < 2; ++k) {
      Body& b = p.body[k];
      b.vx = v0[3 * k];
      b.vy = v0[3 * k + 1];
      b.vz = v0[3 * k + 2];
      b.wx = v0[6 + 3 * k];
      b.wy = v0[6 + 3 * k + 1];
      b.wz = v0[6 + 3 * k + 2];
    }
    list.skin = 0.3;
    list.sort_particles = false;
    list.build(p, box, 1);
  }
  Eigen::Matrix<double, 12, 1> state() const {
    Eigen::Matrix<double, 12, 1> x;
    for (int k = 0; k < 2; ++k) {
      const Body& b = p.body[k];
      x.segment<3>(3 * k) << b.vx, b.vy, b.vz;
      x.segment<3>(6 + 3 * k) << b.wx, b.wy, b.wz;
    }
    return x;
  }
  // exp(-M^-1 R t) x0 for the tangential and rotational terms of this pair (the only ones the
  // tangential class applies; the normal terms are the squeeze solver's).
  Eigen::Matrix<double, 12, 1> exact(const Eigen::Matrix<double, 12, 1>& x0, double t, double eta) const {
    const Body& a = p.body[0];
    const Body& b = p.body[1];
    const Vec3 d{a.x - b.x, a.y - b.y, a.z - b.z};
    const double dist = norm(d);
    const auto c = log_order_coefficients(eta, a.radius, b.radius, dist - a.radius - b.radius);
    const auto r = resistance(c, (1.0 / dist) * d);
    Eigen::Matrix<double, 12, 1> s;
    for (int k = 0; k < 12; ++k) {
      const Body& q = p.body[(k % 6) / 3];
      s(k) = k < 6 ? std::sqrt(q.inv_mass) : std::sqrt(q.inv_inertia);
    }
    const Eigen::Matrix<double, 12, 12> sym = s.asDiagonal() * r * s.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> es(0.5 * (sym + sym.transpose()));
    const Eigen::Matrix<double, 12, 1> decay = (-t * es.eigenvalues().array()).exp().matrix();
    const Eigen::Matrix<double, 12, 1> y = s.cwiseInverse().asDiagonal() * x0;
    return s.asDiagonal() * (es.eigenvectors() * (decay.asDiagonal() * (es.eigenvectors().transpose() * y)));
  }
};
}  // namespace

TEST(LogOrderLubrication, TwoSpheresAtAFixedGapFollowTheExactSolutionWithBothSchemes) {
  const double eta = 0.2, t_end = 3.0;
  LubricationParams lp;
  lp.viscosity = eta;
  lp.log_terms = true;
  lp.tolerance = 1e-12;
  {
    // Implicit at the dry time step: backward Euler, first order, so the error is O(dt * rate).
    TwoSpheres s;
    const auto x0 = s.state();
    TangentialLubrication lub(lp);
    LubricationStepStats stats;
    const double dt = 0.01;
    const int steps = static_cast<int>(std::lround(t_end / dt));
    for (int k = 0; k < steps; ++k) lub.implicit_update(s.p, s.box, s.list, dt, false, stats);
    const auto exact = s.exact(x0, t_end, eta);
    EXPECT_LT((s.state() - exact).norm(), 0.01 * (x0 - exact).norm());
    EXPECT_GT((x0 - exact).norm(), 0.2 * x0.norm());  // the terms did act
    // Momentum: m_i v_i + m_j v_j unchanged.
    const Body &a = s.p.body[0], &b = s.p.body[1];
    const Vec3 pm = a.mass * a.velocity() + b.mass * b.velocity();
    const Vec3 p0 = a.mass * Vec3{x0(0), x0(1), x0(2)} + b.mass * Vec3{x0(3), x0(4), x0(5)};
    EXPECT_LT(norm(pm - p0), 1e-12 * norm(p0));
  }
  {
    // Explicit below its limit: the same trajectory.
    TwoSpheres s;
    const auto x0 = s.state();
    TangentialLubrication lub(lp);
    LubricationStepStats stats;
    const double dt = 1e-3;
    const int steps = static_cast<int>(std::lround(t_end / dt));
    for (int k = 0; k < steps; ++k) {
      for (int i = 0; i < 2; ++i) s.p.force[i] = s.p.torque[i] = Vec3{};
      lub.add_forces(s.p, s.box, s.list, false, stats);
      for (int i = 0; i < 2; ++i) {
        Body& q = s.p.body[i];
        q.vx += dt * q.inv_mass * s.p.force[i].x;
        q.vy += dt * q.inv_mass * s.p.force[i].y;
        q.vz += dt * q.inv_mass * s.p.force[i].z;
        q.wx += dt * q.inv_inertia * s.p.torque[i].x;
        q.wy += dt * q.inv_inertia * s.p.torque[i].y;
        q.wz += dt * q.inv_inertia * s.p.torque[i].z;
      }
    }
    const auto exact = s.exact(x0, t_end, eta);
    EXPECT_LT((s.state() - exact).norm(), 0.002 * (x0 - exact).norm());
  }
}

TEST(LogOrderLubrication, ExplicitLimitIncludesTheLogTermsAndTheSceneRefusesBeyondIt) {
  LubricationParams lp;
  lp.viscosity = 1.0;
  const double squeeze_only = SqueezeLubrication::explicit_time_step_limit(lp, 1.0, 1.0);
  const double with_log = TangentialLubrication::explicit_time_step_limit(lp, 1.0, 1.0);
  // The squeeze term dominates: the log terms lower the limit by a few per cent, not more.
  EXPECT_LT(with_log, squeeze_only);
  EXPECT_GT(with_log, 0.9 * squeeze_only);
  nlohmann::json scene = {{"particles", {{"count", 300}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1}}},
                          {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
                          {"protocol", {{"type", "fixed_volume"}, {"phi", 0.55}, {"shear_rate", 0.01}}},
                          {"lubrication", {{"viscosity", 1.0}, {"scheme", "explicit"}, {"log_terms", true}}},
                          {"run", {{"dt", 0.995 * squeeze_only}, {"transient_strain", 0.1}, {"measure_strain", 0.1}}}};
  try {
    load_scene(scene);
    FAIL() << "accepted dt beyond the explicit limit with the log terms";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.run.dt"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("log terms"), std::string::npos) << e.what();
  }
  scene["run"]["dt"] = 0.5 * with_log;
  EXPECT_TRUE(load_scene(scene).lubrication->log_terms);
}

TEST(LogOrderLubrication, NormalLogTermActsInTheSqueezeSolverWithBothSchemes) {
  // Two spheres (radii 1, 1.4) approaching along x at gap 0.01: the squeeze force is
  // (kappa / h + 6 pi eta r_i g2_XA L) w with the log terms, kappa / h without.
  const double eta = 0.5, gap = 0.01, w = 0.02;
  for (bool log_terms : {false, true}) {
    LubricationParams lp;
    lp.viscosity = eta;
    lp.log_terms = log_terms;
    lp.tolerance = 1e-12;
    ParticleState p;
    LeesEdwardsBox box{40, 40, 40, 0, 0};
    add_particle(p, 10, 20, 20, 1.0);
    add_particle(p, 12.4 + gap, 20, 20, 1.4);
    p.body[0].vx = w;
    NeighborList list;
    list.skin = 0.3;
    list.sort_particles = false;
    list.build(p, box, 1);
    const double a = 1.0 * 1.4 / 2.4;
    double c = 6 * kPi * eta * a * a / gap;
    if (log_terms) c += log_order_coefficients(eta, 1.0, 1.4, gap).normal;
    SqueezeLubrication lub(lp);
    LubricationStepStats stats;
    lub.add_forces(p, box, list, false, stats);
    EXPECT_NEAR(p.force[0].x, -c * w, 1e-12 * c * w) << log_terms;
    EXPECT_NEAR(p.force[1].x, c * w, 1e-12 * c * w);
    // Implicit over a step short against m / c: the impulse is the explicit force times h.
    ParticleState q = p;
    const double h = 1e-7;
    lub.invalidate_geometry();
    lub.implicit_update(q, box, list, h, false, stats);
    EXPECT_NEAR((q.body[0].vx - w) * q.body[0].mass / h, -c * w, 1e-4 * c * w) << log_terms;
  }
}
