// The map's "solver.joints" (bone and hybrid solvers): parsed, validated with errors that name
// the field, and written back with the fields rigcast does not know kept.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "rigcast/retarget/correspondence_map.h"

namespace rigcast {
namespace {

std::string map_with(const std::string& joints) {
  return R"({"format": "rigcast-map", "version": 1,
    "markers": [{"name": "Chin", "vertex": 1}, {"name": "Lip", "vertex": 2}],
    "neutral": {"positions": {"Chin": [0, 0, 0], "Lip": [1, 0, 0]}},
    "solver": {"type": "hybrid", "joints": )" +
         joints + "}}";
}

TEST(CorrespondenceMapJoints, ParsesAndRoundTrips) {
  auto m = parse_correspondence_map(
      map_with(R"([{"name": "Bip01 MJaw", "hinge": {"axis": [0, 0, 2], "min": -5, "max": 25},
                   "markers": ["Chin"], "note": "kept"},
                  {"name": "brow", "translate": true}])"),
      "m.json");
  ASSERT_TRUE(m.ok()) << m.status().message();
  const auto& joints = m->solver.joints("joints");
  ASSERT_EQ(joints.size(), 2u);
  const JointCorrespondence& jaw = joints[0];
  EXPECT_EQ(jaw.name, "Bip01 MJaw");
  EXPECT_TRUE(jaw.hinge);
  EXPECT_EQ(jaw.axis, Eigen::Vector3d(0, 0, 1));  // normalised
  EXPECT_EQ(jaw.min_deg, -5);
  EXPECT_EQ(jaw.max_deg, 25);
  EXPECT_EQ(jaw.markers, std::vector<std::string>{"Chin"});
  EXPECT_FALSE(joints[1].hinge);
  EXPECT_TRUE(joints[1].translate);
  const nlohmann::json j = correspondence_map_json(*m);
  EXPECT_EQ(j["solver"]["joints"][0]["note"], "kept");
  auto again = parse_correspondence_map(j.dump(), "m.json");
  ASSERT_TRUE(again.ok()) << again.status().message();
  EXPECT_EQ(again->solver.joints("joints")[0].axis, jaw.axis);
  EXPECT_EQ(again->solver.joints("joints")[0].markers, jaw.markers);
  EXPECT_TRUE(again->solver.joints("joints")[1].translate);
}

TEST(CorrespondenceMapJoints, ErrorsNameTheField) {
  const std::pair<const char*, const char*> cases[] = {
      {R"({"name": "jaw"})", "solver.joints: expected an array"},
      {R"([{"hinge": {"axis": [1, 0, 0]}}])", "solver.joints[0].name"},
      {R"([{"name": "jaw", "hinge": {"axis": [0, 0, 0]}}])", "solver.joints[0].hinge.axis"},
      {R"([{"name": "jaw", "hinge": {"axis": [1, 0, 0], "min": 30, "max": 10}}])",
       "solver.joints[0].hinge: expected -180 <= min <= max <= 180"},
      {R"([{"name": "jaw", "markers": ["Nose"]}])", "solver.joints[0].markers[0]"},
      {R"([{"name": "jaw", "translate": 1}])", "solver.joints[0].translate"},
      {R"([{"name": "jaw"}, {"name": "jaw"}])", "solver.joints[1].name"},
  };
  for (const auto& [joints, expect] : cases) {
    auto m = parse_correspondence_map(map_with(joints), "m.json");
    ASSERT_FALSE(m.ok()) << joints;
    EXPECT_NE(m.status().message().find(std::string("m.json: ") + expect), std::string::npos)
        << m.status().message();
  }
}

// Found by the 10-minute fuzz run of fuzz_map: "format" holding an array made the parser throw
// (nlohmann's value() with a typed default) instead of returning an error.
TEST(CorrespondenceMapRegression, FormatThatIsNotAStringIsAnError) {
  const std::string path =
      std::string(RIGCAST_SOURCE_DIR) + "/tests/regressions/fuzz_map_format_not_a_string.json";
  std::ifstream f(path, std::ios::binary);
  ASSERT_TRUE(f) << path;
  const std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  auto m = parse_correspondence_map(text, "crash.json");
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().message().find("crash.json: format: expected \"rigcast-map\""),
            std::string::npos)
      << m.status().message();
  // A saved document whose old joints have a non-string name must not throw either.
  auto good = parse_correspondence_map(
      R"({"format": "rigcast-map", "version": 1, "markers": [{"name": "a", "vertex": 0}],
          "neutral": {"positions": {"a": [0, 0, 0]}}, "solver": {"joints": [{"name": "jaw"}]}})",
      "ok.json");
  ASSERT_TRUE(good.ok());
  good->document["solver"]["joints"].push_back({{"name", 5}});
  EXPECT_EQ(correspondence_map_json(*good)["solver"]["joints"][0]["name"], "jaw");
}

}  // namespace
}  // namespace rigcast
