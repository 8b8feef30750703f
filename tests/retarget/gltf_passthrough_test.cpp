// What the animated-glTF writer must keep: a glTF character's images byte for byte (including a
// KHR_texture_basisu KTX2 image), and meshes that share target names driven together.
#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <filesystem>

#include "retarget_test_util.h"
#include "rigcast/app/retarget_command.h"
#include "rigcast/rig/animated_gltf.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast {
namespace {

bool keep_image_bytes(tinygltf::Image*, const int, std::string*, std::string*, int, int,
                      const unsigned char*, int, void*) {
  return true;  // the test compares bytes; nothing is decoded
}

tinygltf::Model load(const std::string& path) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&keep_image_bytes, nullptr);
  tinygltf::Model m;
  std::string err, warn;
  EXPECT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, path)) << err;
  return m;
}

std::vector<unsigned char> view_bytes(const tinygltf::Model& m, int view) {
  const auto& v = m.bufferViews[view];
  const auto& b = m.buffers[v.buffer].data;
  return {b.begin() + v.byteOffset, b.begin() + v.byteOffset + v.byteLength};
}

int add_view(tinygltf::Model& m, const std::vector<unsigned char>& bytes) {
  auto& data = m.buffers[0].data;
  data.resize((data.size() + 3) & ~size_t{3});
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = data.size();
  v.byteLength = bytes.size();
  data.insert(data.end(), bytes.begin(), bytes.end());
  m.bufferViews.push_back(v);
  return static_cast<int>(m.bufferViews.size()) - 1;
}

int add_floats(tinygltf::Model& m, const std::vector<float>& f, int type, bool minmax) {
  std::vector<unsigned char> bytes(f.size() * 4);
  std::memcpy(bytes.data(), f.data(), bytes.size());
  tinygltf::Accessor a;
  a.bufferView = add_view(m, bytes);
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.type = type;
  a.count = f.size() / 3;
  if (minmax) {
    a.minValues = {1e30, 1e30, 1e30};
    a.maxValues = {-1e30, -1e30, -1e30};
    for (size_t i = 0; i < f.size(); ++i) {
      a.minValues[i % 3] = std::min(a.minValues[i % 3], double(f[i]));
      a.maxValues[i % 3] = std::max(a.maxValues[i % 3], double(f[i]));
    }
  }
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

// Two meshes: "face" (a 12 x 12 sheet, targets jawOpen + smile) and "teeth" (a small quad,
// targets jawOpen + clench), a textured material (PNG) and a KTX2 texture (KHR_texture_basisu).
std::string write_two_mesh_character(const test::TempDir& dir, const test::SheetFace& face) {
  tinygltf::Model m;
  m.asset.version = "2.0";
  m.buffers.emplace_back();
  auto mesh_of = [&](const Eigen::Matrix3Xd& v, const std::vector<Eigen::Matrix3Xd>& deltas,
                     const std::vector<std::string>& names, const std::string& name) {
    tinygltf::Mesh mesh;
    mesh.name = name;
    tinygltf::Primitive p;
    std::vector<float> pos;
    for (Eigen::Index i = 0; i < v.cols(); ++i)
      for (int c = 0; c < 3; ++c) pos.push_back(static_cast<float>(v(c, i)));
    p.attributes["POSITION"] = add_floats(m, pos, TINYGLTF_TYPE_VEC3, true);
    tinygltf::Value::Array tn;
    for (size_t k = 0; k < deltas.size(); ++k) {
      std::vector<float> d;
      for (Eigen::Index i = 0; i < v.cols(); ++i)
        for (int c = 0; c < 3; ++c) d.push_back(static_cast<float>(deltas[k](c, i)));
      p.targets.push_back({{"POSITION", add_floats(m, d, TINYGLTF_TYPE_VEC3, true)}});
      tn.emplace_back(names[k]);
      mesh.weights.push_back(0);
    }
    p.mode = TINYGLTF_MODE_POINTS;
    p.material = 0;
    mesh.primitives.push_back(p);
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(tn);
    mesh.extras = tinygltf::Value(extras);
    m.meshes.push_back(mesh);
  };
  mesh_of(face.neutral, {face.deltas[0], face.deltas[1]}, {"jawOpen", "smile"}, "face");
  Eigen::Matrix3Xd teeth(3, 4);
  teeth << 0, 1, 0, 1, -5, -5, -6, -6, 4, 4, 4, 4;
  Eigen::Matrix3Xd drop = Eigen::Matrix3Xd::Zero(3, 4), clench = drop;
  drop.row(1).setConstant(-0.5);
  clench.row(2).setConstant(-0.1);
  mesh_of(teeth, {drop, clench}, {"jawOpen", "clench"}, "teeth");
  // Images: a real 1 x 1 PNG and a "KTX2" (its header only), kept as bytes; the writer must
  // not touch them. (three.js decodes the PNG; a KTX2 that fails to decode it skips.)
  std::vector<unsigned char> png = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48,
      0x44, 0x52, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x08, 0x02, 0x00, 0x00,
      0x00, 0x90, 0x77, 0x53, 0xde, 0x00, 0x00, 0x00, 0x0c, 0x49, 0x44, 0x41, 0x54, 0x78,
      0x9c, 0x63, 0x38, 0xd0, 0x90, 0x00, 0x00, 0x03, 0xa4, 0x01, 0xa1, 0x89, 0x15, 0x57,
      0x62, 0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
  std::vector<unsigned char> ktx = {0xAB, 'K',  'T',  'X',  ' ', '2', '0', 0xBB,
                                    '\r', '\n', 0x1A, '\n', 9,   8,   7};
  tinygltf::Image a, b;
  a.bufferView = add_view(m, png);
  a.mimeType = "image/png";
  b.bufferView = add_view(m, ktx);
  b.mimeType = "image/ktx2";
  m.images = {a, b};
  tinygltf::Texture t0, t1;
  t0.source = 0;
  tinygltf::Value::Object basisu;
  basisu["source"] = tinygltf::Value(1);
  t1.extensions["KHR_texture_basisu"] = tinygltf::Value(basisu);
  m.textures = {t0, t1};
  tinygltf::Material mat;
  mat.name = "skin";
  mat.pbrMetallicRoughness.baseColorTexture.index = 0;
  mat.emissiveTexture.index = 1;
  m.materials = {mat};
  m.extensionsUsed = {"KHR_texture_basisu"};
  tinygltf::Node n0, n1;
  n0.name = "face";
  n0.mesh = 0;
  n1.name = "teeth";
  n1.mesh = 1;
  m.nodes = {n0, n1};
  m.scenes.push_back({});
  m.scenes[0].nodes = {0, 1};
  m.defaultScene = 0;
  const std::string path = dir.file("two_meshes.glb");
  tinygltf::TinyGLTF w;
  EXPECT_TRUE(w.WriteGltfSceneToFile(&m, path, false, true, false, true));
  return path;
}

TEST(GltfPassThrough, ImagesKeptAndSharedTargetsDrivenTogether) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.file("face"));
  const test::SheetFace face = test::write_sheet_face(dir.file("face"));
  const std::string glb = write_two_mesh_character(dir, face);
  auto character = load_character(glb);
  ASSERT_TRUE(character.ok()) << character.status().message();
  ASSERT_EQ(character->meshes.size(), 2u);

  CorrespondenceMap map =
      test::identity_map(face.neutral, {0, 5, 11, 30, 52, 65, 77, 91, 104, 117, 132, 143}, 10.0);
  map.mesh = "face";

  ASSERT_TRUE(save_correspondence_map(map, dir.file("map.json")).ok());
  std::vector<std::string> names;
  for (const auto& c : map.markers) names.push_back(c.name);
  MarkerTake take = make_empty_take(names, 50);
  take.rate_hz = 50;
  Eigen::MatrixXd w(2, 50);
  for (int t = 0; t < 50; ++t) {
    w(0, t) = 0.5 + 0.5 * std::sin(0.2 * t);
    w(1, t) = 0.3 + 0.2 * std::cos(0.1 * t);
    for (size_t i = 0; i < map.markers.size(); ++i) {
      const int v = map.markers[i].vertex;
      // float32 vertex data in the file: build the motion from what the file holds.
      const Eigen::Vector3d p = character->meshes[0].neutral.col(v) +
                                w(0, t) * character->meshes[0].targets[0].deltas.col(v) +
                                w(1, t) * character->meshes[0].targets[1].deltas.col(v);
      take.positions.block<3, 1>(3 * i, t) = 10 * p;
    }
  }
  update_validity(take);
  ASSERT_TRUE(write_take(take, dir.file("line.c3d")).ok());
  RetargetOptions o;
  o.character = glb;
  o.map = dir.file("map.json");
  o.takes = {dir.file("line.c3d")};
  o.out = dir.file("out.glb");
  Status s = retarget(o, nullptr);
  ASSERT_TRUE(s.ok()) << s.message();

  const tinygltf::Model in = load(glb), out = load(o.out);
  ASSERT_EQ(out.images.size(), 2u);
  for (int i = 0; i < 2; ++i)
    EXPECT_EQ(view_bytes(out, out.images[i].bufferView), view_bytes(in, in.images[i].bufferView));
  EXPECT_EQ(out.images[1].mimeType, "image/ktx2");
  ASSERT_EQ(out.textures.size(), 2u);
  EXPECT_TRUE(out.textures[1].extensions.count("KHR_texture_basisu"));
  EXPECT_EQ(out.materials.size(), 1u);
  EXPECT_EQ(out.materials[0].name, "skin");

  // One animation, a weights channel on both nodes; teeth's jawOpen follows face's jawOpen.
  ASSERT_EQ(out.animations.size(), 1u);
  std::map<std::string, Eigen::MatrixXd> by_node;
  for (const auto& ch : out.animations[0].channels) {
    ASSERT_EQ(ch.target_path, "weights");
    const auto& acc = out.accessors[out.animations[0].samplers[ch.sampler].output];
    const auto bytes = view_bytes(out, acc.bufferView);
    const float* f = reinterpret_cast<const float*>(bytes.data() + acc.byteOffset);
    Eigen::MatrixXd m(2, 50);
    for (int i = 0; i < 100; ++i) m(i % 2, i / 2) = f[i];
    by_node[out.nodes[ch.target_node].name] = m;
  }
  ASSERT_EQ(by_node.size(), 2u);
  EXPECT_LT((by_node["face"] - w).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(by_node["teeth"].row(0), by_node["face"].row(0));
  EXPECT_TRUE(by_node["teeth"].row(1).isZero(0));  // "clench" is not a face target
}

}  // namespace
}  // namespace rigcast
