// Banding profiles and snapshots: binning an imposed affine velocity field returns the imposed
// shear rate in every slab (and a banded field its bands); binning a uniform stress (a sheared
// simple-cubic lattice, every particle equivalent) returns it in every slab; the per-particle
// stress loop gives the pair loop's forces; scenes ask for profiles and snapshots or pay nothing;
// files, summary and checkpoints.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.hpp"
#include "core/random.hpp"
#include "observables/profiles.hpp"
#include "observables/stress.hpp"
#include "run/runner.hpp"
#include "scene/scene.hpp"
#include "support/systems.hpp"

using namespace grains;
using namespace grains::testing;

namespace {

// n particles at random positions in a box (overlaps do not matter for binning).
ParticleState random_positions(int n, const LeesEdwardsBox& box, std::uint64_t seed) {
  Random rng(seed);
  ParticleState p;
  for (int i = 0; i < n; ++i)
    add_particle(p, rng.uniform(0, box.lx), rng.uniform(0, box.ly), rng.uniform(0, box.lz), (i % 2) ? 1.4 : 1.0);
  return p;
}

long count_lines(const std::string& path) {
  std::ifstream in(path);
  return std::count(std::istreambuf_iterator<char>(in), {}, '\n');
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(Profiles, AffineVelocityFieldGivesTheImposedShearRateInEverySlab) {
  LeesEdwardsBox box{20, 30, 25, 3.7, 2e-3};
  ParticleState p = random_positions(3000, box, 4);
  Random rng(9);
  for (Body& b : p.body) {
    b.vx = box.shear_rate * b.y + 0.01;  // a uniform drift on top changes nothing
    b.vy = 1e-3 * (rng.uniform() - 0.5);
  }
  for (ProfileAxis axis : {ProfileAxis::Y, ProfileAxis::Z}) {
    const Profile pr = measure_profile(p, box, axis, 12, nullptr, 1e-3);
    ASSERT_EQ(pr.shear_rate.size(), 12u);
    for (int k = 0; k < 12; ++k) {
      EXPECT_NEAR(pr.shear_rate[k], 2e-3, 1e-12) << profile_axis_name(axis) << " slab " << k;
      EXPECT_NEAR(pr.inertial_number[k], 2e-3 / std::sqrt(1e-3), 1e-10);
      EXPECT_NEAR(pr.velocity_x[k], 0.01, 1e-12);  // the peculiar velocity is the drift
      EXPECT_TRUE(std::isnan(pr.sigma_xy[k]));     // no per-particle stresses given
    }
    long total = 0;
    for (long c : pr.count) total += c;
    EXPECT_EQ(total, 3000);
  }
}

TEST(Profiles, BandedVelocityFieldGivesItsBands) {
  // Slow band (rate a) in the lower half, fast band (rate b) above; continuous at y = L/2 and
  // consistent with the Lees-Edwards jump shear_rate * L (shear_rate the mean of a and b).
  const double a = 1e-4, b = 3.9e-3, L = 40;
  LeesEdwardsBox box{20, L, 20, 0.0, 0.5 * (a + b)};
  ParticleState p = random_positions(8000, box, 5);
  for (Body& x : p.body) x.vx = x.y < L / 2 ? a * x.y : a * L / 2 + b * (x.y - L / 2);
  const Profile pr = measure_profile(p, box, ProfileAxis::Y, 10, nullptr, 1e-3);
  // Slabs whose neighbours lie in the same band see its rate exactly (the field is linear there).
  for (int k : {1, 2, 3}) EXPECT_NEAR(pr.shear_rate[k], a, 1e-12) << k;
  for (int k : {6, 7, 8}) EXPECT_NEAR(pr.shear_rate[k], b, 1e-12) << k;
  // Across the periodic boundary: slab 9's upper neighbour is slab 0 one box up.
  EXPECT_GT(pr.shear_rate[9], a);
  EXPECT_LT(pr.shear_rate[9], b);
}

namespace {
// A simple-cubic lattice of equal spheres (radius 1, spacing 1.9: every axial neighbour
// overlaps by 0.1), sheared affinely by `tilt` (x += tilt y, with the Lees-Edwards offset
// that makes the periodic images the same lattice) and moving with the affine flow.
struct Lattice {
  ParticleState p;
  LeesEdwardsBox box;
  NeighborList list;
};
Lattice sheared_lattice(int n, double tilt, double rate) {
  Lattice l;
  const double a = 1.9, L = n * a;
  l.box = LeesEdwardsBox{L, L, L, 0.0, rate};
  l.box.offset = std::fmod(tilt * L, L);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        double x = (i + 0.5) * a, y = (j + 0.5) * a, z = (k + 0.5) * a;
        x += tilt * y;
        x -= L * std::floor(x / L);
        add_particle(l.p, x, y, z, 1.0);
        l.p.body.back().vx = rate * y;
      }
  l.list.skin = 0.3;
  l.list.sort_particles = false;
  l.list.build(l.p, l.box, 1);
  return l;
}
}  // namespace

TEST(Profiles, UniformStressIsReturnedInEverySlab) {
  Lattice l = sheared_lattice(6, 0.1, 1e-2);
  const HookeanContact law = HookeanContact::make(1.0, 0.5, 0.5);
  ParticleStress ps;
  ContactStepStats stats;
  ps.contact_forces(l.p, l.box, l.list, law, 0.01, stats);
  EXPECT_EQ(stats.contacts, 3 * 216);  // three axial neighbours per particle
  const StressTensor global = pair_stress(stats.virial, l.box.volume());
  ASSERT_GT(std::fabs(global.xy()), 1e-6) << "the tilt must give a shear stress";
  ASSERT_GT(global.yy(), 1e-4);
  // The per-particle stresses add up to the global one.
  Tensor3 sum{};
  for (const Tensor3& w : ps.virial())
    for (int c = 0; c < 9; ++c) sum[c] += w[c];
  for (int c = 0; c < 9; ++c) EXPECT_NEAR(sum[c], stats.virial[c], 1e-13 * std::fabs(stats.virial[4]));
  for (ProfileAxis axis : {ProfileAxis::Y, ProfileAxis::Z})
    for (int bins : {3, 6}) {
      const Profile pr = measure_profile(l.p, l.box, axis, bins, &ps.virial(), global.yy());
      for (int k = 0; k < bins; ++k) {
        EXPECT_NEAR(pr.sigma_xy[k], global.xy(), 1e-12 * global.yy()) << profile_axis_name(axis) << " " << bins << " " << k;
        EXPECT_NEAR(pr.sigma_yy[k], global.yy(), 1e-12 * global.yy());
        EXPECT_NEAR(pr.phi[k], 216 * 4.0 / 3.0 * 3.14159265358979323846 / l.box.volume(), 1e-12);
        EXPECT_NEAR(pr.shear_rate[k], 1e-2, 1e-12);
      }
    }
}

TEST(Profiles, ParticleStressLoopGivesThePairLoopsForces) {
  Simulation sim(packed_scene(300, 0.6, 1e-3));
  sim.prepare();
  for (int k = 0; k < 300; ++k) sim.step(false);
  const HookeanContact& law = sim.contact_law();
  ParticleState p1 = sim.particles(), p2 = sim.particles();
  NeighborList l1 = sim.neighbors(), l2 = sim.neighbors();
  ContactForces loop;
  ContactStepStats s1, s2;
  loop.compute(p1, sim.box(), l1, law, 0.01, 1, true, s1);
  ParticleStress ps;
  ps.contact_forces(p2, sim.box(), l2, law, 0.01, s2);
  ASSERT_GT(s1.contacts, 300);
  EXPECT_EQ(s1.contacts, s2.contacts);
  double scale = 0;
  for (const Vec3& f : p1.force) scale = std::max(scale, norm(f));
  for (std::size_t i = 0; i < p1.size(); ++i) {
    EXPECT_NEAR(norm(p1.force[i] - p2.force[i]), 0.0, 1e-13 * scale) << i;
    EXPECT_NEAR(norm(p1.torque[i] - p2.torque[i]), 0.0, 1e-13 * scale) << i;
  }
  for (std::size_t k = 0; k < l1.size(); ++k) EXPECT_NEAR(norm(l1.history[k] - l2.history[k]), 0.0, 1e-14) << k;
  for (int c = 0; c < 9; ++c) EXPECT_NEAR(s1.virial[c], s2.virial[c], 1e-12 * std::fabs(s1.virial[4]));
  EXPECT_EQ(s1.max_overlap_ratio, s2.max_overlap_ratio);
}

TEST(Profiles, ScenesAskForProfilesAndSnapshotsOrGetNone) {
  nlohmann::json doc = {
      {"particles", {{"count", 2000}, {"radii", {1.0, 1.4}}, {"number_fractions", {0.5, 0.5}}, {"seed", 1}}},
      {"contact", {{"stiffness", 1.0}, {"friction", 0.5}, {"restitution", 0.5}}},
      {"protocol", {{"type", "fixed_volume"}, {"phi", 0.58}, {"shear_rate", 0.01}}},
      {"run", {{"dt", 0.01}, {"transient_strain", 0.1}, {"measure_strain", 1.0}, {"sample_every_strain", 0.01}}}};
  const Scene plain = load_scene(doc);
  EXPECT_FALSE(plain.observables.profiles);
  EXPECT_FALSE(plain.observables.snapshots);
  doc["observables"] = {{"profiles", nlohmann::json::object()}, {"snapshots", {{"format", "lammps_dump"}}}};
  const Scene s = load_scene(doc);
  ASSERT_TRUE(s.observables.profiles);
  EXPECT_EQ(s.observables.profiles->bins, 10);  // the schema's defaults (L = 30: slabs of 3a)
  EXPECT_TRUE(s.observables.profiles->y);
  EXPECT_TRUE(s.observables.profiles->z);
  EXPECT_DOUBLE_EQ(s.observables.profiles->every_strain, 0.01);
  ASSERT_TRUE(s.observables.snapshots);
  EXPECT_EQ(s.observables.snapshots->format, "lammps_dump");
  EXPECT_DOUBLE_EQ(s.observables.snapshots->every_strain, 0.5);
  EXPECT_EQ(s.json["observables"]["profiles"]["axis"], "both");

  auto refused = [&](const nlohmann::json& observables, const std::string& words) {
    nlohmann::json d = doc;
    d["observables"] = observables;
    try {
      load_scene(d);
      ADD_FAILURE() << "accepted " << observables.dump();
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  refused({{"profiles", {{"every_strain", 0.015}}}}, "scene.observables.profiles.every_strain");
  refused({{"profiles", {{"bins", 40}}}}, "scene.observables.profiles.bins");
  refused({{"profiles", {{"bins", 2}}}}, "scene.observables.profiles.bins");
  refused({{"profiles", {{"axis", "x"}}}}, "scene.observables.profiles.axis");
  refused({{"profiles", {{"slabs", 10}}}}, "slabs");
  refused({{"snapshots", {{"every_strain", 0.255}}}}, "scene.observables.snapshots.every_strain");
  refused({{"snapshots", {{"format", "pdb"}}}}, "scene.observables.snapshots.format");
  // Profiles and the energy balance share the observed pair loop (issue 16): one scene may ask
  // for both (ProfilesAndTheEnergyBalanceShareOneRun checks what they measure).
  {
    nlohmann::json d = doc;
    d["observables"] = {{"energy_balance", true}, {"profiles", nlohmann::json::object()}};
    const Scene both = load_scene(d);
    EXPECT_TRUE(both.observables.energy_balance);
    EXPECT_TRUE(both.observables.profiles);
  }
}

namespace {
Scene profiled_scene(const std::string& axis) {
  Scene s = packed_scene(300, 0.58, 1e-2);
  s.run.transient_strain = 0.1;
  s.run.measure_strain = 0.4;
  Scene::ProfileSettings p;
  p.bins = 5;
  p.y = axis != "z";
  p.z = axis != "y";
  p.every_strain = 0.02;
  s.observables.profiles = p;
  s.observables.snapshots = Scene::SnapshotSettings{0.1, "extxyz"};
  s.json = {{"test", "profiles " + axis}};
  return s;
}
}  // namespace

TEST(Profiles, ProfilesAndTheEnergyBalanceShareOneRun) {
  // One scene with both observables gives the energy balance of the scene with the balance
  // alone and the profiles of the scene with profiles alone: each observer sees every pair of
  // the same walk, and neither changes the run.
  const std::string dir = ::testing::TempDir() + "/grains_profiles_audit";
  Scene both = profiled_scene("z");
  both.observables.snapshots.reset();
  both.observables.energy_balance = true;
  Scene audit_only = both;
  audit_only.observables.profiles.reset();
  Scene profiles_only = both;
  profiles_only.observables.energy_balance = false;
  auto run = [&](const Scene& s, const std::string& name) {
    std::filesystem::remove_all(dir + name);
    return Runner(s, RunOptions{dir + name, 1, false, 0, ""}).run();
  };
  const nlohmann::json a = run(both, "_both"), b = run(audit_only, "_audit"), c = run(profiles_only, "_profiles");
  ASSERT_TRUE(a.contains("energy_balance"));
  ASSERT_TRUE(b.contains("energy_balance"));
  EXPECT_FALSE(c.contains("energy_balance"));
  for (const auto& [k, v] : b["energy_balance"].items()) {
    if (k == "relative_residual" || k == "residual") continue;  // differences of the others
    const double x = a["energy_balance"][k].get<double>(), y = v.get<double>();
    EXPECT_NEAR(x, y, 1e-9 * std::max(std::fabs(y), 1e-12)) << k;
  }
  EXPECT_LT(std::fabs(a["energy_balance"]["relative_residual"].get<double>()), 0.05);
  // The profiles, number by number.
  auto numbers = [](const std::string& path) {
    std::ifstream in(path);
    std::string line;
    std::getline(in, line);  // header
    std::vector<double> out;
    while (std::getline(in, line)) {
      std::istringstream cells(line);
      for (std::string cell; std::getline(cells, cell, ',');) out.push_back(cell.empty() ? NAN : std::stod(cell));
    }
    return out;
  };
  const std::vector<double> pa = numbers(dir + "_both/profiles_z.csv"), pc = numbers(dir + "_profiles/profiles_z.csv");
  ASSERT_EQ(pa.size(), pc.size());
  ASSERT_GT(pa.size(), 100u);
  for (std::size_t k = 0; k < pa.size(); ++k) {
    if (std::isnan(pc[k])) {
      EXPECT_TRUE(std::isnan(pa[k])) << k;
      continue;
    }
    EXPECT_NEAR(pa[k], pc[k], 1e-9 * std::max(std::fabs(pc[k]), 1e-12)) << "cell " << k;
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "_audit/profiles_z.csv"));
  for (const char* q : {"sigma_xy", "sigma_yy", "z"})
    EXPECT_NEAR(a[q]["mean"].get<double>(), c[q]["mean"].get<double>(), 1e-9 * std::fabs(c[q]["mean"].get<double>())) << q;
}

TEST(Profiles, RunWritesProfilesSnapshotsAndTheBandingSummary) {
  const std::string dir = ::testing::TempDir() + "/grains_profiles_run";
  std::filesystem::remove_all(dir);
  const Scene s = profiled_scene("both");
  const nlohmann::json out = Runner(s, RunOptions{dir, 1, false, 0, ""}).run();
  // 0.5 strain of samples every 0.01, a profile every second sample: 25 profiles x 5 slabs.
  EXPECT_EQ(count_lines(dir + "/profiles_y.csv"), 1 + 25 * 5);
  EXPECT_EQ(count_lines(dir + "/profiles_z.csv"), 1 + 25 * 5);
  std::ifstream z(dir + "/profiles_z.csv");
  std::string header, first;
  std::getline(z, header);
  std::getline(z, first);
  EXPECT_EQ(header, "step,strain,measured,bin,position,count,phi,velocity_x,shear_rate,inertial_number,sigma_xy,sigma_yy");
  EXPECT_EQ(first.substr(first.find(',') + 1, 9), "0.02,0,0,");  // strain 0.02, transient, slab 0
  // The summary says whether bands formed, per axis; a 300-particle box does not band.
  ASSERT_TRUE(out.contains("banding"));
  for (const char* axis : {"y", "z"}) {
    const nlohmann::json& b = out["banding"][axis];
    EXPECT_EQ(b["samples"], 20) << axis;  // profiles in the 0.4-strain measured window
    EXPECT_TRUE(b.contains("bands_formed"));
    EXPECT_EQ(b["time_averaged_profile"].size(), 5u);
  }
  EXPECT_EQ(out["banding"]["y"]["quantity"], "inertial_number");
  EXPECT_EQ(out["banding"]["z"]["quantity"], "sigma_xy");
  // The time average of the slab stresses is the global mean (equal slabs, all contacts split).
  double avg = 0;
  for (const auto& v : out["banding"]["z"]["time_averaged_profile"]) avg += v.get<double>() / 5;
  const double sxy = out["sigma_xy"]["mean"].get<double>();
  // (the measured window's profiles are every second sample of the summary's samples)
  EXPECT_NEAR(avg, sxy, 0.25 * std::fabs(sxy));
  // Snapshots: frames at strain 0.1, 0.2, ..., 0.5, each N + 2 lines of extended XYZ.
  EXPECT_EQ(out["snapshots"]["frames"], 5);
  EXPECT_EQ(count_lines(dir + "/snapshots.extxyz"), 5 * (300 + 2));
  std::ifstream x(dir + "/snapshots.extxyz");
  std::string n, comment, atom;
  std::getline(x, n);
  std::getline(x, comment);
  std::getline(x, atom);
  EXPECT_EQ(n, "300");
  EXPECT_NE(comment.find("Lattice=\""), std::string::npos);
  EXPECT_NE(comment.find("Properties=id:I:1:species:I:1:radius:R:1:pos:R:3:velo:R:3:omega:R:3"), std::string::npos);
  std::istringstream fields(atom);
  int count = 0;
  for (std::string f; fields >> f;) ++count;
  EXPECT_EQ(count, 12);
}

TEST(Profiles, ProfilesDoNotChangeTheRunAndSurviveACheckpoint) {
  const std::string dir = ::testing::TempDir() + "/grains_profiles_ckpt";
  std::filesystem::remove_all(dir);
  Scene bare = profiled_scene("z");
  bare.observables = {};
  const Scene s = profiled_scene("z");
  const nlohmann::json plain = Runner(bare, RunOptions{"", 1, false, 0, ""}).run();
  const std::string straight_dir = dir + "_straight";
  std::filesystem::remove_all(straight_dir);
  const nlohmann::json straight = Runner(s, RunOptions{straight_dir, 1, false, 0, ""}).run();
  // The scalar per-particle loop gives the pair loop's forces: the same run.
  for (const char* q : {"sigma_xy", "sigma_yy", "z"})
    EXPECT_NEAR(straight[q]["mean"].get<double>(), plain[q]["mean"].get<double>(),
                1e-9 * std::fabs(plain[q]["mean"].get<double>()))
        << q;
  {
    Runner r(s, RunOptions{dir, 1, false, 0, ""});
    r.stop_after_steps(2345);
    EXPECT_THROW(r.run(), Interrupted);
  }
  const nlohmann::json resumed = Runner(s, RunOptions{dir, 1, false, 0, ""}).resume();
  EXPECT_EQ(resumed["resumes"], 1);
  EXPECT_EQ(slurp(dir + "/profiles_z.csv"), slurp(straight_dir + "/profiles_z.csv"));
  EXPECT_EQ(slurp(dir + "/snapshots.extxyz"), slurp(straight_dir + "/snapshots.extxyz"));
  EXPECT_EQ(resumed["banding"].dump(), straight["banding"].dump());
  EXPECT_FALSE(std::filesystem::exists(dir + "/profiles_y.csv"));  // axis z only
}

TEST(Profiles, BandingVerdictSeesTwoBandsAndNotOne) {
  // 200 samples x 20 slabs: slabs 0-7 at I = 0.002, the rest at 0.05, with noise.
  Random rng(3);
  std::vector<double> banded, uniform;
  for (int t = 0; t < 200; ++t)
    for (int k = 0; k < 20; ++k) {
      const double noise = 0.004 * (rng.uniform() + rng.uniform() + rng.uniform() - 1.5);
      banded.push_back((k < 8 ? 0.002 : 0.05) + noise);
      uniform.push_back(0.03 + noise);
    }
  const nlohmann::json b = banding_verdict(banded, 20, ProfileAxis::Y, std::vector<double>(200, 0.031));
  EXPECT_TRUE(b["bands_formed"].get<bool>()) << b.dump();
  EXPECT_NEAR(b["low_band"].get<double>(), 0.002, 0.002);
  EXPECT_NEAR(b["high_band"].get<double>(), 0.05, 0.002);
  EXPECT_NEAR(b["global"]["mean"].get<double>(), 0.031, 1e-12);
  EXPECT_GT(b["coexistence_fraction"].get<double>(), 0.9);
  const nlohmann::json u = banding_verdict(uniform, 20, ProfileAxis::Y, {});
  EXPECT_FALSE(u["bands_formed"].get<bool>()) << u.dump();
  EXPECT_EQ(u["components"], 1);
  // The whole box switching between the two values in time: a bimodal histogram, no bands.
  std::vector<double> switching;
  for (int t = 0; t < 200; ++t)
    for (int k = 0; k < 20; ++k)
      switching.push_back(((t / 25) % 2 ? 0.05 : 0.002) + 0.004 * (rng.uniform() + rng.uniform() + rng.uniform() - 1.5));
  const nlohmann::json w = banding_verdict(switching, 20, ProfileAxis::Y, {});
  EXPECT_TRUE(w["histogram_bimodal"].get<bool>()) << w.dump();
  EXPECT_FALSE(w["bands_formed"].get<bool>()) << w.dump();
  EXPECT_LT(w["coexistence_fraction"].get<double>(), 0.1);
}
