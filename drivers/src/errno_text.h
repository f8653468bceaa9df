// The text of an errno value for the drivers' error messages.
#pragma once

#include <cstring>
#include <string>

namespace pantilt::drivers::internal {

// std::strerror may format into one buffer shared by all threads (glibc marks it MT-unsafe),
// and the emulator and the drivers run threads; the GNU strerror_r writes into ours or returns
// a static string.
inline std::string ErrnoText(int err) {
  char buffer[256];
  return strerror_r(err, buffer, sizeof buffer);
}

}  // namespace pantilt::drivers::internal
