#include "rigcast/retarget/rig_solver.h"

namespace rigcast {

Expected<std::unique_ptr<RigSolver>> make_blendshape_rig_solver(const RigBinding& binding);
Expected<std::unique_ptr<RigSolver>> make_bone_rig_solver(const RigBinding& binding);
Expected<std::unique_ptr<RigSolver>> make_hybrid_rig_solver(const RigBinding& binding);

const std::vector<RigSolverEntry>& rig_solver_registry() {
  static const std::vector<RigSolverEntry> registry = {
      {"blendshape", "bounded least squares on the morph targets", &make_blendshape_rig_solver},
      {"bone", "joint rotations through linear-blend skinning (hinge limits)",
       &make_bone_rig_solver},
      {"hybrid", "bones first (e.g. the jaw), then blendshapes on what remains",
       &make_hybrid_rig_solver},
  };
  return registry;
}

Expected<std::unique_ptr<RigSolver>> make_rig_solver(const std::string& type,
                                                     const RigBinding& binding) {
  std::string types;
  for (const RigSolverEntry& e : rig_solver_registry()) {
    if (type == e.type) return e.make(binding);
    types += (types.empty() ? "" : ", ") + std::string(e.type);
  }
  return InvalidInput("solver type: expected one of " + types + ", found '" + type + "'");
}

}  // namespace rigcast
