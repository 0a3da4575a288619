#include "campaign/text_table.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>

namespace grains::campaign {

namespace {
// Display width: UTF-8 continuation bytes take no column.
std::size_t width(const std::string& s) {
  return static_cast<std::size_t>(std::count_if(s.begin(), s.end(), [](char c) {
    return (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  }));
}

std::string printf_text(const char* fmt, int precision, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, precision, v);
  return buf;
}
}  // namespace

std::string TextTable::render(const std::string& indent) const {
  std::vector<std::size_t> w(header.size(), 0);
  for (std::size_t c = 0; c < header.size(); ++c) w[c] = width(header[c]);
  for (const auto& r : rows)
    for (std::size_t c = 0; c < r.size() && c < w.size(); ++c) w[c] = std::max(w[c], width(r[c]));
  auto line = [&](const std::vector<std::string>& cells) {
    std::string out = indent;
    for (std::size_t c = 0; c < w.size(); ++c) {
      const std::string& s = c < cells.size() ? cells[c] : std::string();
      const std::string pad(w[c] - std::min(w[c], width(s)), ' ');
      const bool right = c < right_align.size() && right_align[c];
      out += right ? pad + s : s + (c + 1 < w.size() ? pad : "");
      if (c + 1 < w.size()) out += "  ";
    }
    while (!out.empty() && out.back() == ' ') out.pop_back();
    return out + "\n";
  };
  std::string out = line(header);
  std::vector<std::string> rule;
  for (std::size_t c = 0; c < w.size(); ++c) rule.push_back(std::string(w[c], '-'));
  out += line(rule);
  for (const auto& r : rows) out += line(r);
  return out;
}

std::string exact_number(double v) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

std::string short_number(double v) { return printf_text("%.*g", 6, v); }

std::string with_error(double mean, std::optional<double> err) {
  if (!std::isfinite(mean)) return exact_number(mean);
  // An error below 1e-12 of the mean is rounding in a set value's statistics (a constant
  // series' scatter), not a measured uncertainty: the mean alone, not 13 digits of it.
  if (!err || !std::isfinite(*err) || *err <= 0 || *err <= 1e-12 * std::fabs(mean)) return short_number(mean);
  const int err_exp = static_cast<int>(std::floor(std::log10(*err)));
  const int decimals = 1 - err_exp;  // two significant digits of the error
  const double a = std::fabs(mean);
  if (decimals >= 0 && decimals <= 8 && (a == 0 || (a >= 1e-4 && a < 1e6)))
    return printf_text("%.*f", decimals, mean) + " ± " + printf_text("%.*f", decimals, *err);
  if (decimals < 0 && a >= 1 && a < 1e6) return printf_text("%.*f", 0, mean) + " ± " + printf_text("%.*f", 0, *err);
  const int mean_exp = a > 0 ? static_cast<int>(std::floor(std::log10(a))) : err_exp;
  const int digits = std::clamp(mean_exp - err_exp + 1, 1, 12);
  return printf_text("%.*e", digits, mean) + " ± " + printf_text("%.*e", 1, *err);
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

}  // namespace grains::campaign
