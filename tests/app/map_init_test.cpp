// map init's stabilisation by default: on the bundled speech take and character it records the
// forehead markers; "none" records nothing; given names are kept as given. The bundled map is
// what its command makes.
#include "rigcast/app/map_init.h"

#include <gtest/gtest.h>

#include "rigcast/retarget/correspondence_map.h"
#include "test_util.h"

namespace rigcast {
namespace {

MapInitOptions bundled(const test::TempDir& dir) {
  const std::string s = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  MapInitOptions o;
  o.markers = s + "animface_cheeks.c3d";
  o.character = s + "characters/rocketbox_male_08.glb";
  o.landmarks = {{"ForeHead_M", 3423},  {"Chin", 3441},     {"Mouth_Lend", 3874},
                 {"Mouth_Rend", 3406},  {"NoseHead", 3418}, {"Leye_Outside", 3900},
                 {"Reye_Outside", 3345}};
  o.drop = "Leye_.*|Reye_.*";
  o.out = dir.file("map.json");
  return o;
}

TEST(MapInit, TheBundledMapIsWhatItsCommandMakes) {
  // The bundled map's comment (and the README's example) names its map init command: the
  // markers must be exactly what that command places, the eye corners placing the brows and
  // left out themselves.
  test::TempDir dir;
  MapInitOptions o = bundled(dir);
  o.stabilize = {"ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"};
  o.frame = 942;
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto made = load_correspondence_map(o.out);
  auto shipped = load_correspondence_map(std::string(RIGCAST_SOURCE_DIR) +
                                         "/samples/characters/rocketbox_male_08.map.json");
  ASSERT_TRUE(made.ok() && shipped.ok());
  ASSERT_EQ(made->markers.size(), 33u);
  ASSERT_EQ(shipped->markers.size(), made->markers.size());
  for (size_t i = 0; i < made->markers.size(); ++i) {
    const MarkerCorrespondence &a = made->markers[i], &b = shipped->markers[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.vertex, b.vertex) << a.name;
    EXPECT_EQ(a.triangle, b.triangle) << a.name;
    EXPECT_LT((a.barycentric - b.barycentric).cwiseAbs().maxCoeff(), 1e-12) << a.name;
  }
  const std::string text = test::slurp(std::string(RIGCAST_SOURCE_DIR) +
                                       "/samples/characters/rocketbox_male_08.map.json");
  EXPECT_NE(text.find("--landmark Leye_Outside=3900 --landmark Reye_Outside=3345"),
            std::string::npos);
  EXPECT_NE(text.find("--frame 942"), std::string::npos);
  // And frame 942 is the one map init's note points to from frame 0.
  std::vector<std::string> log;
  o.frame = 0;
  ASSERT_TRUE(map_init(o, &log).ok());
  bool noted = false;
  for (const auto& l : log) noted = noted || l.rfind("note: frame 942 is nearer", 0) == 0;
  EXPECT_TRUE(noted);
}

TEST(MapInit, ChoosesTheRigidUpperFaceMarkersByDefault) {
  test::TempDir dir;
  std::vector<std::string> log;
  Status s = map_init(bundled(dir), &log);
  ASSERT_TRUE(s.ok()) << s.message();
  auto map = load_correspondence_map(dir.file("map.json"));
  ASSERT_TRUE(map.ok()) << map.status().message();
  ASSERT_GE(map->stabilize.size(), 3u);
  for (const auto& m : map->stabilize)
    EXPECT_TRUE(m.rfind("ForeHead", 0) == 0 || m == "NoseTop") << m;
  bool said = false;
  for (const auto& l : log) said = said || l.rfind("stabilize: ", 0) == 0;
  EXPECT_TRUE(said);
}

TEST(MapInit, NoneTurnsStabilisationOffAndNamesAreKept) {
  test::TempDir dir;
  MapInitOptions o = bundled(dir);
  o.stabilize = {"none"};
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto off = load_correspondence_map(dir.file("map.json"));
  ASSERT_TRUE(off.ok());
  EXPECT_TRUE(off->stabilize.empty());
  o.stabilize = {"ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"};
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto given = load_correspondence_map(dir.file("map.json"));
  ASSERT_TRUE(given.ok());
  EXPECT_EQ(given->stabilize, o.stabilize);
}

TEST(MapInit, RecordsTheJawJointAndMetres) {
  test::TempDir dir;
  MapInitOptions o = bundled(dir);
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto glb = load_correspondence_map(o.out);
  ASSERT_TRUE(glb.ok());
  EXPECT_EQ(glb->mesh_unit_mm, 1000.0);  // metres
  const auto& joints = glb->solver.joints("joints");
  ASSERT_EQ(joints.size(), 1u);
  EXPECT_EQ(joints[0].name, "Bip01 MJaw");
  EXPECT_FALSE(joints[0].translate);
}

TEST(MapInit, QuantisedMeshGetsItsNodeScale) {
  RIGCAST_REQUIRE_SHARED_DATA();
  // gltfpack's file of the same face: integer positions under a node scaled 0.000114474205 m
  // per unit. Its landmarks are the bundled file's vertices found again on it.
  test::TempDir dir;
  MapInitOptions o = bundled(dir);
  o.character = shared + "/rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.meshopt.glb";
  o.landmarks = {{"ForeHead_M", 2888},
                 {"Chin", 2650},
                 {"Mouth_Lend", 2685},
                 {"Mouth_Rend", 2715},
                 {"NoseHead", 2806}};
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto map = load_correspondence_map(o.out);
  ASSERT_TRUE(map.ok());
  EXPECT_NEAR(map->mesh_unit_mm, 0.114474205, 1e-7);
}

}  // namespace
}  // namespace rigcast

#include <Eigen/Geometry>
#include <filesystem>

#include "retarget/retarget_test_util.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

TEST(MapInit, MarkersMovedAndScaledComeBackOntoTheirPoints) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.file("face"));
  test::write_sheet_face(dir.file("face"));
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok()) << c.status().message();
  const CharacterMesh& mesh = c->meshes[0];
  // Markers on the surface (vertices and a point inside a triangle), in an actor's space: mm,
  // rotated, scaled by 1.3 and moved.
  std::vector<int> verts = {13, 26, 40, 53, 66, 70, 79, 91, 101, 118, 130};
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(120, -40, 900);
  std::vector<std::string> names;
  for (size_t i = 0; i < verts.size(); ++i) names.push_back("M" + std::to_string(i));
  names.push_back("Inside");
  MarkerTake take = make_empty_take(names, 1);
  take.rate_hz = 100;
  std::vector<Eigen::Vector3d> truth;
  for (int v : verts) truth.push_back(mesh.neutral.col(v));
  const Eigen::Vector3i tri = mesh.triangles.col(50);
  truth.push_back(0.2 * mesh.neutral.col(tri[0]) + 0.3 * mesh.neutral.col(tri[1]) +
                  0.5 * mesh.neutral.col(tri[2]));
  for (size_t i = 0; i < truth.size(); ++i)
    take.positions.block<3, 1>(3 * i, 0) = r * (1.3 * 10.0 * truth[i]) + t;
  update_validity(take);
  ASSERT_TRUE(write_take(take, dir.file("actor.c3d")).ok());
  MapInitOptions o;
  o.markers = dir.file("actor.c3d");
  o.character = dir.file("face");
  o.landmarks = {{"M0", verts[0]}, {"M4", verts[4]}, {"M7", verts[7]}, {"M10", verts[10]}};
  o.stabilize = {"none"};
  o.out = dir.file("map.json");
  std::vector<std::string> log;
  Status s = map_init(o, &log);
  ASSERT_TRUE(s.ok()) << s.message();
  auto map = load_correspondence_map(o.out);
  ASSERT_TRUE(map.ok());
  auto q = surface_points(mesh, *map);
  ASSERT_TRUE(q.ok());
  ASSERT_EQ(q->cols(), static_cast<Eigen::Index>(truth.size()));
  for (size_t i = 0; i < truth.size(); ++i)  // mesh units are cm here: 1 mm = 0.1
    EXPECT_LT((q->col(i) - truth[i]).norm(), 0.1) << names[i];
  bool reported = false;
  for (const auto& l : log) reported = reported || l.rfind("snap distances (mm):", 0) == 0;
  EXPECT_TRUE(reported);
}

}  // namespace
}  // namespace rigcast
