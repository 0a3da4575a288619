#include "io/snapshot_writer.hpp"

#include <algorithm>
#include <filesystem>
#include <iomanip>

#include "core/error.hpp"
#include "io/checkpoint.hpp"

namespace grains {

SnapshotFormat parse_snapshot_format(const std::string& name) {
  if (name == "extxyz") return SnapshotFormat::ExtendedXyz;
  if (name == "lammps_dump") return SnapshotFormat::LammpsDump;
  throw InputError("unknown snapshot format '" + name + "'; allowed: extxyz, lammps_dump");
}

SnapshotWriter::SnapshotWriter(SnapshotFormat format, std::string out_dir, long every_samples)
    : format_(format), path_(out_dir.empty() ? "" : out_dir + "/" + file_name(format)),
      every_samples_(std::max(1L, every_samples)) {}

void SnapshotWriter::open(bool append) {
  if (path_.empty()) return;
  if (append) {
    truncate_for_resume(path_, bytes_);
    file_ = std::make_unique<std::ofstream>(path_, std::ios::app);
  } else {
    file_ = std::make_unique<std::ofstream>(path_, std::ios::trunc);
  }
  if (!*file_) throw InputError("cannot write " + path_);
  *file_ << std::setprecision(10);
}

void SnapshotWriter::write(const ParticleState& p, const LeesEdwardsBox& box, long step, double time, double strain) {
  ++frames_;
  if (!file_) return;
  std::ostream& o = *file_;
  const std::size_t n = p.size();
  if (format_ == SnapshotFormat::ExtendedXyz) {
    o << n << '\n'
      << "Lattice=\"" << box.lx << " 0 0 0 " << box.ly << " 0 0 0 " << box.lz << "\" Origin=\"0 0 0\" pbc=\"T T T\" "
      << "Properties=id:I:1:species:I:1:radius:R:1:pos:R:3:velo:R:3:omega:R:3 Time=" << time << " step=" << step
      << " strain=" << strain << " shear_rate=" << box.shear_rate << " lees_edwards_offset=" << box.offset << '\n';
    for (std::size_t i = 0; i < n; ++i) {
      const Body& b = p.body[i];
      o << p.id[i] << ' ' << p.species[i] << ' ' << b.radius << ' ' << b.x << ' ' << b.y << ' ' << b.z << ' ' << b.vx
        << ' ' << b.vy << ' ' << b.vz << ' ' << b.wx << ' ' << b.wy << ' ' << b.wz << '\n';
    }
  } else {
    o << "ITEM: TIMESTEP\n" << step << "\nITEM: NUMBER OF ATOMS\n" << n << "\nITEM: BOX BOUNDS pp pp pp\n0 " << box.lx
      << "\n0 " << box.ly << "\n0 " << box.lz << "\nITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz\n";
    for (std::size_t i = 0; i < n; ++i) {
      const Body& b = p.body[i];
      o << p.id[i] + 1 << ' ' << p.species[i] + 1 << ' ' << b.radius << ' ' << b.x << ' ' << b.y << ' ' << b.z << ' '
        << b.vx << ' ' << b.vy << ' ' << b.vz << ' ' << b.wx << ' ' << b.wy << ' ' << b.wz << '\n';
    }
  }
}

void SnapshotWriter::flush() {
  if (file_) file_->flush();
}

void SnapshotWriter::save(BinaryWriter& w) {
  flush();
  bytes_ = file_ ? static_cast<std::uint64_t>(file_->tellp()) : 0;
  w.put(bytes_);
  w.put(frames_);
}

void SnapshotWriter::load(BinaryReader& r) {
  bytes_ = r.get<std::uint64_t>();
  frames_ = r.get<long>();
}

}  // namespace grains
