// Rig solver settings, declared once by each solver (rig_solver.h's registry) and used by
// everything that reads, writes or shows them: the map parser and writer
// (correspondence_map.h), batch manifest overrides, `rigcast <cmd> --help` and `rigcast map
// schema --json`, which the Blender add-on reads.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

// A driven joint of the bone and hybrid solvers (the "joints" setting).
struct JointCorrespondence {
  std::string name;  // node name
  bool hinge = false;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();  // unit, the joint's rest frame
  double min_deg = -180, max_deg = 180;             // hinge limits
  bool translate = false;
  std::vector<std::string> markers;  // empty = derived from the skin
};

// The shapes a setting's value can take in a map's "solver" object.
enum class SettingType {
  kNumber,  // a finite number in [min, max]
  kNames,   // an array of non-empty strings (e.g. target names)
  kRanges,  // an object of [lower, upper] pairs by name
  kValues,  // an object of numbers by name
  kJoints,  // an array of joint objects (JointCorrespondence)
};
const char* setting_type_name(SettingType type);  // "number", "names", ...

struct SettingSpec {
  std::string name;  // the key under "solver"
  SettingType type = SettingType::kNumber;
  std::string help;  // one line, for --help, the schema and the add-on's tooltips
  // kNumber only: the default and the allowed range (inclusive).
  double default_number = 0;
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
};

// Setting values by name. A map holds every declared setting: what its file gave, the declared
// default for the rest (SettingSpec::default_number for numbers, empty for the others).
class SolverSettings {
 public:
  double number(const std::string& name) const;  // 0 when not held
  const std::vector<std::string>& names(const std::string& name) const;
  const std::map<std::string, std::pair<double, double>>& ranges(const std::string& name) const;
  const std::map<std::string, double>& values(const std::string& name) const;
  const std::vector<JointCorrespondence>& joints(const std::string& name) const;

  void set_number(const std::string& name, double v) { numbers_[name] = v; }
  void set_names(const std::string& name, std::vector<std::string> v);
  void set_ranges(const std::string& name, std::map<std::string, std::pair<double, double>> v);
  void set_values(const std::string& name, std::map<std::string, double> v);
  void set_joints(const std::string& name, std::vector<JointCorrespondence> v);

  // Sets `spec`'s setting to its declared default.
  void set_default(const SettingSpec& spec);
  // Copies `spec`'s setting from `from` (a batch manifest's override onto a map).
  void assign(const SettingSpec& spec, const SolverSettings& from);

 private:
  std::map<std::string, double> numbers_;
  std::map<std::string, std::vector<std::string>> names_;
  std::map<std::string, std::map<std::string, std::pair<double, double>>> ranges_;
  std::map<std::string, std::map<std::string, double>> values_;
  std::map<std::string, std::vector<JointCorrespondence>> joints_;
};

// Every setting the registered solvers declare, at its default (defined with the registry,
// rig_solver.cpp).
SolverSettings default_solver_settings();

// Reads value `v` of setting `spec` into *out. Errors name `file` and `field` ("solver.l2").
// `markers`, when given, are the map's marker names: a joint's "markers" must be among them.
Status parse_setting(const SettingSpec& spec, const nlohmann::json& v, const std::string& file,
                     const std::string& field, const std::set<std::string>* markers,
                     SolverSettings& out);

// The JSON of `spec`'s setting in `settings`. `old` is what the file held there, so a joint
// keeps the fields rigcast does not know. With `empty_is_null`, an empty name list, range,
// value or joint set gives null (the map writer then leaves the key out).
nlohmann::json setting_json(const SettingSpec& spec, const SolverSettings& settings,
                            const nlohmann::json& old = nullptr, bool empty_is_null = true);

// The declaration as `rigcast map schema --json` prints it: name, type, default, help, and
// min / max for numbers (null when unbounded).
nlohmann::json setting_spec_json(const SettingSpec& spec);

}  // namespace rigcast
