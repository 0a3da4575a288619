#pragma once
// Trajectory snapshots for OVITO and ParaView, only when the scene asks (observables.snapshots):
// every snapshots.every_strain, one frame appended to DIR/snapshots.extxyz (extended XYZ:
// Lattice, Properties=id:I:1:species:I:1:radius:R:1:pos:R:3:velo:R:3:omega:R:3, Time, strain,
// shear_rate, the Lees-Edwards offset) or DIR/snapshots.dump (LAMMPS text dump: id type radius
// x y z vx vy vz omegax omegay omegaz, orthogonal box pp pp pp). Positions are those of the
// primary box [0, L); velocities are lab velocities (the imposed flow is shear_rate * y).
#include <cstdint>
#include <fstream>
#include <memory>
#include <string>

#include "io/binary_io.hpp"
#include "state/lees_edwards_box.hpp"
#include "state/particles.hpp"

namespace grains {

enum class SnapshotFormat { ExtendedXyz, LammpsDump };
SnapshotFormat parse_snapshot_format(const std::string& name);  // "extxyz" | "lammps_dump"

class SnapshotWriter {
 public:
  // every_samples: samples between frames (every_strain / sample_every_strain).
  SnapshotWriter(SnapshotFormat format, std::string out_dir, long every_samples);
  bool due(long sample_index) const { return sample_index % every_samples_ == 0; }
  static std::string file_name(SnapshotFormat f) { return f == SnapshotFormat::ExtendedXyz ? "snapshots.extxyz" : "snapshots.dump"; }
  const std::string& path() const { return path_; }

  void open(bool append);  // append: a resumed run (the file cut back to the checkpoint)
  void write(const ParticleState& p, const LeesEdwardsBox& box, long step, double time, double strain);
  long frames() const { return frames_; }
  void flush();

  void save(BinaryWriter& w);
  void load(BinaryReader& r);

 private:
  SnapshotFormat format_;
  std::string path_;
  std::unique_ptr<std::ofstream> file_;
  std::uint64_t bytes_ = 0;  // at the last checkpoint
  long frames_ = 0;
  long every_samples_ = 1;
};

}  // namespace grains
