#include "variant.h"

#include <filesystem>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "pantilt/robot/config_reader.h"

namespace pantilt::apps {

Variant ReadVariant(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!root.IsMap()) throw std::runtime_error(path + ": expected keys controller, label, set");
  robot::RejectDuplicateKeys(root, path);
  Variant v;
  v.source = path;
  v.label = std::filesystem::path(path).stem().string();
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    const std::string where = path + ":" + std::to_string(kv.first.Mark().line + 1);
    if (key == "controller") {
      v.controller = kv.second.as<std::string>();
    } else if (key == "label") {
      v.label = kv.second.as<std::string>();
    } else if (key == "set") {
      if (!kv.second.IsMap()) throw std::runtime_error(where + ": 'set' must map keys to values");
      for (const auto& s : kv.second) {
        if (!s.second.IsScalar()) {
          throw std::runtime_error(where + ": 'set." + s.first.as<std::string>() +
                                   "' must be a single value");
        }
        v.overrides.push_back(s.first.as<std::string>() + "=" + s.second.as<std::string>());
        v.origins[s.first.as<std::string>()] =
            path + ":" + std::to_string(s.first.Mark().line + 1) + " (set)";
      }
    } else {
      throw std::runtime_error(where + ": unknown key '" + key + "' (controller, label, set)");
    }
  }
  if (v.controller.empty()) throw std::runtime_error(path + ": missing key 'controller'");
  return v;
}

std::string VariantYaml(const Variant& v, const std::string& comment) {
  std::ostringstream out;
  std::istringstream lines(comment);
  for (std::string line; std::getline(lines, line);) out << "# " << line << "\n";
  out << "controller: " << v.controller << "\nlabel: " << v.label << "\nset:\n";
  for (const auto& o : v.overrides) {
    const auto eq = o.find('=');
    out << "  " << o.substr(0, eq) << ": " << o.substr(eq + 1) << "\n";
  }
  return out.str();
}

}  // namespace pantilt::apps
