#pragma once
// grains query: jobs or ensemble averages from a campaign store, filtered by small
// expressions over parameters and results, with chosen columns, as a table, CSV or JSON.
//
// Names (columns and filters):
//   parameters  an axis name (shear_rate), seed, or any dotted scene path (protocol.phi)
//   results     a quantity of summary.json (mu, sigma_yy, phi, ...; I = inertial_number):
//               its mean with its error; q.stderr, q.effective_samples, q.correlation_strain,
//               q.converged, q.mean for one field; result.q when an axis has the same name
//   job fields  job_id, state, attempts, host, code_version, error, started_at, ended_at,
//               state_point_id, and the cost: wall_seconds, cpu_seconds, steps, samples,
//               strain, n_particles, steps_per_second, neighbor_builds, threads
//   ensemble    n (realisations averaged)
// An axis name wins over a quantity of the same name (phi is the imposed volume fraction
// when phi is an axis; result.phi is the measured one).
// Filters are NAME OP VALUE with OP one of = != < <= > >=; numbers compare with a relative
// tolerance of 1e-9 for = and !=; job_id=PREFIX matches a prefix. With --ensemble, filters on
// quantities apply to the averages and all others to the jobs averaged.
#include <optional>
#include <string>
#include <vector>

#include "campaign/ensemble.hpp"
#include "campaign/store.hpp"

namespace grains::campaign {

struct QueryOptions {
  std::vector<std::string> where;    // each may hold several filters joined by "and" or ","
  std::vector<std::string> columns;  // empty: the defaults
  bool ensemble = false;
  EnsembleError error_rule = EnsembleError::Larger;  // --ensemble: the standard error's rule (ensemble.hpp)
  std::string format = "table";      // table | csv | json
  std::optional<std::string> campaign;  // only this campaign's jobs
};

struct QueryCell {
  enum class Kind { Null, Integer, Real, Text } kind = Kind::Null;
  std::int64_t integer = 0;
  double real = 0;
  std::string text;
  std::optional<double> error;  // results: the standard error that goes with the mean
  bool is_number() const { return kind == Kind::Integer || kind == Kind::Real; }
  double number() const { return kind == Kind::Integer ? static_cast<double>(integer) : real; }
};

struct QueryColumn {
  std::string label;     // as asked for
  bool has_error = false;  // a result's mean: printed with its error (CSV/JSON: label_stderr)
};

struct QueryResult {
  std::vector<QueryColumn> columns;
  std::vector<std::vector<QueryCell>> rows;
};

// Throws InputError naming the bad column or filter and what is allowed.
QueryResult run_query(Store& store, const QueryOptions& options);
std::string format_query(const QueryResult& result, const std::string& format);

}  // namespace grains::campaign
