// Runs one of the project's plot scripts with a Python that has numpy and matplotlib.
#pragma once

#include <string>
#include <vector>

namespace pantilt::apps {

// Finds the script next to the running executable (build/bin), else in the source tree's apps/.
// Tries /usr/bin/python3 first (Debian's, where python3-matplotlib installs), then python3 on
// PATH. Throws std::runtime_error with a clear message if none works or the script fails.
// The files plot_follow.py writes into a run folder (glob patterns): follow_sim owns them, and
// removes them when it writes a new trace without plots.
std::vector<std::string> FollowSimPlots();

void RunPlotScript(const std::string& script, const std::vector<std::string>& args);

}  // namespace pantilt::apps
