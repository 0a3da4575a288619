#pragma once
// Space-time profiles for shear banding (MODEL.md §7), only when the scene asks
// (observables.profiles): slabs normal to y (gradient bands) and/or z (vorticity bands),
// sampled every observables.profiles.every_strain.
//
// Per slab and sample: the particle count, the volume fraction (particles counted by their
// centres), the mean peculiar velocity <v_x - shear_rate y>, the local shear rate, the local
// inertial number (local shear rate / sqrt(global Sigma_yy)) and the local contact stress
// Sigma_xy, Sigma_yy from per-particle stresses, -(1/V_slab) sum_{i in slab} sum_j 1/2 x_ij (x) F_ij.
// Local shear rate: y slabs, the central difference of the slab-mean lab velocity over the
// slab-mean heights of the two neighbouring slabs (periodic through the Lees-Edwards
// boundary: the slab above the top is the bottom one, higher by L_y and faster by
// shear_rate L_y), exact for any affine field; z slabs, the least-squares slope of v_x
// against y within the slab.
// Per-particle stresses need the pair forces: on the steps that record a profile the contact
// forces come from a scalar loop over the same kernel hookean_contact (the same forces as
// ContactForces' scalar path) that also splits each pair's x_ij (x) F_ij half to i, half to j.
// Only the contact part: lubrication stresses are not in the local stress.
//
// The recorder writes DIR/profiles_y.csv and DIR/profiles_z.csv (one row per sample and slab),
// keeps the measured rows for the summary's "banding" entry (one- vs two-Gaussian fit of the
// local I histogram (y) or the local Sigma_xy histogram (z): bands formed or not, and their
// values), and saves its part of a checkpoint.
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "forces/contact_forces.hpp"
#include "contact/hookean_contact.hpp"
#include "io/binary_io.hpp"
#include "neighbor/neighbor_list.hpp"
#include "scene/scene.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

// The contact forces with per-particle stresses (not divided by any volume).
class ParticleStress {
 public:
  // Each pair's x_ij (x) F_ij, half to i and half to j, as an observer of the observed pair
  // loop; observer() clears the per-particle sums of the last step.
  struct Observer {
    std::vector<Tensor3>& virial;
    void open(std::size_t, const Vec3&) {}
    void contact(std::size_t, std::int32_t i, std::int32_t j, const Vec3& d, double, const Vec3&, const ContactForce& cf,
                 const Vec3&) {
      split_pair_virial(virial[i].data(), virial[j].data(), d, cf.force);
    }
  };
  Observer observer(std::size_t particles) {
    virial_.assign(particles, Tensor3{});
    return Observer{virial_};
  }
  // Overwrites p.force and p.torque; fills stats (virial, contacts, overlaps) like the pair loop.
  void contact_forces(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list, const HookeanContact& law,
                      double dt, ContactStepStats& stats);
  // Per particle: 1/2 sum_j x_ij (x) F_ij (row index: component of x_ij); sums to stats.virial.
  const std::vector<Tensor3>& virial() const { return virial_; }

 private:
  std::vector<Tensor3> virial_;
};

enum class ProfileAxis { Y = 1, Z = 2 };

// The columns of profiles_y.csv / profiles_z.csv, in order: the file's header, and what the
// campaign store keeps of them.
inline constexpr const char* kProfileColumns[] = {"step",     "strain",     "measured",        "bin",
                                                  "position", "count",      "phi",             "velocity_x",
                                                  "shear_rate", "inertial_number", "sigma_xy", "sigma_yy"};
const char* profile_axis_name(ProfileAxis a);

struct Profile {
  ProfileAxis axis = ProfileAxis::Y;
  double bin_width = 0;
  std::vector<double> position;  // slab centre
  std::vector<long> count;
  std::vector<double> phi, velocity_x, shear_rate, inertial_number, sigma_xy, sigma_yy;  // NaN: empty slab
};

// Slabs of equal width across the box along `axis`. virial: per-particle stresses (null: the
// stress columns are NaN). global_sigma_yy: for the local inertial number (NaN if <= 0).
Profile measure_profile(const ParticleState& p, const LeesEdwardsBox& box, ProfileAxis axis, int bins,
                        const std::vector<Tensor3>* virial, double global_sigma_yy);

class ProfileRecorder {
 public:
  // out_dir "" : no files (the summary still gets its banding entry).
  ProfileRecorder(const Scene::ProfileSettings& settings, double sample_every_strain, std::string out_dir);
  ~ProfileRecorder();

  // Samples between profiles (every_strain / sample_every_strain).
  long every_samples() const { return every_samples_; }
  bool due(long sample_index) const { return sample_index % every_samples_ == 0; }

  void open(bool append);  // append: a resumed run (files cut back to the checkpoint)
  void record(const ParticleState& p, const LeesEdwardsBox& box, const std::vector<Tensor3>* virial, long step,
              double strain, bool measured, double global_sigma_yy, double global_sigma_xy);
  void flush();

  // {"y": {...}, "z": {...}}: per axis the histogram fit and whether bands formed.
  nlohmann::json banding_summary() const;

  void save(BinaryWriter& w);
  void load(BinaryReader& r);

 private:
  struct Series {  // measured rows of one axis
    ProfileAxis axis;
    std::vector<double> values;   // samples x bins, time-major: local I (y) or local Sigma_xy (z)
    std::vector<double> global;   // per sample: the global I (y) or Sigma_xy (z)
    std::unique_ptr<std::ofstream> file;
    std::uint64_t bytes = 0;      // at the last checkpoint
  };
  std::string path(const Series& s) const;

  Scene::ProfileSettings settings_;
  long every_samples_ = 1;
  std::string out_dir_;
  std::vector<Series> series_;
};

// Histogram-fit verdict for one axis's pooled space-time values (used by the summary and the
// analysis): bins consecutive values per sample. bands_formed needs a bimodal histogram *and*
// both values side by side: in at least half of the samples a quarter of the slabs or more on
// each side of the density minimum between the peaks (a box switching as a whole between two
// states has a bimodal histogram but no bands).
nlohmann::json banding_verdict(const std::vector<double>& values, int bins, ProfileAxis axis,
                               const std::vector<double>& global);

}  // namespace grains
