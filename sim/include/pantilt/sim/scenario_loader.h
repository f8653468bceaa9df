// Reading scenarios from YAML. The one place where the world's keys are read (the robot's are
// read by robot/robot_loader.h); sim/README.md lists them with their defaults (the defaults
// themselves are in scenario.h).
#pragma once

#include <string>
#include <vector>

#include "pantilt/robot/config_reader.h"
#include "pantilt/sim/scenario.h"

namespace pantilt::sim {

using robot::ConfigError;
using robot::ConfigSection;

// The folder holding the shipped scenarios: $PANTILT_SCENARIO_DIR if set, else the data folder
// beside the program or under the install prefix (models::FindDataDirectory).
std::string ScenarioDirectory();
// NAME -> <ScenarioDirectory()>/NAME.yaml; an existing file path is returned as it is.
std::string ResolveScenarioPath(const std::string& name_or_path);
// Names of the shipped scenarios, sorted.
std::vector<std::string> ListScenarios();

// The largest run a scenario may ask for: 10^7 control steps (a trace of a few GB; 70 hours at
// 40 Hz) and 10^9 physics steps (hours of computing).
constexpr double kMaxControlSteps = 1e7;
constexpr double kMaxPhysicsSteps = 1e9;

// Throws ConfigError naming file, line and key for any wrong key, type or value.
// `origins` names where overrides came from (a variant file's lines); see ConfigSection.
Scenario LoadScenario(const std::string& name_or_path, const std::vector<std::string>& overrides,
                      const robot::OverrideOrigins& origins = {});
Scenario ParseScenario(ConfigSection root, const std::string& source);

}  // namespace pantilt::sim
