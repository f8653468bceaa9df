#include "cli_common.h"

#include <fnmatch.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>
#include <thread>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "git_revision.h"

namespace pantilt::apps {
namespace {

namespace fs = std::filesystem;

// A number written in full: "1e3" and "-2" are, "3x", "" and "nan" are not.
bool ParseNumber(const std::string& text, double* value) {
  if (text.empty()) return false;
  char* end = nullptr;
  errno = 0;
  *value = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && errno != ERANGE && std::isfinite(*value);
}

std::string Short(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

}  // namespace

void UseStderrLogger(const char* program) {
  spdlog::set_default_logger(spdlog::stderr_color_mt(program));
}

int ReportErrors(const std::function<int()>& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}

int DefaultJobs() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

std::string GitRevision() { return PANTILT_GIT_REVISION; }

std::string VersionText() {
  return std::string("pantilt_follow ") + PANTILT_VERSION + " (git " + GitRevision() + ")";
}

void StandardFlags(CLI::App& app) {
  app.set_version_flag("--version", VersionText(), "print the version and exit");
  app.option_defaults()->always_capture_default();
  ListRequiredFlags(app);
}

void ListRequiredFlags(CLI::App& app) {
  const CLI::App* self = &app;
  app.footer([self] { return RequiredFlagsLine(*self); });
}

std::string RequiredFlagsLine(const CLI::App& app) {
  std::string names;
  for (const CLI::Option* opt : app.get_options()) {
    if (!opt->get_required()) continue;
    const std::string name = opt->nonpositional() ? opt->get_name(false, true) : opt->get_name(true, false);
    names += (names.empty() ? "" : ", ") + name;
  }
  return "Required: " + (names.empty() ? std::string("none") : names);
}

CLI::Validator FiniteRange(double min, double max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        double v = 0.0;
        if (!ParseNumber(text, &v)) return "'" + text + "' is not a finite number";
        if (v < min || v > max) {
          return "'" + text + "' is outside " + Short(min) + " .. " + Short(max);
        }
        return "";
      },
      "FLOAT in [" + Short(min) + ", " + Short(max) + "]");
}

CLI::Validator PositiveSeconds() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0.0;
        if (!ParseNumber(text, &v)) return "'" + text + "' is not a finite number of seconds";
        if (!(v > 0.0)) return "must be positive, got " + text;
        return "";
      },
      "SECONDS > 0");
}

CLI::Validator SecondsOrZero() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        double v = 0.0;
        if (!ParseNumber(text, &v)) return "'" + text + "' is not a finite number of seconds";
        if (v < 0.0) return "must be 0 or more, got " + text;
        return "";
      },
      "SECONDS >= 0");
}

CLI::Validator IntegerRange(long long min, long long max) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        double v = 0.0;
        if (!ParseNumber(text, &v) || v != std::floor(v)) return "'" + text + "' is not an integer";
        if (v < static_cast<double>(min) || v > static_cast<double>(max)) {
          return "'" + text + "' is outside " + std::to_string(min) + " .. " + std::to_string(max);
        }
        return "";
      },
      "INT in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
}

std::uint64_t ParseSeed(const std::string& text, const std::string& flag) {
  const bool digits = !text.empty() && text.size() <= 19 &&
                      text.find_first_not_of("0123456789") == std::string::npos;
  if (digits) {
    const unsigned long long v = std::strtoull(text.c_str(), nullptr, 10);
    if (v <= kMaxSeed) return v;
  }
  throw CLI::ValidationError(flag, "seed '" + text + "' is not a whole number 0 .. 2^63-1");
}

CLI::Validator SeedValue() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        try {
          ParseSeed(text, "seed");
        } catch (const CLI::ValidationError&) {
          return "'" + text + "' is not a whole number 0 .. 2^63-1";
        }
        return "";
      },
      "SEED");
}

std::vector<std::string> ParseList(const std::string& text, const std::string& flag) {
  std::vector<std::string> out;
  std::set<std::string> seen;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    if (item.empty()) throw CLI::ValidationError(flag, "'" + text + "' has an empty item");
    if (!seen.insert(item).second) {
      throw CLI::ValidationError(flag, "'" + item + "' is given twice");
    }
    out.push_back(item);
  }
  if (!text.empty() && text.back() == ',') {
    throw CLI::ValidationError(flag, "'" + text + "' has an empty item");
  }
  return out;
}

std::vector<std::string> ParseListOf(const std::string& text, const std::string& flag,
                                     const std::vector<std::string>& allowed) {
  std::vector<std::string> out = ParseList(text, flag);
  for (const std::string& item : out) {
    if (std::find(allowed.begin(), allowed.end(), item) != allowed.end()) continue;
    std::string known;
    for (const std::string& a : allowed) known += (known.empty() ? "" : ", ") + a;
    throw CLI::ValidationError(flag, "unknown '" + item + "' (known: " + known + ")");
  }
  return out;
}

std::vector<std::uint64_t> ParseSeeds(const std::string& text, const std::string& flag) {
  std::vector<std::uint64_t> out;
  for (const std::string& item : ParseList(text, flag)) out.push_back(ParseSeed(item, flag));
  return out;
}

bool StderrIsTerminal() { return isatty(STDERR_FILENO) == 1; }

void Progress::Update(double done) {
  const double fraction = total_ > 0.0 ? std::clamp(done / total_, 0.0, 1.0) : 1.0;
  const bool terminal = StderrIsTerminal();
  const int step = static_cast<int>(fraction * (terminal ? 100.0 : 10.0));
  if (step == shown_) return;
  shown_ = step;
  if (terminal) {
    std::fprintf(stderr, "\r%s %3d %%", what_.c_str(), step);
  } else {
    std::fprintf(stderr, "%s %d %%\n", what_.c_str(), 10 * step);
  }
  std::fflush(stderr);
}

void Progress::Finish() {
  if (StderrIsTerminal() && shown_ >= 0) std::fprintf(stderr, "\n");
}

OutputFolder::OutputFolder(fs::path dir) : dir_(std::move(dir)) {
  // Remember each level this creates, so that a failed run can take back exactly those.
  std::vector<fs::path> missing;
  for (fs::path p = fs::absolute(dir_); !p.empty() && !fs::exists(p); p = p.parent_path()) {
    missing.push_back(p);
    if (p == p.parent_path()) break;
  }
  std::reverse(missing.begin(), missing.end());
  fs::create_directories(dir_);
  created_ = missing;
  if (!fs::is_directory(dir_)) throw std::runtime_error(dir_.string() + ": not a folder");
}

OutputFolder::~OutputFolder() {
  if (committed_) return;
  std::error_code ec;
  for (const std::string& name : staged_) {
    // Only the files this wrote: a folder at a temporary name is not ours.
    const fs::path tmp = dir_ / ("." + name + ".tmp");
    if (!fs::is_directory(tmp, ec)) fs::remove(tmp, ec);
  }
  // Innermost first; fs::remove takes only an empty folder.
  for (auto d = created_.rbegin(); d != created_.rend(); ++d) fs::remove(*d, ec);
}

fs::path OutputFolder::Stage(const std::string& name) {
  if (std::find(staged_.begin(), staged_.end(), name) == staged_.end()) staged_.push_back(name);
  return dir_ / ("." + name + ".tmp");
}

void OutputFolder::Write(const std::string& name, const std::string& text) {
  const fs::path tmp = Stage(name);
  std::ofstream out(tmp, std::ios::binary);
  out << text;
  if (!out.flush()) throw std::runtime_error("cannot write " + (dir_ / name).string());
}

void OutputFolder::RemoveStale(const std::vector<std::string>& patterns) {
  std::error_code ec;
  std::vector<fs::path> stale;
  for (const auto& entry : fs::directory_iterator(dir_, ec)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    for (const std::string& pattern : patterns) {
      if (fnmatch(pattern.c_str(), name.c_str(), FNM_PERIOD) == 0) stale.push_back(entry.path());
    }
  }
  for (const fs::path& p : stale) fs::remove(p, ec);
}

void OutputFolder::Commit() {
  for (const std::string& name : staged_) {
    if (fs::is_directory(dir_ / name)) {
      throw std::runtime_error((dir_ / name).string() + ": is a folder; cannot write the result " +
                               name + " there");
    }
  }
  for (const std::string& name : staged_) {
    const fs::path tmp = dir_ / ("." + name + ".tmp");
    if (fs::exists(tmp)) fs::rename(tmp, dir_ / name);
  }
  committed_ = true;
}

StagedFile::StagedFile(fs::path path, const std::string& flag) : path_(std::move(path)) {
  try {
    folder_.emplace(fs::absolute(path_).parent_path());
  } catch (const std::exception&) {
    // The check below says why the file cannot be written there.
  }
  RequireWritableFile(path_.string(), flag);
  tmp_ = path_.parent_path() / ("." + path_.stem().string() + ".tmp" + path_.extension().string());
}

StagedFile::~StagedFile() {
  if (committed_) return;
  std::error_code ec;
  if (!fs::is_directory(tmp_, ec)) fs::remove(tmp_, ec);
}  // then folder_ takes back a folder it made, if left empty

void StagedFile::Commit() {
  if (fs::is_directory(path_)) throw std::runtime_error(path_.string() + ": is a folder, not a file");
  if (fs::exists(tmp_)) fs::rename(tmp_, path_);
  committed_ = true;
  if (folder_) folder_->Commit();
}

void WriteFileAtomically(const fs::path& path, const std::string& text) {
  fs::path tmp = path;
  tmp += ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    if (!out.flush()) throw std::runtime_error("cannot write " + path.string());
  }
  fs::rename(tmp, path);
}

void RequireWritableFile(const std::string& path, const std::string& flag) {
  const bool existed = fs::exists(path);
  if (existed && fs::is_directory(path)) {
    throw std::runtime_error(flag + " " + path + ": is a folder, not a file");
  }
  std::ofstream probe(path, std::ios::app);
  if (!probe) {
    throw std::runtime_error(flag + " " + path + ": cannot write (" +
                             std::generic_category().message(errno) + ")");
  }
  probe.close();
  std::error_code ec;
  if (!existed) fs::remove(path, ec);
}

}  // namespace pantilt::apps
