#include "observables/profiles.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <numbers>

#include "forces/observed_pair_loop.hpp"
#include "core/error.hpp"
#include "io/checkpoint.hpp"
#include "stats/block_average.hpp"
#include "stats/gaussian_mixture.hpp"

namespace grains {

void ParticleStress::contact_forces(ParticleState& p, const LeesEdwardsBox& box, NeighborList& list,
                                    const HookeanContact& law, double dt, ContactStepStats& stats) {
  Observer split = observer(p.size());
  observed_pair_loop(p, box, list, law, dt, stats, split);
}

const char* profile_axis_name(ProfileAxis a) { return a == ProfileAxis::Y ? "y" : "z"; }

Profile measure_profile(const ParticleState& p, const LeesEdwardsBox& box, ProfileAxis axis, int bins,
                        const std::vector<Tensor3>* virial, double global_sigma_yy) {
  if (bins < 3) throw InputError("profiles need at least 3 slabs, got " + std::to_string(bins));
  Profile out;
  out.axis = axis;
  const double length = axis == ProfileAxis::Y ? box.ly : box.lz;
  const double width = length / bins;
  out.bin_width = width;
  const double slab_volume = box.volume() / bins;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> solid(bins, 0), sum_y(bins, 0), sum_vx(bins, 0), sum_c(bins, 0), syy(bins, 0), svy(bins, 0);
  std::vector<double> wxy(bins, 0), wyy(bins, 0);
  out.count.assign(bins, 0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Body& b = p.body[i];
    const double coord = axis == ProfileAxis::Y ? b.y : b.z;
    const int k = std::clamp(static_cast<int>(coord / width), 0, bins - 1);
    ++out.count[k];
    solid[k] += 4.0 / 3.0 * std::numbers::pi * b.radius * b.radius * b.radius;
    sum_y[k] += b.y;
    sum_vx[k] += b.vx;
    sum_c[k] += b.vx - box.shear_rate * b.y;
    syy[k] += b.y * b.y;
    svy[k] += b.vx * b.y;
    if (virial) {
      wxy[k] += (*virial)[i][1];  // sum x F_y: sigma_xy = -W_xy / V
      wyy[k] += (*virial)[i][4];  // Sigma_yy = -sigma_yy = W_yy / V
    }
  }
  std::vector<double> mean_y(bins, nan), mean_vx(bins, nan);
  for (int k = 0; k < bins; ++k) {
    const long n = out.count[k];
    out.position.push_back((k + 0.5) * width);
    out.phi.push_back(solid[k] / slab_volume);
    if (n > 0) {
      mean_y[k] = sum_y[k] / n;
      mean_vx[k] = sum_vx[k] / n;
    }
    out.velocity_x.push_back(n > 0 ? sum_c[k] / n : nan);
    out.sigma_xy.push_back(virial ? -wxy[k] / slab_volume : nan);
    out.sigma_yy.push_back(virial ? wyy[k] / slab_volume : nan);
  }
  const double jump = box.shear_rate * box.ly;
  for (int k = 0; k < bins; ++k) {
    double rate = nan;
    if (axis == ProfileAxis::Y) {
      // Neighbours through the Lees-Edwards boundary: the image above is higher by L_y and
      // faster by shear_rate L_y.
      const int up = (k + 1) % bins, down = (k + bins - 1) % bins;
      const double yu = mean_y[up] + (k + 1 == bins ? box.ly : 0.0), vu = mean_vx[up] + (k + 1 == bins ? jump : 0.0);
      const double yd = mean_y[down] - (k == 0 ? box.ly : 0.0), vd = mean_vx[down] - (k == 0 ? jump : 0.0);
      if (yu != yd) rate = (vu - vd) / (yu - yd);
    } else {
      const long n = out.count[k];
      if (n >= 2) {
        const double var = syy[k] / n - mean_y[k] * mean_y[k];
        if (var > 0) rate = (svy[k] / n - mean_y[k] * mean_vx[k]) / var;
      }
    }
    out.shear_rate.push_back(rate);
    out.inertial_number.push_back(global_sigma_yy > 0 ? rate / std::sqrt(global_sigma_yy) : nan);
  }
  return out;
}

ProfileRecorder::ProfileRecorder(const Scene::ProfileSettings& settings, double sample_every_strain, std::string out_dir)
    : settings_(settings), out_dir_(std::move(out_dir)) {
  every_samples_ = std::max(1L, std::lround(settings.every_strain / sample_every_strain));
  if (settings.y) series_.push_back(Series{ProfileAxis::Y, {}, {}, nullptr, 0});
  if (settings.z) series_.push_back(Series{ProfileAxis::Z, {}, {}, nullptr, 0});
}

ProfileRecorder::~ProfileRecorder() = default;

std::string ProfileRecorder::path(const Series& s) const {
  return out_dir_ + "/profiles_" + profile_axis_name(s.axis) + ".csv";
}

void ProfileRecorder::open(bool append) {
  if (out_dir_.empty()) return;
  for (Series& s : series_) {
    const std::string file = path(s);
    if (append) {
      truncate_for_resume(file, s.bytes);
      s.file = std::make_unique<std::ofstream>(file, std::ios::app);
    } else {
      s.file = std::make_unique<std::ofstream>(file, std::ios::trunc);
      const char* sep = "";
      for (const char* c : kProfileColumns) {
        *s.file << sep << c;
        sep = ",";
      }
      *s.file << "\n";
    }
    if (!*s.file) throw InputError("cannot write " + file);
    *s.file << std::setprecision(10);
  }
}

namespace {
void cell(std::ostream& o, double v) {
  o << ',';
  if (std::isfinite(v)) o << v;  // empty: an empty slab (NULL in the store)
}
}  // namespace

void ProfileRecorder::record(const ParticleState& p, const LeesEdwardsBox& box, const std::vector<Tensor3>* virial,
                             long step, double strain, bool measured, double global_sigma_yy, double global_sigma_xy) {
  for (Series& s : series_) {
    const Profile pr = measure_profile(p, box, s.axis, settings_.bins, virial, global_sigma_yy);
    if (s.file) {
      std::ostream& o = *s.file;
      for (int k = 0; k < settings_.bins; ++k) {
        o << step << ',' << strain << ',' << (measured ? 1 : 0) << ',' << k;
        cell(o, pr.position[k]);
        o << ',' << pr.count[k];
        for (double v : {pr.phi[k], pr.velocity_x[k], pr.shear_rate[k], pr.inertial_number[k], pr.sigma_xy[k],
                         pr.sigma_yy[k]})
          cell(o, v);
        o << '\n';
      }
    }
    if (!measured) continue;
    const std::vector<double>& v = s.axis == ProfileAxis::Y ? pr.inertial_number : pr.sigma_xy;
    s.values.insert(s.values.end(), v.begin(), v.end());
    s.global.push_back(s.axis == ProfileAxis::Y
                           ? (global_sigma_yy > 0 ? box.shear_rate / std::sqrt(global_sigma_yy) : NAN)
                           : global_sigma_xy);
  }
}

void ProfileRecorder::flush() {
  for (Series& s : series_)
    if (s.file) s.file->flush();
}

nlohmann::json banding_verdict(const std::vector<double>& values, int bins, ProfileAxis axis,
                               const std::vector<double>& global) {
  nlohmann::json out;
  out["quantity"] = axis == ProfileAxis::Y ? "inertial_number" : "sigma_xy";
  out["bins"] = bins;
  const std::size_t samples = bins > 0 ? values.size() / bins : 0;
  out["samples"] = samples;
  std::vector<double> finite;
  std::vector<double> spatial_mean;  // per sample: the mean over slabs (for the pooled inefficiency)
  std::vector<double> time_mean(bins, 0.0);
  std::vector<long> time_count(bins, 0);
  for (std::size_t t = 0; t < samples; ++t) {
    double s = 0;
    long n = 0;
    for (int k = 0; k < bins; ++k) {
      const double v = values[t * bins + k];
      if (!std::isfinite(v)) continue;
      finite.push_back(v);
      s += v;
      ++n;
      time_mean[k] += v;
      ++time_count[k];
    }
    if (n > 0) spatial_mean.push_back(s / n);
  }
  nlohmann::json profile = nlohmann::json::array();
  for (int k = 0; k < bins; ++k) profile.push_back(time_count[k] ? nlohmann::json(time_mean[k] / time_count[k]) : nlohmann::json());
  out["time_averaged_profile"] = profile;
  std::vector<double> g;
  for (double v : global)
    if (std::isfinite(v)) g.push_back(v);
  if (!g.empty()) {
    const BlockEstimate e = block_average(g);
    out["global"] = {{"mean", e.mean}, {"stderr", e.stderr_}};
  }
  if (finite.size() < 10 || spatial_mean.size() < 4) {
    out["bands_formed"] = false;
    out["reason"] = "too few measured profile values (" + std::to_string(finite.size()) + ")";
    return out;
  }
  // Inefficiency of the pooled space-time sample: n_total SE(mean)^2 / var, with SE from block
  // averaging the per-sample spatial means (carries the spatial and the temporal correlation).
  double m = 0, var = 0;
  for (double v : finite) m += v;
  m /= finite.size();
  for (double v : finite) var += (v - m) * (v - m);
  var /= finite.size();
  const BlockEstimate se = block_average(spatial_mean);
  const double g_pooled = var > 0 ? std::max(1.0, finite.size() * se.stderr_ * se.stderr_ / var) : 1.0;
  try {
    PeakOptions o;
    o.inefficiency = g_pooled;
    const PeakAnalysis a = analyse_peaks(finite, o);
    out["values"] = finite.size();
    out["inefficiency"] = a.inefficiency;
    out["effective_samples"] = a.effective_samples;
    out["criterion"] = criterion_name(a.criterion);
    out["criterion_one"] = a.criterion_one;
    out["criterion_two"] = a.criterion_two;
    out["components"] = a.chosen_components;
    nlohmann::json comps = nlohmann::json::array();
    for (const GaussianComponent& c : a.chosen().components)
      comps.push_back({{"weight", c.weight}, {"mean", c.mean}, {"sigma", c.sigma}});
    out["fit"] = comps;
    nlohmann::json peaks = nlohmann::json::array();
    for (std::size_t k = 0; k < a.peaks.size(); ++k)
      peaks.push_back({{"value", a.peaks[k]}, {"stderr", std::isfinite(a.peak_stderr[k]) ? nlohmann::json(a.peak_stderr[k]) : nlohmann::json()}});
    out["peaks"] = peaks;
    // Bands are two values side by side: a bimodal histogram is not enough (a box that switches
    // as a whole between two states has one too). Count the samples in which at least a quarter
    // of the slabs sit on each side of the density minimum between the peaks.
    out["histogram_bimodal"] = a.bistable();
    bool bands = false;
    if (a.bistable()) {
      const MixtureFit& fit = a.chosen();
      double split = 0.5 * (a.peaks[0] + a.peaks[1]), lowest = INFINITY;
      for (int k = 1; k < 200; ++k) {
        const double x = a.peaks[0] + (a.peaks[1] - a.peaks[0]) * k / 200.0, d = fit.density(x);
        if (d < lowest) {
          lowest = d;
          split = x;
        }
      }
      const long need = std::max(1L, static_cast<long>(std::ceil(0.25 * bins)));
      long coexisting = 0;
      for (std::size_t t = 0; t < samples; ++t) {
        long below = 0, above = 0;
        for (int k = 0; k < bins; ++k) {
          const double v = values[t * bins + k];
          if (std::isfinite(v)) (v < split ? below : above) += 1;
        }
        coexisting += below >= need && above >= need;
      }
      const double fraction = samples ? static_cast<double>(coexisting) / samples : 0.0;
      out["split"] = split;
      out["coexistence_fraction"] = fraction;
      out["low_band"] = a.peaks[0];
      out["high_band"] = a.peaks[1];
      out["bimodal_fraction"] = a.bimodal_fraction;
      bands = fraction >= 0.5;
    }
    out["bands_formed"] = bands;
  } catch (const std::invalid_argument& e) {
    out["bands_formed"] = false;
    out["reason"] = e.what();
  }
  return out;
}

nlohmann::json ProfileRecorder::banding_summary() const {
  nlohmann::json out = nlohmann::json::object();
  for (const Series& s : series_) {
    nlohmann::json v = banding_verdict(s.values, settings_.bins, s.axis, s.global);
    v["every_strain"] = settings_.every_strain;
    v["stress_part"] = "contact";
    out[profile_axis_name(s.axis)] = v;
  }
  return out;
}

void ProfileRecorder::save(BinaryWriter& w) {
  for (Series& s : series_) {
    if (s.file) s.file->flush();
    s.bytes = s.file ? static_cast<std::uint64_t>(s.file->tellp()) : 0;
    w.put(s.bytes);
    w.put_vector(s.values);
    w.put_vector(s.global);
  }
}

void ProfileRecorder::load(BinaryReader& r) {
  for (Series& s : series_) {
    s.bytes = r.get<std::uint64_t>();
    r.get_vector(s.values);
    r.get_vector(s.global);
  }
}

}  // namespace grains
