// rigcast retarget end to end: motion made by the rig itself comes back as the weights that made
// it, with and without gaps; outputs are deterministic; maps round-trip.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "retarget_test_util.h"
#include "rigcast/app/map_init.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/retarget/correspondence_map.h"
#include "rigcast/retarget/pipeline.h"
#include "rigcast/retarget/similarity_fit.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/arkit_names.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

using test::slurp;

// Known weights in [0, 1] (some exactly at the bounds) over `frames`.
Eigen::MatrixXd known_weights(int k, int frames, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 2 * M_PI);
  Eigen::MatrixXd w(k, frames);
  std::vector<double> phase(k), speed(k);
  for (int i = 0; i < k; ++i) phase[i] = u(rng), speed[i] = 0.02 + 0.01 * i;
  for (int t = 0; t < frames; ++t)
    for (int i = 0; i < k; ++i)
      w(i, t) = std::clamp(0.5 + 0.7 * std::sin(speed[i] * t + phase[i]), 0.0, 1.0);
  return w;
}

MarkerTake rig_motion(const CharacterMesh& mesh, const CorrespondenceMap& map,
                      const Eigen::MatrixXd& w, const std::vector<int>& targets) {
  std::vector<std::string> names;
  for (const auto& c : map.markers) names.push_back(c.name);
  MarkerTake take = make_empty_take(names, static_cast<int>(w.cols()));
  take.rate_hz = 100;
  auto q = surface_points(mesh, map);
  const Eigen::MatrixXd d = surface_deltas(mesh, map);
  for (Eigen::Index t = 0; t < w.cols(); ++t) {
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(q->data(), q->size());
    for (size_t j = 0; j < targets.size(); ++j) x += d.col(targets[j]) * w(j, t);
    take.positions.col(t) = map.mesh_unit_mm * x;
  }
  update_validity(take);
  return take;
}

// Two frames of markers M0, M1, ... at `verts` of the mesh, in mm (10 per mesh unit, the sheet
// face's), seen through `pose`.
MarkerTake vertex_take(const CharacterMesh& mesh, const std::vector<int>& verts,
                       const Eigen::Affine3d& pose) {
  std::vector<std::string> names;
  for (size_t i = 0; i < verts.size(); ++i) names.push_back("M" + std::to_string(i));
  MarkerTake take = make_empty_take(names, 2);
  take.rate_hz = 60;
  for (size_t i = 0; i < verts.size(); ++i)
    for (int f = 0; f < 2; ++f)
      take.positions.block<3, 1>(3 * i, f) = pose * (10.0 * mesh.neutral.col(verts[i]));
  update_validity(take);
  return take;
}

class Retarget : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(dir.file("face"));
    face = test::write_sheet_face(dir.file("face"));
  }
  test::TempDir dir;
  test::SheetFace face;
};

TEST_F(Retarget, RigMotionSolvesBackToItsWeights) {
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_EQ(c->meshes[0].targets.size(), 4u);
  std::vector<int> verts;
  for (int v = 0; v < 144; v += 7) verts.push_back(v);  // 21 markers
  CorrespondenceMap map = test::identity_map(c->meshes[0].neutral, verts, 10.0);
  ASSERT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  // Targets are sorted by name in an OBJ folder; weights follow that order.
  std::vector<int> order(4);
  for (int k = 0; k < 4; ++k) order[k] = k;
  const Eigen::MatrixXd w = known_weights(4, 300, 5);
  MarkerTake take = rig_motion(c->meshes[0], map, w, order);
  ASSERT_TRUE(write_take(take, dir.file("clip.c3d")).ok());
  // The same clip with 20% of the markers missing in every third frame.
  std::mt19937 rng(9);
  for (int t = 0; t < take.frame_count(); t += 3)
    for (int m = 0; m < take.marker_count(); ++m)
      if (rng() % 5 == 0) set_missing(take, m, t);
  ASSERT_TRUE(write_take(take, dir.file("gappy.c3d")).ok());

  RetargetOptions o;
  o.character = dir.file("face");
  o.map = dir.file("map.json");
  o.takes = {dir.file("clip.c3d"), dir.file("gappy.c3d")};
  o.out = dir.file("out.glb");
  o.report = dir.file("report.json");
  Status s = retarget(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  const Eigen::MatrixXd exact = test::read_weights(o.out, "clip");
  const Eigen::MatrixXd gappy = test::read_weights(o.out, "gappy");
  ASSERT_EQ(exact.rows(), 4);
  ASSERT_EQ(exact.cols(), 300);
  // C3D stores float32 mm: the recovered weights carry that rounding only.
  EXPECT_LT((exact - w).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT((gappy - w).cwiseAbs().maxCoeff(), 0.02);
  const auto report = nlohmann::json::parse(slurp(o.report));
  ASSERT_EQ(report["clips"].size(), 2u);
  EXPECT_EQ(report["clips"][0]["name"], "clip");
  EXPECT_EQ(report["clips"][0]["frames"], 300);
  EXPECT_LT(report["clips"][0]["fit_rmse_mm"].get<double>(), 1e-3);
  EXPECT_GE(report["clips"][0]["solve_seconds"].get<double>(), 0.0);
}

TEST_F(Retarget, OutputIsDeterministicAndGltfHasItsBin) {
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok());
  CorrespondenceMap map = test::identity_map(
      c->meshes[0].neutral, {0, 5, 11, 30, 52, 65, 77, 91, 104, 117, 132, 143}, 10.0);
  map.solver.set_number("smoothing", 0.5);
  ASSERT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  const MarkerTake take = rig_motion(c->meshes[0], map, known_weights(4, 120, 1), {0, 1, 2, 3});
  ASSERT_TRUE(write_take(take, dir.file("clip.trc")).ok());
  RetargetOptions o;
  o.character = dir.file("face");
  o.map = dir.file("map.json");
  o.takes = {dir.file("clip.trc")};
  o.out = dir.file("a.glb");
  Status s = retarget(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  o.out = dir.file("b.glb");
  ASSERT_TRUE(retarget(o, nullptr).ok());
  EXPECT_EQ(slurp(dir.file("a.glb")), slurp(dir.file("b.glb")));
  o.out = dir.file("c.gltf");
  ASSERT_TRUE(retarget(o, nullptr).ok());
  EXPECT_TRUE(std::filesystem::exists(dir.file("c.bin")));
  EXPECT_EQ(test::read_weights(dir.file("c.gltf"), "clip"),
            test::read_weights(dir.file("a.glb"), "clip"));
  std::vector<double> times;
  test::read_weights(dir.file("a.glb"), "clip", &times);
  ASSERT_EQ(times.size(), 120u);
  EXPECT_FLOAT_EQ(times[1], 0.01f);
  EXPECT_FLOAT_EQ(times[119], 1.19f);
}

TEST_F(Retarget, BadInputsFailWithClearMessages) {
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok());
  CorrespondenceMap map = test::identity_map(c->meshes[0].neutral, {0, 20, 40, 60, 80, 100}, 10.0);
  ASSERT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  MarkerTake other = make_empty_take({"Q"}, 5);
  other.rate_hz = 100;
  other.positions.setOnes();
  update_validity(other);
  ASSERT_TRUE(write_take(other, dir.file("other.c3d")).ok());
  RetargetOptions o;
  o.character = dir.file("face");
  o.map = dir.file("map.json");
  o.takes = {dir.file("other.c3d")};
  o.out = dir.file("x.glb");
  Status s = retarget(o, nullptr);
  EXPECT_EQ(s.code(), StatusCode::kInvalidInput);
  EXPECT_NE(s.message().find("M0"), std::string::npos) << s.message();
  // Every missing marker at once (issue 23, case 11).
  EXPECT_NE(s.message().find("6 markers ('M0', 'M1', 'M2', 'M3', 'M4', 'M5'): expected in the "
                             "take, not found (the take has 1 markers)"),
            std::string::npos)
      << s.message();
  EXPECT_FALSE(std::filesystem::exists(o.out));
  map.markers[2].vertex = 100000;
  ASSERT_TRUE(save_correspondence_map(map, dir.file("bad_vertex.json")).ok());
  o.map = dir.file("bad_vertex.json");
  s = retarget(o, nullptr);
  EXPECT_NE(s.message().find("markers[2]"), std::string::npos) << s.message();
  o.map = dir.file("map.json");
  o.solver = "nonsense";
  s = retarget(o, nullptr);
  EXPECT_NE(s.message().find("blendshape"), std::string::npos) << s.message();
  // A blendshape map asked for the bone solver: the message names the solver asked for.
  o.solver = "bone";
  s = retarget(o, nullptr);
  EXPECT_NE(s.message().find("for the bone solver"), std::string::npos) << s.message();
}

TEST(CorrespondenceMap, RoundTripKeepsUnknownFields) {
  const std::string text = R"({
    "format": "rigcast-map", "version": 1, "mesh": "Head", "mesh_unit_mm": 10,
    "comment": "made by hand", "blender": {"object": "Face"},
    "markers": [{"name": "A", "vertex": 3, "color": "red"},
                {"name": "B", "triangle": 2, "barycentric": [0.25, 0.25, 0.5]}],
    "neutral": {"take": "n.c3d", "frame": 4},
    "solver": {"type": "blendshape", "l2": 0.5, "extra": true}})";
  auto m = parse_correspondence_map(text, "/x/map.json");
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->mesh_unit_mm, 10);
  EXPECT_EQ(m->markers[1].barycentric, Eigen::Vector3d(0.25, 0.25, 0.5));
  EXPECT_EQ(m->neutral_take_path(), "/x/n.c3d");
  EXPECT_EQ(m->solver.number("l2"), 0.5);
  m->markers[0].vertex = 7;
  const nlohmann::json j = correspondence_map_json(*m);
  EXPECT_EQ(j["comment"], "made by hand");
  EXPECT_EQ(j["blender"]["object"], "Face");
  EXPECT_EQ(j["markers"][0]["color"], "red");
  EXPECT_EQ(j["markers"][0]["vertex"], 7);
  EXPECT_EQ(j["solver"]["extra"], true);
  auto again = parse_correspondence_map(j.dump(), "/x/map.json");
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(correspondence_map_json(*again), j);
}

TEST(CorrespondenceMap, ErrorsNameTheField) {
  const std::string head = R"({"format": "rigcast-map", "version": 1, )";
  struct Case {
    std::string body, field;
  } cases[] = {
      {R"("markers": [], "neutral": {"take": "n.c3d"}})", "markers"},
      {R"("markers": [{"name": "A", "vertex": -1}], "neutral": {"take": "n.c3d"}})",
       "markers[0].vertex"},
      {R"("markers": [{"name": "A", "triangle": 1, "barycentric": [1, 1, 1]}], "neutral": {"take": "n"}})",
       "markers[0].barycentric"},
      {R"("markers": [{"name": "A", "vertex": 1}, {"name": "A", "vertex": 2}], "neutral": {"take": "n"}})",
       "markers[1].name"},
      {R"("markers": [{"name": "A", "vertex": 1}]})", "neutral"},
      {R"("markers": [{"name": "A", "vertex": 1}], "neutral": {"positions": {}}})",
       "neutral.positions.A"},
      {R"("markers": [{"name": "A", "vertex": 1}], "neutral": {"take": "n"}, "rbf": {"kernel": "x"}})",
       "rbf.kernel"},
      {R"("markers": [{"name": "A", "vertex": 1}], "neutral": {"take": "n"}, "solver": {"l2": -1}})",
       "solver.l2"},
      // Issue 23, case 6: an unknown type names the file and the field.
      {R"("markers": [{"name": "A", "vertex": 1}], "neutral": {"take": "n"}, "solver": {"type": "quadratic_magic"}})",
       "solver.type"},
  };
  for (const auto& c : cases) {
    auto m = parse_correspondence_map(head + c.body, "m.json");
    ASSERT_FALSE(m.ok()) << c.body;
    EXPECT_NE(m.status().message().find("m.json: " + c.field + ":"), std::string::npos)
        << m.status().message();
  }
  // Issue 23, case 4: a misspelt setting is kept but warned about, with the nearest name; a
  // top-level near miss too; a deliberate extra field ("comment") is not.
  auto typo = parse_correspondence_map(
      head + R"("markers": [{"name": "A", "vertex": 1}], "neutral": {"take": "n"},
                "solver": {"smothing": 0.5}, "stabilise": ["A"], "comment": "mine"})",
      "m.json");
  ASSERT_TRUE(typo.ok()) << typo.status().message();
  ASSERT_EQ(typo->warnings.size(), 2u);
  EXPECT_EQ(typo->warnings[0],
            "m.json: solver.smothing: not a setting of any solver (did you mean 'smoothing'?); "
            "ignored (`rigcast map schema` lists them)");
  EXPECT_EQ(typo->warnings[1],
            "m.json: stabilise: not a field of a map (did you mean 'stabilize'?); ignored");
  EXPECT_EQ(typo->solver.number("smoothing"), 0.0);
  EXPECT_FALSE(parse_correspondence_map("{", "m.json").ok());
  EXPECT_FALSE(parse_correspondence_map(R"({"format": "other"})", "m.json").ok());
}

TEST(MapInit, SimilarityFitRecoversAKnownTransform) {
  std::mt19937 rng(3);
  std::normal_distribution<double> g(0, 50);
  Eigen::Matrix3Xd p(3, 6);
  for (int i = 0; i < 6; ++i) p.col(i) << g(rng), g(rng), g(rng);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(10, -4, 2);
  const Eigen::Matrix3Xd q = (0.01 * r * p).colwise() + t;
  auto f = similarity_fit(p, q);
  ASSERT_TRUE(f.ok());
  EXPECT_NEAR(f->scale, 0.01, 1e-12);
  EXPECT_LT((f->rotation - r).norm(), 1e-10);
  EXPECT_LT((f->translation - t).norm(), 1e-10);
  EXPECT_LT(f->rms, 1e-10);
  EXPECT_FALSE(similarity_fit(p.leftCols(2), q.leftCols(2)).ok());
}

TEST_F(Retarget, MapInitSnapsMarkersOntoTheSurface) {
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok());
  // Markers = 8 vertices, seen in mm from a rotated, shifted frame: map init must find them.
  const std::vector<int> verts{0, 11, 132, 143, 40, 77, 66, 100};
  const Eigen::Affine3d pose =
      Eigen::Translation3d(100, 200, 300) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY());
  const MarkerTake take = vertex_take(c->meshes[0], verts, pose);
  const std::vector<std::string>& names = take.names;
  ASSERT_TRUE(write_take(take, dir.file("neutral.c3d")).ok());
  MapInitOptions o;
  o.markers = dir.file("neutral.c3d");
  o.character = dir.file("face");
  o.landmarks = {{"M0", 0}, {"M1", 11}, {"M2", 132}, {"M3", 143}};
  o.out = dir.file("init.json");
  Status s = map_init(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  auto m = load_correspondence_map(o.out);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->mesh_unit_mm, 10);
  EXPECT_EQ(m->neutral_take, "neutral.c3d");
  ASSERT_EQ(m->markers.size(), verts.size());
  auto q = surface_points(c->meshes[0], *m);
  ASSERT_TRUE(q.ok());
  for (size_t i = 0; i < verts.size(); ++i)
    EXPECT_LT((q->col(i) - c->meshes[0].neutral.col(verts[i])).norm(), 1e-5) << names[i];
}

TEST(MapOrigin, NamesBothCharactersWhenTheMeshDiffers) {
  Eigen::Matrix3Xd mesh = Eigen::Matrix3Xd::Random(3, 100);
  const MapOrigin o = map_origin("/a/b/hero.glb", mesh);
  EXPECT_EQ(o.character, "hero.glb");
  EXPECT_EQ(o.mesh_vertices, 100);
  ASSERT_EQ(o.vertices.size(), 16u);
  EXPECT_EQ(o.vertices.begin()->first, 0);
  EXPECT_EQ(o.vertices.rbegin()->first, 93);  // 15 * 100 / 16
  EXPECT_TRUE(check_map_origin(o, mesh, 10, "m.json", "hero.glb", "Head").ok());
  EXPECT_TRUE(check_map_origin(MapOrigin{}, mesh.leftCols(7), 10, "m.json", "x", "H").ok());
  Status fewer = check_map_origin(o, mesh.leftCols(99), 10, "m.json", "villain.glb", "Head");
  EXPECT_EQ(fewer.message(),
            "m.json: made_for: made for hero.glb (mesh of 100 vertices), not for villain.glb "
            "(mesh 'Head' of 99 vertices); make a map for it (rigcast map init), or give option "
            "'any_character' to use this one anyway");
  Eigen::Matrix3Xd moved = mesh;
  moved.col(93).x() += 0.45;  // 4.5 mm at 10 mm per unit: the same face
  EXPECT_TRUE(check_map_origin(o, moved, 10, "m.json", "hero2.glb", "Head").ok());
  moved.col(93).x() += 0.1;  // 5.5 mm
  Status far = check_map_origin(o, moved, 10, "m.json", "villain.glb", "Head");
  EXPECT_NE(far.message().find("m.json: made_for: made for hero.glb, not for villain.glb: mesh "
                               "'Head' has as many vertices, but they sit up to 5.5 mm from "
                               "where they were"),
            std::string::npos)
      << far.message();
}

TEST_F(Retarget, AMapMadeForAnotherCharacterIsRefusedUnlessAllowed) {
  auto c = load_character(dir.file("face"));
  ASSERT_TRUE(c.ok());
  const MarkerTake take =
      vertex_take(c->meshes[0], {0, 11, 132, 143, 40, 77}, Eigen::Affine3d::Identity());
  ASSERT_TRUE(write_take(take, dir.file("neutral.c3d")).ok());
  MapInitOptions o;
  o.markers = dir.file("neutral.c3d");
  o.character = dir.file("face");
  o.landmarks = {{"M0", 0}, {"M1", 11}, {"M2", 132}, {"M3", 143}};
  o.stabilize = {"none"};
  o.out = dir.file("init.json");
  ASSERT_TRUE(map_init(o, nullptr).ok());
  auto m = load_correspondence_map(o.out);
  ASSERT_TRUE(m.ok()) << m.status().message();
  EXPECT_EQ(m->made_for.character, "face");
  EXPECT_EQ(m->made_for.mesh_vertices, c->meshes[0].neutral.cols());
  auto same = retarget_rig(std::make_shared<const Character>(*c), *m, "");
  EXPECT_TRUE(same.ok()) << same.status().message();
  // Another face with the same vertex count: twice as large.
  Character other = *c;
  other.file = "other_face";
  other.meshes[0].neutral *= 2;
  auto refused = retarget_rig(std::make_shared<const Character>(other), *m, "");
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("made_for: made for face, not for other_face"),
            std::string::npos)
      << refused.status().message();
  m->any_character = true;
  auto allowed = retarget_rig(std::make_shared<const Character>(other), *m, "");
  EXPECT_TRUE(allowed.ok()) << allowed.status().message();
}

TEST(LiveLinkCsv, ARetargetWrittenAsCsvPlaysBackToTheSameWeights) {
  // The bundled character: retarget to glb and to Live Link CSV, then drive it from the CSV.
  test::TempDir dir;
  const std::string samples = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  RetargetOptions o;
  o.character = samples + "characters/rocketbox_male_08.glb";
  o.map = samples + "characters/rocketbox_male_08.map.json";
  o.takes = {samples + "animface_cheeks.c3d"};
  o.out = dir.file("a.glb");
  ASSERT_TRUE(retarget(o, nullptr).ok());
  o.out = dir.file("c.csv");
  Status s = retarget(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  RetargetOptions w;
  w.character = o.character;
  w.weights = {dir.file("c.csv")};
  w.out = dir.file("b.glb");
  std::vector<std::string> log;
  s = retarget(w, &log);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(log[0], "c: 1499 frames at 60 Hz");
  const Eigen::MatrixXd a = test::read_weights(dir.file("a.glb"), "animface_cheeks");
  const Eigen::MatrixXd b = test::read_weights(dir.file("b.glb"), "c");
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  auto c = load_character(o.character);
  ASSERT_TRUE(c.ok());
  int arkit = 0;
  for (Eigen::Index k = 0; k < a.rows(); ++k) {
    if (arkit_match(c->meshes[0].targets[k].name).index < 0) {
      EXPECT_TRUE(b.row(k).isZero()) << c->meshes[0].targets[k].name;  // visemes: not in ARKit
      continue;
    }
    ++arkit;
    EXPECT_LT((a.row(k) - b.row(k)).cwiseAbs().maxCoeff(), 1e-6) << c->meshes[0].targets[k].name;
  }
  EXPECT_EQ(arkit, 52);
  // The timecodes start at the take's first frame (1 at 60 Hz).
  std::ifstream csv(dir.file("c.csv"));
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  EXPECT_EQ(first.substr(0, 19), "00:00:00:01.000,61,");
}

// The rotation R = Ry(yaw) Rx(pitch) Rz(roll) of a Live Link CSV row's head columns.
Eigen::Matrix3d head_of(const std::string& row) {
  std::stringstream ss(row);
  std::string cell;
  std::vector<double> v;
  while (std::getline(ss, cell, ',')) v.push_back(std::atof(cell.c_str()));
  using A = Eigen::AngleAxisd;
  return (A(v[54], Eigen::Vector3d::UnitY()) * A(v[55], Eigen::Vector3d::UnitX()) *
          A(v[56], Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

TEST(LiveLinkCsv, HeadColumnsCarryTheHeadMotionStabilisingTookOut) {
  // The bundled take, and a copy whose frames from 100 on are turned a further 12 degrees
  // about an oblique axis: the CSV's head rotations differ by exactly that turn there.
  test::TempDir dir;
  const std::string samples = std::string(RIGCAST_SOURCE_DIR) + "/samples/";
  auto take = read_take(samples + "animface_cheeks.c3d");
  ASSERT_TRUE(take.ok());
  MarkerTake cut = *take;
  cut.positions = take->positions.leftCols(300);
  cut.valid = take->valid.leftCols(300);
  ASSERT_TRUE(write_take(cut, dir.file("a.c3d")).ok());
  const double angle = 12 * M_PI / 180;
  const Eigen::Matrix3d g =
      Eigen::AngleAxisd(angle, Eigen::Vector3d(0.3, 0.9, -0.2).normalized()).toRotationMatrix();
  for (int f = 100; f < 300; ++f)
    for (int m = 0; m < cut.marker_count(); ++m)
      cut.positions.block<3, 1>(3 * m, f) = g * cut.positions.block<3, 1>(3 * m, f);
  ASSERT_TRUE(write_take(cut, dir.file("b.c3d")).ok());
  RetargetOptions o;
  o.character = samples + "characters/rocketbox_male_08.glb";
  o.map = samples + "characters/rocketbox_male_08.map.json";
  o.takes = {dir.file("a.c3d"), dir.file("b.c3d")};
  o.out = dir.file("h.csv");
  Status s = retarget(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  std::ifstream fa(dir.file("h_a.csv")), fb(dir.file("h_b.csv"));
  std::string ra, rb;
  std::getline(fa, ra), std::getline(fb, rb);
  double worst_before = 0, worst_after = 0, moved = 0;
  for (int f = 0; std::getline(fa, ra) && std::getline(fb, rb); ++f) {
    const Eigen::Matrix3d ha = head_of(ra), hb = head_of(rb);
    const double turn = Eigen::AngleAxisd(hb * ha.transpose()).angle();
    if (f < 100)
      worst_before = std::max(worst_before, turn);
    else
      worst_after = std::max(worst_after, std::abs(turn - angle));
    moved = std::max(moved, Eigen::AngleAxisd(ha).angle());
  }
  EXPECT_LT(worst_before, 1e-4);
  EXPECT_LT(worst_after, 1e-4);  // 6 decimals in the file
  EXPECT_GT(moved, 0.01);        // the actor's own head moves too (about 3 degrees)

  // The same head motion on the character's head joint: its local rotation differs between
  // the two clips by the same 12 degrees from frame 100 on.
  o.out = dir.file("h.glb");
  o.head_joint = "Bip01 Head";
  s = retarget(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  auto c = load_character(o.character);
  ASSERT_TRUE(c.ok());
  const int joint = c->find_node("Bip01 Head");
  const Eigen::Matrix4Xd qa = test::read_rotations(dir.file("h.glb"), "a", joint);
  const Eigen::Matrix4Xd qb = test::read_rotations(dir.file("h.glb"), "b", joint);
  ASSERT_EQ(qa.cols(), 300);
  auto quat = [](const Eigen::Vector4d& v) { return Eigen::Quaterniond(v[3], v[0], v[1], v[2]); };
  for (int f : {0, 50, 99, 100, 200, 299}) {
    const double turn = quat(qb.col(f)).angularDistance(quat(qa.col(f)));
    EXPECT_NEAR(turn, f < 100 ? 0.0 : angle, 1e-5) << f;
  }
  o.head_joint = "Bip01 Hed";
  s = retarget(o, nullptr);
  EXPECT_NE(s.message().find("option 'head_joint' 'Bip01 Hed': expected a node of the character, "
                             "found none of that name (did you mean 'Bip01 Head'?)"),
            std::string::npos)
      << s.message();
}

// ---- Conformance on the Rocketbox rig ----

TEST(RetargetConformance, RocketboxRigMotionSolvesBack) {
  RIGCAST_REQUIRE_SHARED_DATA();
  test::TempDir dir;
  const std::string glb = shared + "/rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb";
  auto c = load_character(glb);
  ASSERT_TRUE(c.ok()) << c.status().message();
  const CharacterMesh& mesh = c->meshes[0];
  // 33 markers on the face: the vertices that the mouth and brow shapes move most.
  std::vector<std::string> solved{"AK_25_JawOpen",         "AK_44_MouthSmileLeft",
                                  "AK_45_MouthSmileRight", "AK_38_MouthPucker",
                                  "AK_03_BrowInnerUp",     "AK_32_MouthFunnel",
                                  "AK_30_MouthFrownLeft",  "AK_31_MouthFrownRight"};
  std::vector<int> idx;
  for (const auto& n : solved)
    for (size_t k = 0; k < mesh.targets.size(); ++k)
      if (mesh.targets[k].name == n) idx.push_back(static_cast<int>(k));
  ASSERT_EQ(idx.size(), solved.size());
  std::vector<int> verts;
  for (int k : idx) {
    Eigen::VectorXd norms = mesh.targets[k].deltas.colwise().norm();
    for (int pick = 0; pick < 4; ++pick) {
      Eigen::Index v;
      norms.maxCoeff(&v);
      // Seams duplicate vertices: keep one per position (RBF centres must be distinct).
      bool seen = false;
      for (int u : verts) seen |= (mesh.neutral.col(u) - mesh.neutral.col(v)).norm() < 1e-6;
      if (!seen) verts.push_back(static_cast<int>(v));
      for (Eigen::Index u = 0; u < norms.size(); ++u)
        if ((mesh.neutral.col(u) - mesh.neutral.col(v)).norm() < 1e-6) norms(u) = 0;
    }
  }
  CorrespondenceMap map = test::identity_map(mesh.neutral, verts, 1000.0);
  map.solver.set_names("targets", solved);
  ASSERT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  const Eigen::MatrixXd w = known_weights(static_cast<int>(idx.size()), 200, 11);
  ASSERT_TRUE(write_take(rig_motion(mesh, map, w, idx), dir.file("clip.c3d")).ok());
  RetargetOptions o;
  o.character = glb;
  o.map = dir.file("map.json");
  o.takes = {dir.file("clip.c3d")};
  o.out = dir.file("out.glb");
  Status s = retarget(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();
  const Eigen::MatrixXd got = test::read_weights(o.out, "clip");
  ASSERT_EQ(got.rows(), static_cast<Eigen::Index>(mesh.targets.size()));
  double worst = 0, others = 0;
  for (size_t j = 0; j < idx.size(); ++j)
    worst = std::max(worst, (got.row(idx[j]) - w.row(j)).cwiseAbs().maxCoeff());
  for (Eigen::Index k = 0; k < got.rows(); ++k)
    if (std::find(idx.begin(), idx.end(), k) == idx.end())
      others = std::max(others, got.row(k).cwiseAbs().maxCoeff());
  EXPECT_LT(worst, 1e-3);
  EXPECT_EQ(others, 0.0);  // targets outside the map's list stay at 0
}

}  // namespace
}  // namespace rigcast
