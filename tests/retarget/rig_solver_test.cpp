// A solver added from outside the library: one factory and one registry call, and its declared
// setting is parsed, range-checked, defaulted, written back, overridden by a batch manifest and
// listed in the schema with nothing else edited.
#include "rigcast/retarget/rig_solver.h"

#include <gtest/gtest.h>

#include <fstream>

#include "rigcast/app/batch_manifest.h"
#include "rigcast/retarget/correspondence_map.h"
#include "test_util.h"

namespace rigcast {
namespace {

// Holds every morph target of the bound mesh at the map's "level".
class LevelSolver : public RigSolver {
 public:
  LevelSolver(int node, int targets, double level) : node_(node), k_(targets), level_(level) {}
  const char* type() const override { return "level"; }
  Status solve(const Eigen::MatrixXd& targets, AnimationClip& clip,
               ClipReport& report) const override {
    WeightChannel w;
    w.node = node_;
    w.values = Eigen::MatrixXd::Constant(k_, targets.cols(), level_);
    clip.weights.push_back(std::move(w));
    report.frames = static_cast<int>(targets.cols());
    return Status::Ok();
  }

 private:
  int node_, k_;
  double level_;
};

Expected<std::unique_ptr<RigSolver>> make_level_solver(const RigBinding& b) {
  return std::unique_ptr<RigSolver>(new LevelSolver(3, 2, b.map->solver.number("level")));
}

// Registered once per process, before any map of these tests is read.
void register_level_solver() {
  static const Status s =
      add_rig_solver({"level",
                      "every target at one level",
                      &make_level_solver,
                      {{"level", SettingType::kNumber, "the weight of every target", 0.25, 0, 1}}});
  ASSERT_TRUE(s.ok()) << s.message();
}

const char* kMap = R"({"format": "rigcast-map", "version": 1, "mesh": "0",
  "markers": [{"name": "A", "vertex": 0}, {"name": "B", "vertex": 1}, {"name": "C", "vertex": 2}],
  "neutral": {"positions": {"A": [0, 0, 0], "B": [1, 0, 0], "C": [0, 1, 0]}},
  "solver": {"type": "level"SOLVER}})";

std::string map_with(const std::string& solver_fields) {
  std::string s = kMap;
  s.replace(s.find("SOLVER"), 6, solver_fields);
  return s;
}

TEST(RigSolverRegistry, ASolverAddedInATestOwnsItsSetting) {
  register_level_solver();
  // Parsed and defaulted from the declaration.
  auto given = parse_correspondence_map(map_with(R"(, "level": 0.5)"), "m.json");
  ASSERT_TRUE(given.ok()) << given.status().message();
  EXPECT_EQ(given->solver.number("level"), 0.5);
  auto absent = parse_correspondence_map(map_with(""), "m.json");
  ASSERT_TRUE(absent.ok()) << absent.status().message();
  EXPECT_EQ(absent->solver.number("level"), 0.25);
  // Range-checked, with the file and field named.
  auto high = parse_correspondence_map(map_with(R"(, "level": 2)"), "m.json");
  ASSERT_FALSE(high.ok());
  EXPECT_EQ(high.status().message(), "m.json: solver.level: expected a number in [0, 1], found 2");
  // Written back (the map's type declares it, so even the default is written).
  EXPECT_EQ(correspondence_map_json(*given)["solver"]["level"], 0.5);
  EXPECT_EQ(correspondence_map_json(*absent)["solver"]["level"], 0.25);
  // A map of another type does not gain the setting.
  auto other = parse_correspondence_map(
      R"({"format": "rigcast-map", "version": 1, "mesh": "0",
          "markers": [{"name": "A", "vertex": 0}], "neutral": {"positions": {"A": [0, 0, 0]}}})",
      "o.json");
  ASSERT_TRUE(other.ok()) << other.status().message();
  EXPECT_FALSE(correspondence_map_json(*other)["solver"].contains("level"));
  // The factory sees it through the binding.
  RigBinding b;
  b.map = &*given;
  auto solver = make_rig_solver("level", b);
  ASSERT_TRUE(solver.ok()) << solver.status().message();
  AnimationClip clip;
  ClipReport report;
  ASSERT_TRUE((*solver)->solve(Eigen::MatrixXd::Zero(9, 4), clip, report).ok());
  ASSERT_EQ(clip.weights.size(), 1u);
  EXPECT_EQ(clip.weights[0].values, Eigen::MatrixXd::Constant(2, 4, 0.5));
  // Listed in the schema with its declaration.
  bool listed = false;
  const nlohmann::json schema = rig_solver_schema();
  for (const auto& e : schema["solvers"])
    if (e["type"] == "level") {
      listed = true;
      ASSERT_EQ(e["settings"].size(), 1u);
      EXPECT_EQ(e["settings"][0]["name"], "level");
      EXPECT_EQ(e["settings"][0]["default"], 0.25);
      EXPECT_EQ(e["settings"][0]["min"], 0.0);
      EXPECT_EQ(e["settings"][0]["max"], 1.0);
    }
  EXPECT_TRUE(listed);
}

TEST(RigSolverRegistry, ABatchManifestOverridesADeclaredSetting) {
  register_level_solver();
  test::TempDir dir;
  const std::string manifest = dir.file("batch.json");
  std::ofstream(manifest) << R"({"characters": [{"name": "c", "file": "c.glb", "map": "m.json",
      "solver": {"type": "level", "level": 0.75}}], "lines": [{"take": "t.c3d"}]})";
  auto m = load_batch_manifest(manifest);
  ASSERT_TRUE(m.ok()) << m.status().message();
  ASSERT_EQ(m->characters.size(), 1u);
  EXPECT_EQ(m->characters[0].solver_keys, std::set<std::string>{"level"});
  EXPECT_EQ(m->characters[0].solver.number("level"), 0.75);
  std::ofstream(manifest) << R"({"characters": [{"name": "c", "file": "c.glb", "map": "m.json",
      "solver": {"level": -1}}], "lines": [{"take": "t.c3d"}]})";
  auto bad = load_batch_manifest(manifest);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("characters[0].solver.level: expected a number in [0, 1]"),
            std::string::npos)
      << bad.status().message();
}

TEST(RigSolverRegistry, ConflictingOrRepeatedDeclarationsAreRefused) {
  register_level_solver();
  auto none = [](const RigBinding&) -> Expected<std::unique_ptr<RigSolver>> {
    return InvalidInput("unused");
  };
  const Status again = add_rig_solver({"level", "again", none, {}});
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.message().find("found it registered"), std::string::npos) << again.message();
  // "l2" means a number >= 0 for the built-in solvers: another solver may not make it a list.
  const Status clash =
      add_rig_solver({"clash", "clash", none, {{"l2", SettingType::kNames, "a list"}}});
  ASSERT_FALSE(clash.ok());
  EXPECT_NE(clash.message().find("setting 'l2'"), std::string::npos) << clash.message();
  for (const auto& e : rig_solver_registry()) EXPECT_NE(e.type, "clash");
}

TEST(RigSolverRegistry, BuiltInSolversDeclareWhatTheyRead) {
  std::map<std::string, std::set<std::string>> declared;
  for (const auto& e : rig_solver_registry())
    for (const auto& s : e.settings) declared[e.type].insert(s.name);
  EXPECT_EQ(declared["blendshape"],
            (std::set<std::string>{"targets", "l2", "l1", "smoothing", "bounds", "fixed",
                                   "hold_compounds", "antagonists", "range_mode", "range_takes"}));
  EXPECT_EQ(declared["bone"], (std::set<std::string>{"joints", "l2", "smoothing"}));
  EXPECT_EQ(declared["hybrid"],
            (std::set<std::string>{"targets", "l2", "l1", "smoothing", "bounds", "fixed",
                                   "hold_compounds", "antagonists", "joints"}));
}

}  // namespace
}  // namespace rigcast
