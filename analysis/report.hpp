#pragma once
// grains analyse: the paper's analyses of a campaign store as tables (text, CSV or JSON).
//   bistability     P(Sigma_xy) of each fixed-volume state point: 1 vs 2 Gaussians, the peaks
//   reconstruction  fixed-volume curves from the fixed-Sigma_yy data, and direct fixed-V runs
//                   compared with them
//   slopes          dmu/dI|Sigma, dphi/dI|Sigma, dphi/dI|gdot, their sign windows, and the check
//                   of dSigma_yy/dgdot|phi = (2 Sigma_yy/gdot)(dphi/dI|Sigma)/(dphi/dI|gdot)
//   banding         local I / local Sigma_xy histograms of the jobs with profiles
#include <optional>
#include <string>
#include <vector>

#include "analysis/bistability.hpp"
#include "analysis/dataset.hpp"

namespace grains::analysis {

struct Cell {
  enum class Kind { Null, Number, Text } kind = Kind::Null;
  double number = 0;
  std::optional<double> error;
  std::string text;
  static Cell num(double v) { return Cell{Kind::Number, v, std::nullopt, ""}; }
  static Cell val(const Value& v) { return Cell{Kind::Number, v.mean, v.stderr_, ""}; }
  static Cell str(std::string s) { return Cell{Kind::Text, 0, std::nullopt, std::move(s)}; }
  static Cell flag(bool b) { return Cell{Kind::Number, b ? 1.0 : 0.0, std::nullopt, ""}; }
};

struct Section {
  std::string name;   // json key / csv section
  std::string title;  // table heading
  std::vector<std::string> columns;
  std::vector<std::vector<Cell>> rows;
  std::vector<std::string> notes;  // printed under the table
};

struct AnalysisOptions {
  std::vector<std::string> what = {"protocol", "bistability", "reconstruction", "slopes", "flow", "banding"};
  Selection selection;
  std::vector<double> phi_targets;  // empty: default_phi_targets
  BistabilityOptions bistability;
  std::string job;                  // banding: only this job (prefix)
  double fit_max_rate = 4e-4;       // flow: the power-law fit over the fixed-volume rates <= this
};

// The sections of the requested analyses. An analysis whose data the store lacks (no
// fixed-volume points, no profiles) throws InputError when asked for alone and is reported as a
// note when part of the default set.
std::vector<Section> run_analyses(campaign::Store& store, const AnalysisOptions& options);

// table: headings and aligned columns (mean ± error); csv: one section (error in <col>_stderr);
// json: {"section": [{column: value, column_stderr: error}, ...], ...}.
std::string format_sections(const std::vector<Section>& sections, const std::string& format);

}  // namespace grains::analysis
