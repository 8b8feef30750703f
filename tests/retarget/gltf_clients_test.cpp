// Real clients read what rigcast writes: the Khronos glTF validator (0 errors, no warning the
// input character does not already have), Blender 3.4's importer (one action per clip, a
// shape-key F-curve per driven target with one key per frame, values equal to the written
// weights) and Assimp (the same morph animation).
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <Eigen/Geometry>
#include <assimp/Importer.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include "character_test_util.h"
#include "retarget_test_util.h"
#include "rigcast/app/map_init.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

using test::slurp;

int run(const std::string& cmd) {
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string validator_dir() { return std::string(RIGCAST_TOOLS_DIR) + "/node_modules"; }

bool have_validator() {
  return std::filesystem::exists(validator_dir() + "/gltf-validator") &&
         run("command -v node >/dev/null 2>&1") == 0;
}
bool have_blender() { return run("command -v blender >/dev/null 2>&1") == 0; }

// In CI the tools must be there (the test command installs them); elsewhere say what is missing.
#define RIGCAST_REQUIRE_TOOL(present, what)                                          \
  do {                                                                               \
    if (!(present)) {                                                                \
      if (std::getenv("CI")) FAIL() << what << " missing in CI";                     \
      GTEST_SKIP() << "skipped: " << what                                            \
                   << " not installed (bash scripts/bootstrap.sh test installs it)"; \
    }                                                                                \
  } while (0)

struct Validation {
  int errors = -1, warnings = -1;
  std::set<std::string> warning_codes;
  std::string error_messages;  // for the failure message
};

Validation validate(const std::string& file, const test::TempDir& dir) {
  const std::string out = dir.file("validation.json");
  const std::string cmd = "NODE_PATH='" + validator_dir() + "' node '" + RIGCAST_SOURCE_DIR +
                          "/tests/tools/gltf_validate.js' '" + file + "' > '" + out + "'";
  EXPECT_EQ(run(cmd), 0) << cmd;
  Validation v;
  const auto j = nlohmann::json::parse(slurp(out), nullptr, false);
  if (j.is_discarded()) return v;
  v.errors = j.value("errors", -1);
  v.warnings = j.value("warnings", -1);
  for (const auto& m : j["messages"])
    if (m["severity"] == 1)
      v.warning_codes.insert(m["code"].get<std::string>());
    else if (m["severity"] == 0)
      v.error_messages += m.dump() + "\n";
  return v;
}

nlohmann::json blender_import(const std::string& file, const test::TempDir& dir) {
  const std::string out = dir.file("blender.json");
  const std::string cmd = "blender -b --factory-startup --python-exit-code 1 --python '" +
                          std::string(RIGCAST_SOURCE_DIR) +
                          "/tests/tools/blender_gltf_dump.py' -- '" + file + "' '" + out + "' > '" +
                          dir.file("blender.log") + "' 2>&1";
  EXPECT_EQ(run(cmd), 0) << slurp(dir.file("blender.log"));
  return nlohmann::json::parse(slurp(out), nullptr, false);
}

// Retargets `takes` onto `character` with a map made by map init from `landmarks`.
std::string retarget_with_landmarks(const test::TempDir& dir, const std::string& character,
                                    const std::vector<std::string>& takes,
                                    const std::vector<std::pair<std::string, int>>& landmarks,
                                    const std::string& out_name, double smoothing,
                                    const std::function<void(CorrespondenceMap&)>& edit = {}) {
  MapInitOptions mi;
  mi.markers = takes[0];
  mi.character = character;
  mi.landmarks = landmarks;
  mi.stabilize = {"ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"};
  mi.drop = "Leye_.*|Reye_.*";
  mi.out = dir.file(out_name + ".map.json");
  Status s = map_init(mi, nullptr);
  EXPECT_TRUE(s.ok()) << s.message();
  auto map = load_correspondence_map(mi.out);
  EXPECT_TRUE(map.ok());
  map->solver.set_number("smoothing", smoothing);
  if (edit) edit(*map);
  EXPECT_TRUE(save_correspondence_map(*map, mi.out).ok());
  RetargetOptions o;
  o.character = character;
  o.map = mi.out;
  o.takes = takes;
  o.out = dir.file(out_name);
  o.report = dir.file(out_name + ".report.json");
  s = retarget(o, nullptr);
  EXPECT_TRUE(s.ok()) << s.message();
  return o.out;
}

// Blender: one action per clip, one F-curve per target with a key per frame, values = weights.
void expect_blender_matches(const std::string& file, const std::vector<std::string>& clips,
                            const test::TempDir& dir) {
  const nlohmann::json b = blender_import(file, dir);
  ASSERT_FALSE(b.is_discarded());
  ASSERT_EQ(b["actions"].size(), clips.size()) << b["actions"].dump().substr(0, 300);
  for (const std::string& clip : clips) {
    const Eigen::MatrixXd w = test::read_weights(file, clip);
    const nlohmann::json* action = nullptr;
    for (const auto& a : b["actions"])
      if (a["name"].get<std::string>().rfind(clip, 0) == 0) action = &a;
    ASSERT_NE(action, nullptr) << clip;
    ASSERT_EQ((*action)["fcurves"].size(), static_cast<size_t>(w.rows())) << clip;
    double worst = 0;
    for (size_t k = 0; k < (*action)["fcurves"].size(); ++k) {
      const auto& fc = (*action)["fcurves"][k];
      EXPECT_NE(fc["data_path"].get<std::string>().find("key_blocks"), std::string::npos);
      ASSERT_EQ(fc["keys"].size(), static_cast<size_t>(w.cols())) << clip << " curve " << k;
      for (size_t t = 0; t < fc["keys"].size(); ++t)
        worst = std::max(worst, std::abs(fc["keys"][t][1].get<double>() - w(k, t)));
    }
    EXPECT_LT(worst, 1e-4) << clip;
  }
}

void expect_assimp_matches(const std::string& file, const std::vector<std::string>& clips) {
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(file, 0);
  ASSERT_NE(scene, nullptr) << importer.GetErrorString();
  ASSERT_EQ(scene->mNumAnimations, clips.size());
  for (unsigned a = 0; a < scene->mNumAnimations; ++a) {
    const aiAnimation* anim = scene->mAnimations[a];
    const std::string name = anim->mName.C_Str();
    ASSERT_TRUE(std::find(clips.begin(), clips.end(), name) != clips.end()) << name;
    ASSERT_GE(anim->mNumMorphMeshChannels, 1u) << name;
    const Eigen::MatrixXd w = test::read_weights(file, name);
    const aiMeshMorphAnim* ch = anim->mMorphMeshChannels[0];
    ASSERT_EQ(ch->mNumKeys, static_cast<unsigned>(w.cols())) << name;
    double worst = 0;
    for (unsigned t = 0; t < ch->mNumKeys; ++t) {
      const aiMeshMorphKey& key = ch->mKeys[t];
      for (unsigned v = 0; v < key.mNumValuesAndWeights; ++v)
        worst = std::max(worst, std::abs(key.mWeights[v] - w(key.mValues[v], t)));
    }
    EXPECT_LT(worst, 1e-6) << name;
  }
}

TEST(GltfClients, SyntheticFaceWithTwoClips) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.file("face"));
  const test::SheetFace face = test::write_sheet_face(dir.file("face"));
  CorrespondenceMap map =
      test::identity_map(face.neutral, {0, 5, 11, 30, 52, 65, 77, 91, 104, 117, 132, 143}, 10.0);

  map.solver.set_number("smoothing", 0.2);
  ASSERT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  for (const char* clip : {"line_a", "line_b"}) {
    std::vector<std::string> names;
    for (const auto& c : map.markers) names.push_back(c.name);
    MarkerTake take = make_empty_take(names, clip[5] == 'a' ? 90 : 40);
    take.rate_hz = clip[5] == 'a' ? 100 : 30;
    for (int t = 0; t < take.frame_count(); ++t)
      for (size_t i = 0; i < map.markers.size(); ++i) {
        const int v = map.markers[i].vertex;
        Eigen::Vector3d p = face.neutral.col(v);
        for (int k = 0; k < 4; ++k)
          p += (0.5 + 0.5 * std::sin(0.1 * t + k)) * face.deltas[k].col(v);
        take.positions.block<3, 1>(3 * i, t) = 10 * p;
      }
    update_validity(take);
    ASSERT_TRUE(write_take(take, dir.file(std::string(clip) + ".c3d")).ok());
  }
  RetargetOptions o;
  o.character = dir.file("face");
  o.map = dir.file("map.json");
  o.takes = {dir.file("line_a.c3d"), dir.file("line_b.c3d")};
  o.out = dir.file("face.glb");
  ASSERT_TRUE(retarget(o, nullptr).ok());
  expect_assimp_matches(o.out, {"line_a", "line_b"});
  RIGCAST_REQUIRE_TOOL(have_validator(), "the Khronos glTF validator (npm gltf-validator)");
  const Validation v = validate(o.out, dir);
  EXPECT_EQ(v.errors, 0) << v.error_messages;
  EXPECT_EQ(v.warnings, 0) << testing::PrintToString(v.warning_codes);
  RIGCAST_REQUIRE_TOOL(have_blender(), "Blender");
  expect_blender_matches(o.out, {"line_a", "line_b"}, dir);
}

struct RealCharacter {
  const char* name;
  const char* path;  // under shared data
  std::vector<std::pair<std::string, int>> landmarks;
  const char* out;
};

// Test names and logs show the character, not the struct's bytes.
void PrintTo(const RealCharacter& c, std::ostream* os) { *os << c.name; }

class GltfClientsReal : public ::testing::TestWithParam<RealCharacter> {};

TEST_P(GltfClientsReal, CheeksTakeOntoRealCharacters) {
  RIGCAST_REQUIRE_SHARED_DATA();
  test::TempDir dir;
  const RealCharacter& rc = GetParam();
  const std::string character = shared + "/" + rc.path;
  const std::string take = shared + "/mocap/animface/CheeksMoCap.trc";
  const std::string out =
      retarget_with_landmarks(dir, character, {take}, rc.landmarks, rc.out, 0.1);
  ASSERT_TRUE(std::filesystem::exists(out));
  const auto report = nlohmann::json::parse(slurp(out + ".report.json"));
  const double fit = report["clips"][0]["fit_rmse_mm"].get<double>();
  std::cout << rc.name << ": fit RMSE " << fit << " mm, max "
            << report["clips"][0]["max_error_mm"].get<double>() << " mm\n";
  // Another actor's face on this rig: a few mm, not tens.
  EXPECT_GT(fit, 0.0);
  EXPECT_LT(fit, 10.0);
  expect_assimp_matches(out, {"CheeksMoCap"});
  RIGCAST_REQUIRE_TOOL(have_validator(), "the Khronos glTF validator (npm gltf-validator)");
  const Validation v = validate(out, dir);
  EXPECT_EQ(v.errors, 0) << v.error_messages;
  std::set<std::string> allowed;
  const std::string ext = std::filesystem::path(character).extension().string();
  if (ext == ".glb" || ext == ".gltf") allowed = validate(character, dir).warning_codes;
  for (const auto& code : v.warning_codes)
    EXPECT_TRUE(allowed.count(code)) << "new validator warning " << code;
  RIGCAST_REQUIRE_TOOL(have_blender(), "Blender");
  expect_blender_matches(out, {"CheeksMoCap"}, dir);
}

INSTANTIATE_TEST_SUITE_P(
    Rigs, GltfClientsReal,
    ::testing::Values(RealCharacter{"RocketboxMaleGlb",
                                    "rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb",
                                    {{"ForeHead_M", 4241},
                                     {"Chin", 3441},
                                     {"Mouth_Lend", 3720},
                                     {"Mouth_Rend", 3362},
                                     {"NoseHead", 3425}},
                                    "male.glb"},
                      RealCharacter{"RocketboxFemaleFbx",
                                    "rigs/rocketbox/Female_Adult_01_facial.fbx",
                                    {{"NoseHead", 3107},
                                     {"ForeHead_M", 3066},
                                     {"Chin", 2384},
                                     {"Mouth_Lend", 3024},
                                     {"Mouth_Rend", 3519}},
                                    "female.glb"},
                      RealCharacter{"IctFaceKitObjFolder",
                                    "rigs/ict-facekit",
                                    {{"NoseHead", 4841},
                                     {"ForeHead_M", 975},
                                     {"Chin", 1819},
                                     {"Mouth_Lend", 6331},
                                     {"Mouth_Rend", 5826}},
                                    "ict.gltf"}),
    [](const auto& info) { return std::string(info.param.name); });

Eigen::Quaterniond rotation_of(const Eigen::Matrix4d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m.topLeftCorner<3, 3>(),
                                              Eigen::ComputeFullU | Eigen::ComputeFullV);
  return Eigen::Quaterniond(Eigen::Matrix3d(svd.matrixU() * svd.matrixV().transpose()));
}

struct BoneCase {
  const char* name;
  const char* path;
  std::vector<std::pair<std::string, int>> landmarks;
  const char* solver;
  const char* landmarks_of = nullptr;  // or: the landmarks of this character, carried over by
                                       // nearest skinned rest position (same actor, same frame)
};
void PrintTo(const BoneCase& c, std::ostream* os) { *os << c.name; }

class BoneClientsReal : public ::testing::TestWithParam<BoneCase> {};

// The jaw (Bip01 MJaw, a hinge) driven by the Cheeks take: a valid file, and Blender's armature
// moves the jaw bone as written: its world rotation relative to rest, evaluated by Blender from
// the pose-bone F-curves, equals the one computed from the file's node hierarchy and rotation
// samples after the glTF (Y-up) to Blender (Z-up) change of axes.
TEST_P(BoneClientsReal, JawOfRocketboxCharacters) {
  RIGCAST_REQUIRE_SHARED_DATA();
  test::TempDir dir;
  const BoneCase& bc = GetParam();
  const std::string character = shared + "/" + bc.path;
  const std::string take = shared + "/mocap/animface/CheeksMoCap.trc";
  const std::string solver = bc.solver;
  std::vector<std::pair<std::string, int>> landmarks = bc.landmarks;
  if (bc.landmarks_of) {
    auto a = load_character(shared + "/" + bc.landmarks_of), b = load_character(character);
    ASSERT_TRUE(a.ok() && b.ok());
    // The two files place the same skeleton differently (units, up axis): a similarity fitted
    // on the joints of the same name takes one to the other.
    std::vector<Eigen::Vector3d> pa, pb;
    for (size_t n = 0; n < a->nodes.size(); ++n)
      if (const int m = b->find_node(a->nodes[n].name);
          m >= 0 && a->nodes[n].name.rfind("Bip01", 0) == 0) {
        pa.push_back(node_world_transform(*a, static_cast<int>(n)).translation());
        pb.push_back(node_world_transform(*b, m).translation());
      }
    ASSERT_GE(pa.size(), 20u);
    Eigen::Matrix3Xd ma(3, pa.size()), mb(3, pb.size());
    for (size_t i = 0; i < pa.size(); ++i) ma.col(i) = pa[i], mb.col(i) = pb[i];
    const Eigen::Matrix4d sim = Eigen::umeyama(ma, mb, true);
    const Eigen::Matrix3Xd ra =
        (sim.topLeftCorner<3, 3>() * test::skinned_rest(*a)).colwise() + sim.topRightCorner<3, 1>();
    const Eigen::Matrix3Xd rb = test::skinned_rest(*b);
    const double joint_rms =
        std::sqrt(((sim.topLeftCorner<3, 3>() * ma).colwise() + sim.topRightCorner<3, 1>() - mb)
                      .squaredNorm() /
                  pa.size());
    std::cout << bc.name << ": " << pa.size() << " joints aligned, RMS " << joint_rms << "\n";
    landmarks.clear();
    for (const auto& [marker, v] : bc.landmarks) {
      Eigen::Index nearest;
      const double d2 = (rb.colwise() - ra.col(v)).colwise().squaredNorm().minCoeff(&nearest);
      std::cout << bc.name << ": landmark " << marker << " carried over " << std::sqrt(d2)
                << " away\n";
      EXPECT_LT(std::sqrt(d2), 10 * joint_rms + 1e-9) << marker;
      landmarks.emplace_back(marker, static_cast<int>(nearest));
    }
  }
  const std::string out =
      retarget_with_landmarks(dir, character, {take}, landmarks, std::string(bc.name) + ".glb", 0.1,
                              [&](CorrespondenceMap& m) {
                                m.solver_type = solver;
                                JointCorrespondence jaw;
                                jaw.name = "Bip01 MJaw";
                                m.solver.set_joints("joints", {jaw});
                              });
  ASSERT_TRUE(std::filesystem::exists(out));
  const auto report = nlohmann::json::parse(slurp(out + ".report.json"));
  ASSERT_EQ(report["solver"], solver);
  const double fit = report["clips"][0]["fit_rmse_mm"].get<double>();
  std::cout << bc.name << ": fit RMSE " << fit << " mm, solve "
            << report["clips"][0]["solve_seconds"].get<double>() << " s\n";
  EXPECT_GT(fit, 0.0);
  EXPECT_LT(fit, 10.0);

  auto loaded = load_character(out);
  ASSERT_TRUE(loaded.ok()) << loaded.status().message();
  const Character& c = *loaded;
  const int jaw = c.find_node("Bip01 MJaw");
  ASSERT_GE(jaw, 0);
  const Eigen::Matrix4Xd q = test::read_rotations(out, "CheeksMoCap", jaw);
  ASSERT_GT(q.cols(), 100);
  const Eigen::Matrix4d parent = node_world_transform(c, c.nodes[jaw].parent).matrix();
  const Eigen::Quaterniond rest = rotation_of(node_world_transform(c, jaw).matrix());
  const Eigen::Quaterniond axes(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  std::vector<Eigen::Quaterniond> expected;
  double largest_deg = 0;
  for (Eigen::Index t = 0; t < q.cols(); ++t) {
    const CharacterNode& n = c.nodes[jaw];
    const Eigen::Quaterniond r(q(3, t), q(0, t), q(1, t), q(2, t));
    Eigen::Affine3d local = Eigen::Translation3d(n.translation) * r * Eigen::Scaling(n.scale);
    const Eigen::Quaterniond rel = rotation_of(parent * local.matrix()) * rest.inverse();
    expected.push_back(axes * rel * axes.inverse());
    largest_deg =
        std::max(largest_deg, rel.angularDistance(Eigen::Quaterniond::Identity()) * 180 / M_PI);
  }
  std::cout << bc.name << ": largest jaw rotation " << largest_deg << " degrees\n";
  EXPECT_GT(largest_deg, 1.0);  // the jaw moves

  RIGCAST_REQUIRE_TOOL(have_validator(), "the Khronos glTF validator (npm gltf-validator)");
  const Validation v = validate(out, dir);
  EXPECT_EQ(v.errors, 0) << v.error_messages;
  std::set<std::string> allowed;
  const std::string ext = std::filesystem::path(character).extension().string();
  if (ext == ".glb") allowed = validate(character, dir).warning_codes;
  for (const auto& code : v.warning_codes)
    EXPECT_TRUE(allowed.count(code)) << "new validator warning " << code;

  RIGCAST_REQUIRE_TOOL(have_blender(), "Blender");
  const std::string dump = dir.file("pose.json");
  const std::string cmd = "blender -b --factory-startup --python-exit-code 1 --python '" +
                          std::string(RIGCAST_SOURCE_DIR) +
                          "/tests/tools/blender_pose_dump.py' -- '" + out + "' 'Bip01 MJaw' 10 '" +
                          dump + "' > '" + dir.file("pose.log") + "' 2>&1";
  ASSERT_EQ(run(cmd), 0) << slurp(dir.file("pose.log"));
  const auto b = nlohmann::json::parse(slurp(dump));
  ASSERT_EQ(b["fcurves"].size(), 4u);  // w, x, y, z
  for (const auto& fc : b["fcurves"]) EXPECT_EQ(fc["keys"].get<Eigen::Index>(), q.cols());
  double worst = 0;
  for (const auto& s : b["samples"]) {
    const size_t k = s["key"].get<size_t>();
    ASSERT_LT(k, expected.size());
    const Eigen::Vector4d got(s["relative"][0], s["relative"][1], s["relative"][2],
                              s["relative"][3]);
    const Eigen::Vector4d want(expected[k].w(), expected[k].x(), expected[k].y(), expected[k].z());
    worst = std::max(
        worst, std::min((got - want).cwiseAbs().maxCoeff(), (got + want).cwiseAbs().maxCoeff()));
  }
  std::cout << bc.name << ": Blender vs file, largest quaternion difference " << worst << "\n";
  EXPECT_LT(worst, 1e-4);
  EXPECT_GT(b["samples"].size(), 100u);
}

const std::vector<std::pair<std::string, int>> kMaleLandmarks = {{"ForeHead_M", 4241},
                                                                 {"Chin", 3441},
                                                                 {"Mouth_Lend", 3720},
                                                                 {"Mouth_Rend", 3362},
                                                                 {"NoseHead", 3425}};
const std::vector<std::pair<std::string, int>> kFemaleLandmarks = {{"NoseHead", 3107},
                                                                   {"ForeHead_M", 3066},
                                                                   {"Chin", 2384},
                                                                   {"Mouth_Lend", 3024},
                                                                   {"Mouth_Rend", 3519}};

INSTANTIATE_TEST_SUITE_P(
    Rigs, BoneClientsReal,
    ::testing::Values(
        BoneCase{"MaleGlbBone", "rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb",
                 kMaleLandmarks, "bone"},
        BoneCase{"MaleGlbHybrid", "rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb",
                 kMaleLandmarks, "hybrid"},
        BoneCase{"MaleFbxHybrid", "rigs/rocketbox/Male_Adult_08_facial.fbx", kMaleLandmarks,
                 "hybrid", "rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb"},
        BoneCase{"FemaleFbxBone", "rigs/rocketbox/Female_Adult_01_facial.fbx", kFemaleLandmarks,
                 "bone"},
        BoneCase{"FemaleFbxHybrid", "rigs/rocketbox/Female_Adult_01_facial.fbx", kFemaleLandmarks,
                 "hybrid"}),
    [](const auto& info) { return std::string(info.param.name); });

// gltfpack's output (EXT_meshopt_compression + KHR_mesh_quantization, primitives merged,
// vertices reordered): the landmarks of the uncompressed file are carried over by nearest
// skinned rest position, and the result must be as good as the uncompressed character's.
TEST(GltfClientsMeshopt, CheeksTakeOntoTheMeshoptCharacter) {
  RIGCAST_REQUIRE_SHARED_DATA();
  test::TempDir dir;
  const std::string plain = shared + "/rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb";
  const std::string packed =
      shared + "/rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.meshopt.glb";
  auto a = load_character(plain), b = load_character(packed);
  ASSERT_TRUE(a.ok() && b.ok());
  const Eigen::Matrix3Xd ra = test::skinned_rest(*a), rb = test::skinned_rest(*b);
  std::vector<std::pair<std::string, int>> landmarks;
  for (const auto& [marker, v] : std::vector<std::pair<std::string, int>>{{"ForeHead_M", 4241},
                                                                          {"Chin", 3441},
                                                                          {"Mouth_Lend", 3720},
                                                                          {"Mouth_Rend", 3362},
                                                                          {"NoseHead", 3425}}) {
    Eigen::Index nearest;
    (rb.colwise() - ra.col(v)).colwise().squaredNorm().minCoeff(&nearest);
    EXPECT_LT((rb.col(nearest) - ra.col(v)).norm(), 1e-3) << marker;  // metres
    landmarks.emplace_back(marker, static_cast<int>(nearest));
  }
  const std::string take = shared + "/mocap/animface/CheeksMoCap.trc";
  const std::string out =
      retarget_with_landmarks(dir, packed, {take}, landmarks, "packed.glb", 0.1);
  const std::string ref = retarget_with_landmarks(dir, plain, {take},
                                                  {{"ForeHead_M", 4241},
                                                   {"Chin", 3441},
                                                   {"Mouth_Lend", 3720},
                                                   {"Mouth_Rend", 3362},
                                                   {"NoseHead", 3425}},
                                                  "plain.glb", 0.1);
  const double fit = nlohmann::json::parse(slurp(out + ".report.json"))["clips"][0]["fit_rmse_mm"];
  const double fit_ref =
      nlohmann::json::parse(slurp(ref + ".report.json"))["clips"][0]["fit_rmse_mm"];
  std::cout << "meshopt character: fit RMSE " << fit << " (uncompressed " << fit_ref << ")\n";
  // mesh_unit_mm is a decade guess for quantized units, so compare through the weights instead.
  const Eigen::MatrixXd wa = test::read_weights(ref, "CheeksMoCap"),
                        wb = test::read_weights(out, "CheeksMoCap");
  ASSERT_EQ(wa.rows(), wb.rows());
  ASSERT_EQ(wa.cols(), wb.cols());
  const double rms = std::sqrt((wa - wb).squaredNorm() / wa.size());
  std::cout << "meshopt vs uncompressed weights: RMS difference " << rms << "\n";
  EXPECT_LT(rms, 0.05);
  RIGCAST_REQUIRE_TOOL(have_validator(), "the Khronos glTF validator (npm gltf-validator)");
  const Validation v = validate(out, dir), vin = validate(packed, dir);
  EXPECT_EQ(v.errors, 0) << v.error_messages;
  for (const auto& code : v.warning_codes) EXPECT_TRUE(vin.warning_codes.count(code)) << code;
}

}  // namespace
}  // namespace rigcast
