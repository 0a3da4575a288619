#pragma once
// `grains run` of one scene with GRAINS_SIMD set to a path, for the tests that require both
// paths to step the same trajectory: the time series without its cpu_seconds column.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace grains::testing {

// Writes scene_json to dir/scene.json (dir emptied first) and runs it with GRAINS_SIMD=simd.
inline std::string timeseries_with_simd_path(const std::string& dir, const std::string& scene_json,
                                             const std::string& simd) {
  const std::string scene = dir + "/scene.json";
  if (!std::filesystem::exists(scene)) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    std::ofstream(scene) << scene_json;
  }
  const std::string out = dir + "/" + simd;
  const std::string cmd = "GRAINS_SIMD=" + simd + " " + GRAINS_EXE + " run " + scene + " -q -o " + out + " > /dev/null";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out + "/timeseries.csv");
  std::string text, line;
  int skip = -1;
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    std::string f;
    for (int c = 0; std::getline(fields, f, ','); ++c) {
      if (skip < 0 && f == "cpu_seconds") skip = c;
      if (c != skip) text += f + ",";
    }
    text += "\n";
  }
  EXPECT_GE(skip, 0);
  return text;
}

}  // namespace grains::testing
