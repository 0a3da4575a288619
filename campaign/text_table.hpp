#pragma once
// Output helpers shared by query, status and expand: an aligned text table, CSV quoting and
// number formatting (a mean with its error rounded to two significant digits of the error).
#include <optional>
#include <string>
#include <vector>

namespace grains::campaign {

struct TextTable {
  std::vector<std::string> header;
  std::vector<bool> right_align;  // per column (numbers)
  std::vector<std::vector<std::string>> rows;
  std::string render(const std::string& indent = "") const;
};

// Shortest text that reads back as the same double (for CSV and JSON).
std::string exact_number(double v);
// About six significant digits, for tables ("0.001", "1.6e-05").
std::string short_number(double v);
// "0.4211 ± 0.0032", "1.234e-05 ± 3.1e-07"; the mean alone when err is missing, zero or below
// 1e-12 of the mean (rounding).
std::string with_error(double mean, std::optional<double> err);
std::string csv_field(const std::string& s);

}  // namespace grains::campaign
