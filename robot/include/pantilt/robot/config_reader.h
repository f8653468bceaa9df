// Strict YAML reading: every value read through here is type-checked, every key not read is an
// error, and every error names the file, the line and the dotted key. A value that came from an
// override names the override's origin instead of a line: "(--set)" for the command line, or
// "best.yaml:4" for a variant file's `set:` entry.
#pragma once

#include <initializer_list>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace pantilt::robot {

class ConfigError final : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Where each override came from, by its dotted key ("controller.servo.K1" -> "best.yaml:4");
// a key not listed came from the command line and reads "(--set)".
using OverrideOrigins = std::map<std::string, std::string>;

// Throws ConfigError "name:line: key 'a.b' is given twice" for a key repeated in one mapping,
// anywhere in the tree (yaml-cpp accepts it, and a lookup finds the first). `path` is the dotted
// key of `node`, "" for the top level. LoadFile and LoadString call it; other YAML readers of the
// project (variant files, sweep specs) call it themselves.
void RejectDuplicateKeys(const YAML::Node& node, const std::string& name,
                         const std::string& path = "");

class ConfigSection final {
 public:
  // Loads a file; overrides are "dotted.key=value" strings applied on top (`--set`).
  static ConfigSection LoadFile(const std::string& path, const std::vector<std::string>& overrides,
                                const OverrideOrigins& origins = {});
  static ConfigSection LoadString(const std::string& text, const std::string& source_name,
                                  const std::vector<std::string>& overrides,
                                  const OverrideOrigins& origins = {});

  bool Has(const std::string& key) const;
  // Whether an override (`--set`, a variant's `set:`) gave this key its value.
  bool Overridden(const std::string& key) const;
  double Number(const std::string& key, double default_value);
  int Integer(const std::string& key, int default_value);
  bool Flag(const std::string& key, bool default_value);
  std::string Text(const std::string& key, const std::string& default_value);
  std::string Choice(const std::string& key, const std::string& default_value,
                     std::initializer_list<const char*> allowed);
  std::vector<double> Numbers(const std::string& key, const std::vector<double>& default_value);
  // [[t0, t1], ...] with t0 <= t1.
  std::vector<std::pair<double, double>> Intervals(const std::string& key);
  // An empty section when absent. Two readers of the same section (the robot layer reads
  // rates.control_hz, the simulator rates.physics_hz) share what was read, so either may call
  // RejectUnknownKeys once both are done.
  ConfigSection Section(const std::string& key);
  std::vector<ConfigSection> List(const std::string& key);

  // Throws for the first key present in the file that nobody read.
  void RejectUnknownKeys() const;
  // "file:line: key 'a.b'" for messages about a value that parsed but makes no sense.
  std::string Where(const std::string& key) const;
  [[noreturn]] void Fail(const std::string& key, const std::string& why) const;

 private:
  struct Source {
    std::string name;
    OverrideOrigins origins;
    std::set<std::string> overridden;  // dotted keys an override set
    std::map<std::string, std::set<std::string>> used;  // by section path
  };
  ConfigSection(const YAML::Node& node, std::string path, std::shared_ptr<Source> source);
  YAML::Node Get(const std::string& key);
  void MarkUsed(const std::string& key) { source_->used[path_].insert(key); }
  std::string Dotted(const std::string& key) const;
  std::string LineOf(const YAML::Node& node, const std::string& dotted_key) const;

  YAML::Node node_;
  std::string path_;
  std::shared_ptr<Source> source_;
};

}  // namespace pantilt::robot
