// The versions a simulation result depends on, for summary.json: the project's (with the git
// revision) and the numerical libraries' it was built against.
#pragma once

#include <map>
#include <string>

namespace pantilt::apps {

std::map<std::string, std::string> LibraryVersions();

}  // namespace pantilt::apps
