#include "plot_runner.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace pantilt::apps {
namespace {

namespace fs = std::filesystem;

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// The scripts travel with the programs (build/bin, and <prefix>/bin once installed); no
// source-tree path is compiled in.
fs::path FindScript(const std::string& script) {
  std::error_code ec;
  const fs::path exe_dir = fs::read_symlink("/proc/self/exe", ec).parent_path();
  if (fs::is_regular_file(exe_dir / script)) return exe_dir / script;
  throw std::runtime_error("plot script " + script + " not found next to the program in " +
                           exe_dir.string());
}

std::string FindPython() {
  for (const char* candidate : {"/usr/bin/python3", "python3"}) {
    const std::string probe = std::string(candidate) +
                              " -c 'import numpy, matplotlib' >/dev/null 2>&1";
    if (std::system(probe.c_str()) == 0) return candidate;
  }
  throw std::runtime_error(
      "no Python with numpy and matplotlib: run scripts/setup.sh (installs python3-matplotlib "
      "for /usr/bin/python3), or pass --no-plots");
}

}  // namespace

std::vector<std::string> FollowSimPlots() { return {"figure5.png", "fig5_*.png", "paths.png"}; }

void RunPlotScript(const std::string& script, const std::vector<std::string>& args) {
  std::string cmd = FindPython() + " " + Quote(FindScript(script).string());
  for (const auto& a : args) cmd += " " + Quote(a);
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("plot script failed: " + cmd);
}

}  // namespace pantilt::apps
