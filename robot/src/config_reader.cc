#include "pantilt/robot/config_reader.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <yaml-cpp/depthguard.h>

namespace pantilt::robot {
namespace {

// yaml-cpp rejects nesting deeper than its depth guard (so its recursive parser cannot exhaust
// the stack) with the bare message "bad file"; say what is wrong instead.
std::string Why(const YAML::Exception& e) {
  if (const auto* deep = dynamic_cast<const YAML::DeepRecursion*>(&e)) {
    return "nested too deep (yaml-cpp stops at depth " + std::to_string(deep->depth()) + ")";
  }
  return e.msg;
}

std::vector<std::string> SplitDots(const std::string& key) {
  std::vector<std::string> parts;
  std::stringstream in(key);
  std::string part;
  while (std::getline(in, part, '.')) parts.push_back(part);
  return parts;
}

// Returns the dotted key it set.
std::string ApplyOverride(YAML::Node& root, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) {
    throw ConfigError("--set " + assignment + ": expected key=value, e.g. camera.fx_px=300");
  }
  const std::vector<std::string> parts = SplitDots(assignment.substr(0, eq));
  YAML::Node value;
  try {
    value = YAML::Load(assignment.substr(eq + 1));
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set " + assignment + ": value is not YAML: " + Why(e));
  }
  // yaml-cpp nodes are handles: walk with fresh handles, never by re-assigning one.
  std::vector<YAML::Node> chain{root};
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (next.IsDefined() && !next.IsMap()) {
      throw ConfigError("--set " + assignment + ": '" + parts[i] + "' is not a section");
    }
    chain.push_back(next);
  }
  // cppcheck-suppress unreadVariable ; the node is a handle: this writes into root's tree
  chain.back()[parts.back()] = value;
  return assignment.substr(0, eq);
}

}  // namespace

void RejectDuplicateKeys(const YAML::Node& node, const std::string& name,
                         const std::string& path) {
  if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      RejectDuplicateKeys(node[i], name, path + "[" + std::to_string(i) + "]");
    }
    return;
  }
  if (!node.IsMap()) return;
  // yaml-cpp keeps both entries of a repeated key and a lookup finds the first: the second,
  // usually the intended edit, would be ignored without a word.
  std::map<std::string, int> first_line;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) continue;  // RejectUnknownKeys names a non-scalar key
    const std::string key = kv.first.Scalar();
    const std::string dotted = path.empty() ? key : path + "." + key;
    const int line = kv.first.Mark().line + 1;
    const auto [it, fresh] = first_line.emplace(key, line);
    if (!fresh) {
      throw ConfigError(name + ":" + std::to_string(line) + ": key '" + dotted +
                        "' is given twice (first at line " + std::to_string(it->second) + ")");
    }
    RejectDuplicateKeys(kv.second, name, dotted);
  }
}

namespace {

YAML::Node ParseWithLine(const std::string& text, const std::string& name) {
  try {
    YAML::Node root = YAML::Load(text);
    RejectDuplicateKeys(root, name, "");
    if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
    if (!root.IsMap()) {
      throw ConfigError(name + ":" + std::to_string(root.Mark().line + 1) +
                        ": the top level must be a mapping of keys");
    }
    return root;
  } catch (const YAML::Exception& e) {
    throw ConfigError(name + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " +
                      Why(e));
  }
}

}  // namespace

// yaml-cpp's Node has no move constructor: it is a handle, copied once here.
ConfigSection::ConfigSection(const YAML::Node& node, std::string path,
                             std::shared_ptr<Source> source)
    : node_(node), path_(std::move(path)), source_(std::move(source)) {}

ConfigSection ConfigSection::LoadFile(const std::string& path,
                                      const std::vector<std::string>& overrides,
                                      const OverrideOrigins& origins) {
  if (std::filesystem::is_directory(path)) {
    throw ConfigError(path + ": is a folder; give a YAML file or a shipped name");
  }
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open the file");
  std::stringstream text;
  text << in.rdbuf();
  return LoadString(text.str(), path, overrides, origins);
}

ConfigSection ConfigSection::LoadString(const std::string& text, const std::string& source_name,
                                        const std::vector<std::string>& overrides,
                                        const OverrideOrigins& origins) {
  YAML::Node root = ParseWithLine(text, source_name);
  auto source = std::make_shared<Source>(Source{source_name, origins, {}, {}});
  for (const auto& o : overrides) source->overridden.insert(ApplyOverride(root, o));
  return ConfigSection(root, "", std::move(source));
}

std::string ConfigSection::Dotted(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

std::string ConfigSection::LineOf(const YAML::Node& node, const std::string& dotted_key) const {
  // An overridden value's node carries the mark of its own little YAML text (line 1), and a
  // key an override created has none: both name the override instead.
  const YAML::Mark mark = node.Mark();
  if (mark.is_null() || source_->overridden.count(dotted_key) != 0) {
    const auto origin = source_->origins.find(dotted_key);
    if (origin != source_->origins.end()) return origin->second;
    return source_->name + " (--set)";
  }
  return source_->name + ":" + std::to_string(mark.line + 1);
}

std::string ConfigSection::Where(const std::string& key) const {
  const YAML::Node child = node_[key];
  return LineOf(child.IsDefined() ? child : node_, child.IsDefined() ? Dotted(key) : path_) +
         ": key '" + Dotted(key) + "'";
}

void ConfigSection::Fail(const std::string& key, const std::string& why) const {
  throw ConfigError(Where(key) + ": " + why);
}

bool ConfigSection::Overridden(const std::string& key) const {
  return source_->overridden.count(Dotted(key)) != 0;
}

bool ConfigSection::Has(const std::string& key) const {
  return node_.IsMap() && node_[key].IsDefined() && !node_[key].IsNull();
}

YAML::Node ConfigSection::Get(const std::string& key) {
  MarkUsed(key);
  return node_[key];
}

double ConfigSection::Number(const std::string& key, double default_value) {
  if (!Has(key)) {
    MarkUsed(key);
    return default_value;
  }
  const YAML::Node n = Get(key);
  double value = 0.0;
  if (!n.IsScalar() || !YAML::convert<double>::decode(n, value) || !std::isfinite(value)) {
    Fail(key, "expected a finite number, got '" + (n.IsScalar() ? n.Scalar() : "a section") + "'");
  }
  return value;
}

int ConfigSection::Integer(const std::string& key, int default_value) {
  const double value = Number(key, default_value);
  if (value != std::floor(value) || std::abs(value) > 1e9) Fail(key, "expected an integer");
  return static_cast<int>(value);
}

bool ConfigSection::Flag(const std::string& key, bool default_value) {
  if (!Has(key)) {
    MarkUsed(key);
    return default_value;
  }
  const YAML::Node n = Get(key);
  bool value = false;
  if (!n.IsScalar() || !YAML::convert<bool>::decode(n, value)) {
    Fail(key, "expected true or false, got '" + (n.IsScalar() ? n.Scalar() : "a section") + "'");
  }
  return value;
}

std::string ConfigSection::Text(const std::string& key, const std::string& default_value) {
  if (!Has(key)) {
    MarkUsed(key);
    return default_value;
  }
  const YAML::Node n = Get(key);
  if (!n.IsScalar()) Fail(key, "expected a string");
  return n.Scalar();
}

std::string ConfigSection::Choice(const std::string& key, const std::string& default_value,
                                  std::initializer_list<const char*> allowed) {
  std::string value = Text(key, default_value);  // not const: the return moves it
  std::string options;
  for (const char* a : allowed) {
    if (value == a) return value;
    options += options.empty() ? a : std::string(", ") + a;
  }
  Fail(key, "'" + value + "' is not one of: " + options);
}

std::vector<double> ConfigSection::Numbers(const std::string& key,
                                           const std::vector<double>& default_value) {
  if (!Has(key)) {
    MarkUsed(key);
    return default_value;
  }
  const YAML::Node n = Get(key);
  if (!n.IsSequence()) Fail(key, "expected a list of numbers, e.g. [0.5, 0.5]");
  std::vector<double> out;
  for (const auto& item : n) {
    double v = 0.0;
    if (!item.IsScalar() || !YAML::convert<double>::decode(item, v) || !std::isfinite(v)) {
      throw ConfigError(LineOf(item, Dotted(key)) + ": key '" + Dotted(key) +
                        "': expected numbers only");
    }
    out.push_back(v);
  }
  return out;
}

std::vector<std::pair<double, double>> ConfigSection::Intervals(const std::string& key) {
  std::vector<std::pair<double, double>> out;
  if (!Has(key)) {
    MarkUsed(key);
    return out;
  }
  const YAML::Node n = Get(key);
  if (!n.IsSequence()) Fail(key, "expected a list of [t0, t1] intervals");
  for (const auto& item : n) {
    double t0 = 0.0, t1 = 0.0;
    const bool ok = item.IsSequence() && item.size() == 2 &&
                    YAML::convert<double>::decode(item[0], t0) &&
                    YAML::convert<double>::decode(item[1], t1) && t0 <= t1;
    if (!ok) {
      throw ConfigError(LineOf(item, Dotted(key)) + ": key '" + Dotted(key) +
                        "': each interval must be [t0, t1] with t0 <= t1");
    }
    out.emplace_back(t0, t1);
  }
  return out;
}

ConfigSection ConfigSection::Section(const std::string& key) {
  if (!Has(key)) {
    MarkUsed(key);
    return ConfigSection(YAML::Node(YAML::NodeType::Map), Dotted(key), source_);
  }
  const YAML::Node n = Get(key);
  if (!n.IsMap()) Fail(key, "expected a section of keys");
  return ConfigSection(n, Dotted(key), source_);
}

std::vector<ConfigSection> ConfigSection::List(const std::string& key) {
  std::vector<ConfigSection> out;
  if (!Has(key)) {
    MarkUsed(key);
    return out;
  }
  const YAML::Node n = Get(key);
  if (!n.IsSequence()) Fail(key, "expected a list");
  for (std::size_t i = 0; i < n.size(); ++i) {
    if (!n[i].IsMap()) {
      throw ConfigError(LineOf(n[i], Dotted(key)) + ": key '" + Dotted(key) + "[" + std::to_string(i) +
                        "]': expected a section of keys");
    }
    out.push_back(ConfigSection(n[i], Dotted(key) + "[" + std::to_string(i) + "]", source_));
  }
  return out;
}

void ConfigSection::RejectUnknownKeys() const {
  if (!node_.IsMap()) return;
  for (const auto& kv : node_) {
    // A list, section or null as a key ("? [a, b]: 1") can name no setting; as<std::string>
    // would throw yaml-cpp's own error, without the file's name.
    if (!kv.first.IsScalar()) {
      throw ConfigError(LineOf(kv.first, path_) + ": key '" + (path_.empty() ? "(top level)" : path_) +
                        "': keys must be plain names, not lists, sections or null");
    }
    const std::string key = kv.first.Scalar();
    const auto used = source_->used.find(path_);
    if (used == source_->used.end() || used->second.count(key) == 0) {
      throw ConfigError(LineOf(kv.first, Dotted(key)) + ": unknown key '" + Dotted(key) + "'");
    }
  }
}

}  // namespace pantilt::robot
