// The engine's folders form layers: no two folders include each other, directly or through
// others (issue 16: "No two folders of engine/ include each other"). Read from the sources, so a
// new #include that closes a cycle fails here, naming it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

// folder -> the other engine folders its files include
std::map<std::string, std::set<std::string>> folder_includes() {
  const fs::path engine = fs::path(GRAINS_SOURCE_DIR) / "engine";
  std::set<std::string> folders;
  for (const auto& e : fs::directory_iterator(engine))
    if (e.is_directory()) folders.insert(e.path().filename().string());
  std::map<std::string, std::set<std::string>> out;
  static const std::regex inc(R"re(^\s*#\s*include\s+"([a-z_0-9]+)/)re");
  for (const std::string& f : folders) {
    out[f];
    for (const auto& e : fs::recursive_directory_iterator(engine / f)) {
      if (!e.is_regular_file()) continue;
      std::ifstream in(e.path());
      std::string line;
      std::smatch m;
      while (std::getline(in, line))
        if (std::regex_search(line, m, inc) && m[1] != f && folders.count(m[1])) out[f].insert(m[1]);
    }
  }
  return out;
}

TEST(EngineLayering, NoFolderDependsOnItselfThroughOthers) {
  const auto deps = folder_includes();
  ASSERT_GE(deps.size(), 10u);  // contact, core, forces, integrate, lubrication, neighbor, ...
  ASSERT_TRUE(deps.count("forces") && deps.count("contact") && deps.count("lubrication"));
  for (const auto& [start, direct] : deps) {
    // Depth-first from each folder; reaching it again is a cycle, printed as a path.
    std::vector<std::vector<std::string>> stack;
    for (const std::string& d : direct) stack.push_back({start, d});
    std::set<std::string> seen;
    while (!stack.empty()) {
      const std::vector<std::string> path = stack.back();
      stack.pop_back();
      const std::string& at = path.back();
      if (at == start) {
        std::string text;
        for (const std::string& p : path) text += (text.empty() ? "" : " -> ") + p;
        ADD_FAILURE() << "include cycle between engine folders: " << text;
        break;
      }
      if (!seen.insert(at).second) continue;
      const auto it = deps.find(at);
      if (it == deps.end()) continue;
      for (const std::string& d : it->second) {
        std::vector<std::string> next = path;
        next.push_back(d);
        stack.push_back(std::move(next));
      }
    }
  }
  // The contact law is a pure kernel: it needs nothing but core.
  EXPECT_EQ(deps.at("contact"), std::set<std::string>{"core"});
  // The pair loop does not call the integrator: a fused kick is its write-out's epilogue, on the
  // particles' own arithmetic (state/half_kick.hpp).
  EXPECT_FALSE(deps.at("forces").count("integrate"));
}

}  // namespace
