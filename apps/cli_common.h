// What every program's command line shares: logging, the error exit, --version, the validators
// of numbers, seeds and lists (one place for each rule), progress only for a person watching,
// and output folders that never hold a half-written result.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace pantilt::apps {

// Logs go to stderr so that stdout carries only the program's results.
void UseStderrLogger(const char* program);
// Runs the program body; an exception becomes one error line and exit code 1.
int ReportErrors(const std::function<int()>& body);
int DefaultJobs();  // all cores

// "pantilt_follow 0.1.0 (git 1234abcd5678)": the project's version and the build's revision.
std::string VersionText();
std::string GitRevision();
// Call right after constructing the app, before adding options: --version, every option's
// default shown in --help (an option with no default shows none: its description then says
// "(default: ...)" in words), and a last help line "Required: --a, --b" (or "Required: none")
// naming the required flags. tests/apps/help_test.sh holds every program to this.
void StandardFlags(CLI::App& app);
// The help line naming `app`'s required flags and arguments, as the last line of its --help
// (StandardFlags installs it; call it for each subcommand too).
std::string RequiredFlagsLine(const CLI::App& app);
void ListRequiredFlags(CLI::App& app);

// Validators with short messages (CLI11's Range and NonNegativeNumber print DBL_MAX in full,
// and pass NaN).
CLI::Validator PositiveSeconds();  // a finite duration > 0
CLI::Validator SecondsOrZero();    // a finite duration >= 0 (0: no limit)
CLI::Validator FiniteRange(double min, double max);
CLI::Validator IntegerRange(long long min, long long max);
CLI::Validator SeedValue();        // 0 .. kMaxSeed, digits only

// Seeds are unsigned 64-bit in the simulator; the command lines stop at 2^63 - 1 so that a
// seed never wraps when a program adds a run index to it.
constexpr std::uint64_t kMaxSeed = 9223372036854775807ull;
std::uint64_t ParseSeed(const std::string& text, const std::string& flag);
// "1,2,5": no empty item, no repeat, each a seed.
std::vector<std::uint64_t> ParseSeeds(const std::string& text, const std::string& flag);
// "servo,mpc": no empty item, no repeat (a repeat would run, and count, the same thing twice).
std::vector<std::string> ParseList(const std::string& text, const std::string& flag);
// ParseList, each item one of `allowed`.
std::vector<std::string> ParseListOf(const std::string& text, const std::string& flag,
                                     const std::vector<std::string>& allowed);

// Progress bars and carriage returns only when stderr is a terminal; a log file gets one line
// per unit of work instead.
bool StderrIsTerminal();

// Progress of one long run, as a fraction of `total` (e.g. simulated seconds): redrawn in place
// on a terminal, one line per tenth otherwise.
class Progress {
 public:
  Progress(std::string what, double total) : what_(std::move(what)), total_(total) {}
  void Update(double done);
  void Finish();

 private:
  std::string what_;
  double total_;
  int shown_ = -1;  // last percentage (terminal) or tenth (log) shown
};

// An output folder a program fills. Files are written under a temporary name and renamed when
// the run commits, so a failed run leaves no file that looks like a result; a folder the program
// created and left empty is removed again. Files it did not write are never touched, except the
// ones named to RemoveStale (outputs this program owns that this run does not make).
class OutputFolder {
 public:
  explicit OutputFolder(std::filesystem::path dir);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::filesystem::path& path() const { return dir_; }
  // The temporary path to write `name` to; Commit renames it to dir/name.
  std::filesystem::path Stage(const std::string& name);
  // Stage + write + check the write.
  void Write(const std::string& name, const std::string& text);
  // Removes the files matching these glob patterns ("fig5_*.png").
  void RemoveStale(const std::vector<std::string>& patterns);
  // Renames every staged file to its name. Checks first that no target is a folder, so that a
  // commit that cannot complete renames nothing.
  void Commit();

 private:
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> created_;  // folders this made, outermost first
  std::vector<std::string> staged_;
  bool committed_ = false;
};

// One output file at a path the user named with `flag` (e.g. --video): its folder is created
// if missing (and taken back, like an OutputFolder's, if the run fails), the path is checked
// writable now (RequireWritableFile), the file is written at Path(), a temporary name beside it
// with the same extension (OpenCV picks the container by it), and Commit renames it onto the
// named path. Without a Commit the temporary file is removed again.
class StagedFile {
 public:
  StagedFile(std::filesystem::path path, const std::string& flag);
  ~StagedFile();
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;

  const std::filesystem::path& Path() const { return tmp_; }
  void Commit();

 private:
  std::optional<OutputFolder> folder_;
  std::filesystem::path path_, tmp_;
  bool committed_ = false;
};

// Writes `text` to path.tmp and renames it over path (a reader never sees half a file).
void WriteFileAtomically(const std::filesystem::path& path, const std::string& text);
// Throws "FLAG PATH: cannot write (why)" unless a file can be created at `path` now. The probe
// file is removed again unless the path already existed (then it is opened for append only).
void RequireWritableFile(const std::string& path, const std::string& flag);

}  // namespace pantilt::apps
