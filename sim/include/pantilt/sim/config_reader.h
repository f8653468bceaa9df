// Strict YAML reading: every value read through here is type-checked, every key not read is an
// error, and every error names the file, the line and the dotted key.
#pragma once

#include <initializer_list>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace pantilt::sim {

class ConfigError final : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ConfigSection final {
 public:
  // Loads a file; overrides are "dotted.key=value" strings applied on top (`--set`).
  static ConfigSection LoadFile(const std::string& path, const std::vector<std::string>& overrides);
  static ConfigSection LoadString(const std::string& text, const std::string& source_name,
                                  const std::vector<std::string>& overrides);

  bool Has(const std::string& key) const;
  double Number(const std::string& key, double default_value);
  int Integer(const std::string& key, int default_value);
  bool Flag(const std::string& key, bool default_value);
  std::string Text(const std::string& key, const std::string& default_value);
  std::string Choice(const std::string& key, const std::string& default_value,
                     std::initializer_list<const char*> allowed);
  std::vector<double> Numbers(const std::string& key, const std::vector<double>& default_value);
  // [[t0, t1], ...] with t0 <= t1.
  std::vector<std::pair<double, double>> Intervals(const std::string& key);
  ConfigSection Section(const std::string& key);  // an empty section when absent
  std::vector<ConfigSection> List(const std::string& key);

  // Throws for the first key present in the file that nobody read.
  void RejectUnknownKeys() const;
  // "file:line: key 'a.b'" for messages about a value that parsed but makes no sense.
  std::string Where(const std::string& key) const;
  [[noreturn]] void Fail(const std::string& key, const std::string& why) const;

 private:
  struct Source {
    std::string name;
  };
  ConfigSection(const YAML::Node& node, std::string path, std::shared_ptr<const Source> source);
  YAML::Node Get(const std::string& key);
  std::string Dotted(const std::string& key) const;
  std::string LineOf(const YAML::Node& node) const;

  YAML::Node node_;
  std::string path_;
  std::shared_ptr<const Source> source_;
  std::set<std::string> used_;
};

}  // namespace pantilt::sim
