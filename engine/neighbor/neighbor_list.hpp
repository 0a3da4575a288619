#pragma once
// Verlet half list built from a cell list, valid under Lees-Edwards boundaries at any offset.
// A pair (i<j) is listed when |x_ij| < r_i + r_j + skin at build time. The list is rebuilt
// before any unlisted pair could touch: the bound counts the largest non-affine displacement,
// the shear strain since the build (the affine flow and the change of the Lees-Edwards
// offset move pairs apart by at most strain * |y_ij|) and any remap of L_y.
// The tangential spring of every pair lives in the list (oriented i -> j) and is carried
// across rebuilds and particle re-sorting by the persistent particle ids.
#include <cstdint>
#include <vector>

#include "core/vec3.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

class NeighborList {
 public:
  double skin = 0.3;
  // Interactions that reach beyond contact (lubrication, up to a gap h_max) use part of the
  // skin: the list is rebuilt before an unlisted pair can come within contact + reach.
  double reach = 0.0;
  bool sort_particles = true;  // reorder particles in cell order at each build (memory locality)

  // Pairs, sorted by i; history[k] is the tangential spring of pair k.
  std::vector<std::int32_t> pair_i, pair_j;
  std::vector<Vec3> history;

  std::size_t size() const { return pair_i.size(); }

  // Builds the list for the current configuration, keeping the history of pairs that had one.
  // May permute the particles (sort_particles).
  void build(ParticleState& p, const LeesEdwardsBox& box, int threads);

  // Records the progress since the build that a rebuild test needs.
  void add_strain(double dstrain) { strain_since_build_ += std::fabs(dstrain); }
  bool needs_rebuild(double max_displacement, const LeesEdwardsBox& box) const;
  // Skin used up so far by the given max non-affine displacement (for diagnostics and tests).
  double skin_used(double max_displacement, const LeesEdwardsBox& box) const;

  long builds() const { return builds_; }
  double max_radius() const { return max_radius_; }
  // Changes whenever the pairs may have changed (build, restore): loops that keep per-pair
  // plans (the contact loop's thread ranges) redo them. Unique across lists; 0: never built.
  std::uint64_t generation() const { return generation_; }

  // Brute-force reference: every pair within r_i + r_j + skin, as (id_i, id_j) with id_i < id_j.
  static std::vector<std::pair<std::int32_t, std::int32_t>> brute_force_pairs(
      const ParticleState& p, const LeesEdwardsBox& box, double skin);
  // The same listing of this list, for comparison.
  std::vector<std::pair<std::int32_t, std::int32_t>> id_pairs(const ParticleState& p) const;

  // State needed to continue bit-for-bit after a restart.
  struct BuildState {
    double strain_since_build = 0, ly_at_build = 0;
    long builds = 0;
  };
  BuildState build_state() const { return {strain_since_build_, ly_at_build_, builds_}; }
  void restore(const BuildState& s, double max_radius) {
    strain_since_build_ = s.strain_since_build;
    ly_at_build_ = s.ly_at_build;
    builds_ = s.builds;
    max_radius_ = max_radius;
    generation_ = next_generation();
  }

 private:
  void collect_history(const ParticleState& p);
  void bin(const ParticleState& p, const LeesEdwardsBox& box);
  int cell_index(int ix, int iy, int iz) const { return (iz * stride_z_ + iy * stride_y_ + ix * stride_x_); }
  int make_stencil(int c, const LeesEdwardsBox& box, int* stencil) const;
  static std::uint64_t next_generation();

  double strain_since_build_ = 0;
  double ly_at_build_ = 0;
  double max_radius_ = 0;
  long builds_ = 0;
  std::uint64_t generation_ = 0;

  // Cell list. Cells are numbered z slowest, x fastest, except that the long axis of an
  // elongated box varies slowest: the box is swept slab by slab along it, so the particles a
  // slab touches stay in cache, and threads cut the list across the long axis.
  int ncx_ = 0, ncy_ = 0, ncz_ = 0;
  int stride_x_ = 1, stride_y_ = 1, stride_z_ = 1;
  double cx_ = 0, cy_ = 0, cz_ = 0;
  std::vector<std::int32_t> cell_of_, cell_start_, cell_members_, order_;

  // History carried over a rebuild: CSR keyed by persistent id, both orientations.
  std::vector<std::int32_t> hist_start_, hist_partner_, hist_fill_;
  std::vector<Vec3> hist_value_;

  // Per-thread scratch for the parallel build (kept to avoid allocation).
  std::vector<std::vector<std::int32_t>> tl_i_, tl_j_;
};

}  // namespace grains
