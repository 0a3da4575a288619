#pragma once
// A duration for people: "42s", "3m07s", "2h05m", "3d4h"; "?" when unknown (NaN, negative).
#include <cmath>
#include <iomanip>
#include <sstream>
#include <string>

namespace grains {

inline std::string duration_text(double s) {
  if (!std::isfinite(s) || s < 0) return "?";
  std::ostringstream o;
  const long t = static_cast<long>(s + 0.5);
  if (t >= 86400) o << t / 86400 << "d" << (t % 86400) / 3600 << "h";
  else if (t >= 3600) o << t / 3600 << "h" << std::setw(2) << std::setfill('0') << (t % 3600) / 60 << "m";
  else if (t >= 60) o << t / 60 << "m" << std::setw(2) << std::setfill('0') << t % 60 << "s";
  else o << t << "s";
  return o.str();
}

}  // namespace grains
