#include "rigcast/retarget/rig_solver.h"

namespace rigcast {

Expected<std::unique_ptr<RigSolver>> make_blendshape_rig_solver(const RigBinding& binding);
Expected<std::unique_ptr<RigSolver>> make_bone_rig_solver(const RigBinding& binding);
Expected<std::unique_ptr<RigSolver>> make_hybrid_rig_solver(const RigBinding& binding);
std::vector<SettingSpec> blendshape_solver_settings();
std::vector<SettingSpec> bone_solver_settings();
std::vector<SettingSpec> hybrid_solver_settings();

namespace {

std::vector<RigSolverEntry>& registry() {
  static std::vector<RigSolverEntry> r = {
      {"blendshape", "bounded least squares on the morph targets", &make_blendshape_rig_solver,
       blendshape_solver_settings()},
      {"bone", "joint rotations through linear-blend skinning (hinge limits)",
       &make_bone_rig_solver, bone_solver_settings()},
      {"hybrid", "bones first (e.g. the jaw), then blendshapes on what remains",
       &make_hybrid_rig_solver, hybrid_solver_settings()},
  };
  return r;
}

bool same_meaning(const SettingSpec& a, const SettingSpec& b) {
  return a.type == b.type && a.default_number == b.default_number && a.min == b.min &&
         a.max == b.max;
}

}  // namespace

const std::vector<RigSolverEntry>& rig_solver_registry() { return registry(); }

Status add_rig_solver(RigSolverEntry entry) {
  if (entry.type.empty() || !entry.make)
    return InvalidInput("solver: expected a type and a factory");
  for (size_t i = 0; i < entry.settings.size(); ++i) {
    const std::string& n = entry.settings[i].name;
    if (n.empty() || n == "type")
      return InvalidInput("solver type '" + entry.type + "': setting '" + n +
                          "': expected a name other than '' and 'type'");
    for (size_t j = 0; j < i; ++j)
      if (entry.settings[j].name == n)
        return InvalidInput("solver type '" + entry.type + "': setting '" + n +
                            "': expected each name once, found it twice");
  }
  for (const RigSolverEntry& e : registry()) {
    if (e.type == entry.type)
      return InvalidInput("solver type '" + entry.type +
                          "': expected a new type, found it registered");
    for (const SettingSpec& a : e.settings)
      for (const SettingSpec& b : entry.settings)
        if (a.name == b.name && !same_meaning(a, b))
          return InvalidInput("solver type '" + entry.type + "': setting '" + b.name +
                              "': expected the type, default and range it has for '" + e.type +
                              "'");
  }
  registry().push_back(std::move(entry));
  return Status::Ok();
}

std::vector<SettingSpec> all_solver_settings() {
  std::vector<SettingSpec> all;
  for (const RigSolverEntry& e : registry())
    for (const SettingSpec& s : e.settings) {
      bool have = false;
      for (const SettingSpec& a : all) have = have || a.name == s.name;
      if (!have) all.push_back(s);
    }
  return all;
}

SolverSettings default_solver_settings() {
  SolverSettings s;
  for (const SettingSpec& spec : all_solver_settings()) s.set_default(spec);
  return s;
}

nlohmann::json rig_solver_schema() {
  nlohmann::json solvers = nlohmann::json::array();
  for (const RigSolverEntry& e : registry()) {
    nlohmann::json settings = nlohmann::json::array();
    for (const SettingSpec& s : e.settings) settings.push_back(setting_spec_json(s));
    solvers.push_back({{"type", e.type}, {"description", e.description}, {"settings", settings}});
  }
  return {{"format", "rigcast-map-schema"}, {"version", 1}, {"solvers", solvers}};
}

Expected<std::unique_ptr<RigSolver>> make_rig_solver(const std::string& type,
                                                     const RigBinding& binding) {
  std::string types;
  for (const RigSolverEntry& e : registry()) {
    if (type == e.type) return e.make(binding);
    types += (types.empty() ? "" : ", ") + e.type;
  }
  return InvalidInput("solver type: expected one of " + types + ", found '" + type + "'");
}

}  // namespace rigcast
