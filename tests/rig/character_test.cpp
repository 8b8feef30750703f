#include "rigcast/rig/character.h"

#include <gtest/gtest.h>
#include <meshoptimizer.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "character_test_util.h"
#include "rigcast/rig/character_assimp.h"
#include "rigcast/rig/character_gltf.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/rig/character_obj_folder.h"
#include "rigcast/rig/character_source.h"
#include "test_util.h"

namespace rigcast {
namespace {

using nlohmann::json;

// ---- helpers
// -------------------------------------------------------------------------------------

std::string base64(const std::vector<uint8_t>& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < in.size(); i += 3) {
    uint32_t v = uint32_t{in[i]} << 16;
    if (i + 1 < in.size()) v |= uint32_t{in[i + 1]} << 8;
    if (i + 2 < in.size()) v |= in[i + 2];
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += i + 1 < in.size() ? k[(v >> 6) & 63] : '=';
    out += i + 2 < in.size() ? k[v & 63] : '=';
  }
  return out;
}

struct Bytes {
  std::vector<uint8_t> b;
  template <typename T>
  void put(T v) {
    uint8_t raw[sizeof(T)];
    std::memcpy(raw, &v, sizeof(T));
    b.insert(b.end(), raw, raw + sizeof(T));
  }
  void pad4() {
    while (b.size() % 4) b.push_back(0);
  }
  size_t size() const { return b.size(); }
};

Expected<Character> load_json(const json& doc, const std::string& name = "t.gltf") {
  const std::string s = doc.dump();
  return load_gltf_character_from_memory(
      std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()), s.size()), name, false);
}

std::vector<uint8_t> make_glb(const json& doc, const std::vector<uint8_t>& bin) {
  std::string js = doc.dump();
  while (js.size() % 4) js += ' ';
  std::vector<uint8_t> bin4 = bin;
  while (bin4.size() % 4) bin4.push_back(0);
  Bytes out;
  out.put<uint32_t>(0x46546C67);
  out.put<uint32_t>(2);
  out.put<uint32_t>(static_cast<uint32_t>(12 + 8 + js.size() + 8 + bin4.size()));
  out.put<uint32_t>(static_cast<uint32_t>(js.size()));
  out.put<uint32_t>(0x4E4F534A);
  out.b.insert(out.b.end(), js.begin(), js.end());
  out.put<uint32_t>(static_cast<uint32_t>(bin4.size()));
  out.put<uint32_t>(0x004E4942);
  out.b.insert(out.b.end(), bin4.begin(), bin4.end());
  return out.b;
}

// A two-primitive mesh exercising byteStride, normalized int16 positions, sparse targets (with
// and without a base bufferView), implicit indices and a matrix node.
struct SyntheticGltf {
  json doc;
  std::vector<uint8_t> bin;
};

SyntheticGltf synthetic() {
  Bytes b;
  // bufferView 0 @0: 3 positions, normalized int16 VEC3, interleaved at stride 8 (2 pad bytes).
  const int16_t p0[3][3] = {{32767, 0, 0}, {0, 32767, 0}, {0, 0, -32768}};
  for (auto& p : p0) {
    b.put<int16_t>(p[0]);
    b.put<int16_t>(p[1]);
    b.put<int16_t>(p[2]);
    b.put<int16_t>(0x7777);  // padding, must be skipped
  }
  // bufferView 1 @24: indices uint16 [2, 1, 0] (+ pad)
  const size_t bv1 = b.size();
  b.put<uint16_t>(2);
  b.put<uint16_t>(1);
  b.put<uint16_t>(0);
  b.pad4();
  // bufferView 2 @32: sparse indices uint8 [2] (+pad), bufferView 3 @36: sparse float value
  const size_t bv2 = b.size();
  b.put<uint8_t>(2);
  b.pad4();
  const size_t bv3 = b.size();
  b.put<float>(0.5f);
  b.put<float>(0.f);
  b.put<float>(0.25f);
  // bufferView 4: primitive 1 positions, float, stride 16; second target dense at stride 16
  const size_t bv4 = b.size();
  const float p1[3][3] = {{10, 20, 30}, {11, 21, 31}, {12, 22, 32}};
  for (auto& p : p1) {
    for (float f : p) b.put<float>(f);
    b.put<float>(-999.f);
  }
  // bufferView 5: dense float deltas for primitive 1 target 0 (tight)
  const size_t bv5 = b.size();
  for (int v = 0; v < 3; ++v)
    for (int k = 0; k < 3; ++k) b.put<float>(0.1f * (v + 1) * (k + 1));
  // bufferView 6 / 7: sparse override of primitive 1 target 0 at vertex 1 (uint16 index)
  const size_t bv6 = b.size();
  b.put<uint16_t>(1);
  b.pad4();
  const size_t bv7 = b.size();
  b.put<float>(7.f);
  b.put<float>(8.f);
  b.put<float>(9.f);
  const size_t end = b.size();

  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"buffers", json::array({{{"byteLength", end},
                                {"uri", "data:application/octet-stream;base64," + base64(b.b)}}})},
      {"bufferViews",
       json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 24}, {"byteStride", 8}},
                    {{"buffer", 0}, {"byteOffset", bv1}, {"byteLength", 6}},
                    {{"buffer", 0}, {"byteOffset", bv2}, {"byteLength", 1}},
                    {{"buffer", 0}, {"byteOffset", bv3}, {"byteLength", 12}},
                    {{"buffer", 0}, {"byteOffset", bv4}, {"byteLength", 48}, {"byteStride", 16}},
                    {{"buffer", 0}, {"byteOffset", bv5}, {"byteLength", 36}},
                    {{"buffer", 0}, {"byteOffset", bv6}, {"byteLength", 2}},
                    {{"buffer", 0}, {"byteOffset", bv7}, {"byteLength", 12}}})},
      {"accessors",
       json::array({
           // 0: prim 0 POSITION normalized int16
           {{"bufferView", 0},
            {"componentType", 5122},
            {"normalized", true},
            {"count", 3},
            {"type", "VEC3"}},
           // 1: prim 0 indices
           {{"bufferView", 1}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}},
           // 2: prim 0 target 0: sparse only (no bufferView)
           {{"componentType", 5126},
            {"count", 3},
            {"type", "VEC3"},
            {"sparse",
             {{"count", 1},
              {"indices", {{"bufferView", 2}, {"componentType", 5121}}},
              {"values", {{"bufferView", 3}}}}}},
           // 3: prim 1 POSITION float, stride 16
           {{"bufferView", 4}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}},
           // 4: prim 1 target 0: dense + sparse override at vertex 1
           {{"bufferView", 5},
            {"componentType", 5126},
            {"count", 3},
            {"type", "VEC3"},
            {"sparse",
             {{"count", 1},
              {"indices", {{"bufferView", 6}, {"componentType", 5123}}},
              {"values", {{"bufferView", 7}}}}}},
       })},
      {"meshes", json::array({{{"name", "face"},
                               {"extras", {{"targetNames", {"jawOpen"}}}},
                               {"primitives",
                                json::array({{{"attributes", {{"POSITION", 0}}},
                                              {"indices", 1},
                                              {"targets", json::array({{{"POSITION", 2}}})}},
                                             {{"attributes", {{"POSITION", 3}}},
                                              {"targets", json::array({{{"POSITION", 4}}})}}})}}})},
      // node 0: matrix = T(1,2,3) * Rz(90 deg) * S(2), child node 1 carries the mesh
      {"nodes", json::array({{{"name", "root"},
                              {"matrix", {0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2, 0, 1, 2, 3, 1}},
                              {"children", {1}}},
                             {{"name", "face_node"}, {"mesh", 0}}})},
      {"scenes", json::array({{{"nodes", {0}}}})},
      {"scene", 0},
  };
  return {doc, b.b};
}

void expect_error(const Expected<Character>& r, const std::string& name, const std::string& text) {
  ASSERT_FALSE(r.ok()) << "expected an error containing: " << text;
  EXPECT_NE(r.status().message().find(text), std::string::npos) << r.status().message();
  EXPECT_EQ(r.status().message().rfind(name + ": ", 0), 0u) << r.status().message();
  EXPECT_EQ(r.status().message().find('\n'), std::string::npos) << r.status().message();
}

// ---- synthetic glTF
// ------------------------------------------------------------------------------

TEST(CharacterGltf, SparseStrideNormalizedAndMatrixNode) {
  const SyntheticGltf g = synthetic();
  auto c = load_json(g.doc);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE(c->Validate().ok());
  EXPECT_EQ(c->format, "gltf");
  ASSERT_EQ(c->meshes.size(), 1u);
  const CharacterMesh& m = c->meshes[0];
  EXPECT_EQ(m.name, "face");
  ASSERT_EQ(m.neutral.cols(), 6);
  EXPECT_EQ(m.primitive_offsets, (std::vector<int>{0, 3}));
  // normalized int16: 32767 -> 1, -32768 -> -1 (clamped)
  EXPECT_EQ(m.neutral.col(0), Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(m.neutral.col(1), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(m.neutral.col(2), Eigen::Vector3d(0, 0, -1));
  // stride 16, padding skipped
  EXPECT_EQ(m.neutral.col(3), Eigen::Vector3d(10, 20, 30));
  EXPECT_EQ(m.neutral.col(5), Eigen::Vector3d(12, 22, 32));
  // triangles: explicit [2,1,0], then implicit [3,4,5]
  ASSERT_EQ(m.triangles.cols(), 2);
  EXPECT_EQ(m.triangles.col(0), Eigen::Vector3i(2, 1, 0));
  EXPECT_EQ(m.triangles.col(1), Eigen::Vector3i(3, 4, 5));
  ASSERT_EQ(m.targets.size(), 1u);
  EXPECT_EQ(m.targets[0].name, "jawOpen");
  const Eigen::Matrix3Xd& d = m.targets[0].deltas;
  EXPECT_EQ(d.col(0), Eigen::Vector3d::Zero());
  EXPECT_EQ(d.col(1), Eigen::Vector3d::Zero());
  EXPECT_EQ(d.col(2), Eigen::Vector3d(0.5, 0, 0.25));  // sparse on zeros
  EXPECT_NEAR(d(1, 3), 0.2, 1e-6);                     // dense ...
  EXPECT_EQ(d.col(4), Eigen::Vector3d(7, 8, 9));       // ... with a sparse override
  EXPECT_NEAR(d(2, 5), 0.9, 1e-6);
  // matrix node decomposed
  ASSERT_EQ(c->nodes.size(), 2u);
  const CharacterNode& root = c->nodes[0];
  EXPECT_TRUE(root.translation.isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE(root.scale.isApprox(Eigen::Vector3d(2, 2, 2)));
  EXPECT_TRUE((root.rotation * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_EQ(c->nodes[1].parent, 0);
  EXPECT_EQ(m.nodes, std::vector<int>{1});
  const Eigen::Vector3d w = node_world_transform(*c, 1) * Eigen::Vector3d(1, 0, 0);
  EXPECT_TRUE(w.isApprox(Eigen::Vector3d(1, 4, 3))) << w.transpose();
  ASSERT_TRUE(c->source);
  EXPECT_TRUE(c->source->has_gltf);
  EXPECT_EQ(c->source->gltf.meshes.size(), 1u);
}

TEST(CharacterGltf, GlbContainer) {
  SyntheticGltf g = synthetic();
  g.doc["buffers"][0].erase("uri");  // the BIN chunk
  const auto glb = make_glb(g.doc, g.bin);
  auto c = load_gltf_character_from_memory(glb, "t.glb", true);
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->format, "glb");
  EXPECT_EQ(c->meshes[0].neutral.col(4), Eigen::Vector3d(11, 21, 31));
  // Truncated header / bad magic
  expect_error(load_gltf_character_from_memory(std::span(glb).first(10), "t.glb", true), "t.glb",
               "expected a GLB header");
  auto bad = glb;
  bad[0] = 'x';
  expect_error(load_gltf_character_from_memory(bad, "t.glb", true), "t.glb", "GLB magic");
  auto longer = glb;
  longer[8] = 0xFF;
  longer[9] = 0xFF;
  expect_error(load_gltf_character_from_memory(longer, "t.glb", true), "t.glb", "GLB length");
}

TEST(CharacterGltf, SkinAndJointsWeights) {
  Bytes b;
  for (int v = 0; v < 3; ++v)
    for (int k = 0; k < 3; ++k) b.put<float>(static_cast<float>(v == k));
  const size_t jo = b.size();
  for (int v = 0; v < 3; ++v) {
    b.put<uint8_t>(0);
    b.put<uint8_t>(1);
    b.put<uint8_t>(0);
    b.put<uint8_t>(0);
  }
  const size_t wo = b.size();
  for (int v = 0; v < 3; ++v) {  // normalized uint16 weights 3/4, 1/4 of 65535
    b.put<uint16_t>(49151);
    b.put<uint16_t>(16384);
    b.put<uint16_t>(0);
    b.put<uint16_t>(0);
  }
  const size_t io = b.size();
  for (int j = 0; j < 2; ++j)
    for (int k = 0; k < 16; ++k) b.put<float>(k % 5 == 0 ? 1.f : (k == 12 ? -j : 0.f));
  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"buffers", json::array({{{"byteLength", b.size()},
                                {"uri", "data:application/octet-stream;base64," + base64(b.b)}}})},
      {"bufferViews", json::array({{{"buffer", 0}, {"byteLength", jo}},
                                   {{"buffer", 0}, {"byteOffset", jo}, {"byteLength", wo - jo}},
                                   {{"buffer", 0}, {"byteOffset", wo}, {"byteLength", io - wo}},
                                   {{"buffer", 0}, {"byteOffset", io}, {"byteLength", 128}}})},
      {"accessors",
       json::array({{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}},
                    {{"bufferView", 1}, {"componentType", 5121}, {"count", 3}, {"type", "VEC4"}},
                    {{"bufferView", 2},
                     {"componentType", 5123},
                     {"normalized", true},
                     {"count", 3},
                     {"type", "VEC4"}},
                    {{"bufferView", 3}, {"componentType", 5126}, {"count", 2}, {"type", "MAT4"}}})},
      {"meshes",
       json::array({{{"primitives",
                      json::array({{{"attributes",
                                     {{"POSITION", 0}, {"JOINTS_0", 1}, {"WEIGHTS_0", 2}}}}})}}})},
      {"skins", json::array({{{"name", "rig"}, {"joints", {1, 2}}, {"inverseBindMatrices", 3}}})},
      {"nodes", json::array({{{"mesh", 0}, {"skin", 0}},
                             {{"name", "Bip01 Head"}, {"children", {2}}},
                             {{"name", "Bip01 MJaw"}, {"translation", {0, -1, 0}}}})},
      {"animations",
       json::array({{{"name", "talk"}, {"channels", json::array()}, {"samplers", json::array()}}})},
  };
  auto c = load_json(doc);
  ASSERT_TRUE(c.ok()) << c.status().message();
  ASSERT_EQ(c->skins.size(), 1u);
  EXPECT_EQ(c->skins[0].joints, (std::vector<int>{1, 2}));
  EXPECT_EQ(c->skins[0].inverse_bind[1](0, 3), -1.0);  // column-major: element 12 = m(0, 3)
  EXPECT_EQ(c->skins[0].inverse_bind[0], Eigen::Matrix4d::Identity());
  const CharacterMesh& m = c->meshes[0];
  EXPECT_EQ(m.joints.col(2), Eigen::Vector4i(0, 1, 0, 0));
  EXPECT_NEAR(m.weights(0, 0), 0.75, 1e-4);
  EXPECT_NEAR(m.weights.col(1).sum(), 1.0, 1e-12);
  EXPECT_EQ(c->animations, std::vector<std::string>{"talk"});
  const json s = character_summary_json(*c);
  EXPECT_EQ(s["joints"], json({"Bip01 Head", "Bip01 MJaw"}));
  EXPECT_EQ(s["meshes"][0]["vertices"], 3);
  EXPECT_EQ(s["animations"], json({"talk"}));
  EXPECT_EQ(s["nodes"], 3);
}

TEST(CharacterGltf, UntrustedRangesAreErrors) {
  {
    SyntheticGltf g = synthetic();
    g.doc["accessors"][0]["count"] = 4;  // 4 elements at stride 8 do not fit 24 bytes
    g.doc["accessors"][2]["count"] = 4;
    expect_error(load_json(g.doc), "t.gltf", "past its end");
  }
  {
    SyntheticGltf g = synthetic();
    g.doc["bufferViews"][0]["byteLength"] = 1 << 20;  // view past the buffer
    expect_error(load_json(g.doc), "t.gltf", "expected bytes inside buffer 0");
  }
  {
    SyntheticGltf g = synthetic();
    g.doc["accessors"][2]["count"] = 2;  // sparse index 2 >= count ... and count mismatch
    expect_error(load_json(g.doc), "t.gltf", "expected count 3");
  }
  {
    SyntheticGltf g = synthetic();
    g.doc["accessors"][2]["count"] = 1000000000;  // no bufferView: a count nothing justifies
    g.doc["accessors"][0]["count"] = 1000000000;
    expect_error(load_json(g.doc), "t.gltf", "");
  }
  {
    SyntheticGltf g = synthetic();
    g.doc["nodes"][1]["children"] = {0};  // a cycle
    expect_error(load_json(g.doc), "t.gltf", "");
  }
  expect_error(load_json(json::array()), "t.gltf", "expected a glTF JSON object");
  const std::string junk = "{\"asset\": ";
  expect_error(
      load_gltf_character_from_memory(
          std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(junk.data()), junk.size()),
          "t.gltf", false),
      "t.gltf", "malformed JSON");
  {
    SyntheticGltf g = synthetic();  // external files are refused from memory
    g.doc["buffers"][0]["uri"] = "/etc/passwd";
    expect_error(load_json(g.doc), "t.gltf", "");
  }
}

TEST(CharacterGltf, MeshoptDocumentErrors) {
  SyntheticGltf g = synthetic();
  g.doc["extensionsUsed"] = {"EXT_meshopt_compression"};
  g.doc["buffers"].push_back(
      {{"byteLength", 24}, {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}});
  g.doc["bufferViews"][0]["buffer"] = 1;
  g.doc["bufferViews"][0]["extensions"] = {{"EXT_meshopt_compression",
                                            {{"buffer", 0},
                                             {"byteLength", 10},
                                             {"byteStride", 8},
                                             {"count", 3},
                                             {"mode", "ATTRIBUTES"}}}};
  // 10 bytes of garbage are not a meshopt vertex stream
  expect_error(load_json(g.doc), "t.gltf", "meshopt ATTRIBUTES stream");
  g.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["byteStride"] = 6;
  expect_error(load_json(g.doc), "t.gltf", "multiple of 4");
  g.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["byteStride"] = 8;
  g.doc["bufferViews"][0]["extensions"]["EXT_meshopt_compression"]["count"] = 4;
  expect_error(load_json(g.doc), "t.gltf", "count * byteStride");
  g.doc["buffers"][1]["byteLength"] = 1ull << 40;
  expect_error(load_json(g.doc), "t.gltf", "fallback buffers of at most");
}

// A gltfpack-style file made here: positions, one morph target and indices compressed with
// meshoptimizer's encoders into buffer 0, buffer 1 the fallback without data.
TEST(CharacterGltf, MeshoptCompressedGlb) {
  const float pos[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  const float up[4][3] = {{0, 0, 0.5f}, {0, 0, 0}, {0, 0, 0}, {0, 0, 0.25f}};
  const uint16_t idx[6] = {0, 1, 2, 1, 3, 2};
  auto encode_vertices = [](const void* v, size_t count, size_t stride) {
    std::vector<uint8_t> out(meshopt_encodeVertexBufferBound(count, stride));
    out.resize(meshopt_encodeVertexBuffer(out.data(), out.size(), v, count, stride));
    return out;
  };
  std::vector<uint8_t> e_pos = encode_vertices(pos, 4, 12), e_up = encode_vertices(up, 4, 12);
  std::vector<uint8_t> e_idx(meshopt_encodeIndexBufferBound(6, 4));
  e_idx.resize(meshopt_encodeIndexBuffer(e_idx.data(), e_idx.size(), idx, 6));
  Bytes bin;
  auto append = [&](const std::vector<uint8_t>& v) {
    const size_t off = bin.size();
    bin.b.insert(bin.b.end(), v.begin(), v.end());
    bin.pad4();
    return off;
  };
  const size_t o_pos = append(e_pos), o_up = append(e_up), o_idx = append(e_idx);
  auto ext = [](size_t off, size_t len, int stride, int count, const char* mode) {
    return json{{"EXT_meshopt_compression",
                 {{"buffer", 0},
                  {"byteOffset", off},
                  {"byteLength", len},
                  {"byteStride", stride},
                  {"count", count},
                  {"mode", mode}}}};
  };
  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"extensionsUsed", {"EXT_meshopt_compression"}},
      {"extensionsRequired", {"EXT_meshopt_compression"}},
      {"buffers",
       json::array({{{"byteLength", bin.size()}},
                    {{"byteLength", 108},
                     {"extensions", {{"EXT_meshopt_compression", {{"fallback", true}}}}}}})},
      {"bufferViews", json::array({{{"buffer", 1},
                                    {"byteOffset", 0},
                                    {"byteLength", 48},
                                    {"byteStride", 12},
                                    {"extensions", ext(o_pos, e_pos.size(), 12, 4, "ATTRIBUTES")}},
                                   {{"buffer", 1},
                                    {"byteOffset", 48},
                                    {"byteLength", 48},
                                    {"byteStride", 12},
                                    {"extensions", ext(o_up, e_up.size(), 12, 4, "ATTRIBUTES")}},
                                   {{"buffer", 1},
                                    {"byteOffset", 96},
                                    {"byteLength", 12},
                                    {"extensions", ext(o_idx, e_idx.size(), 2, 6, "TRIANGLES")}}})},
      {"accessors",
       json::array(
           {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
            {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
            {{"bufferView", 2}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}})},
      {"meshes", json::array({{{"name", "quad"},
                               {"extras", {{"targetNames", {"up"}}}},
                               {"primitives",
                                json::array({{{"attributes", {{"POSITION", 0}}},
                                              {"indices", 2},
                                              {"targets", json::array({{{"POSITION", 1}}})}}})}}})},
      {"nodes", json::array({{{"name", "n"}, {"mesh", 0}}})},
  };
  const auto glb = make_glb(doc, bin.b);
  auto c = load_gltf_character_from_memory(glb, "q.glb", true);
  ASSERT_TRUE(c.ok()) << c.status().message();
  const CharacterMesh& m = c->meshes[0];
  ASSERT_EQ(m.neutral.cols(), 4);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(m.neutral.col(v), Eigen::Vector3d(pos[v][0], pos[v][1], pos[v][2])) << v;
    EXPECT_EQ(m.targets[0].deltas.col(v), Eigen::Vector3d(up[v][0], up[v][1], up[v][2])) << v;
  }
  ASSERT_EQ(m.triangles.cols(), 2);
  // meshopt may rotate a triangle's corners; compare as sets of rotations.
  auto same_triangle = [](Eigen::Vector3i a, Eigen::Vector3i b) {
    for (int r = 0; r < 3; ++r)
      if (a == Eigen::Vector3i(b[r], b[(r + 1) % 3], b[(r + 2) % 3])) return true;
    return false;
  };
  EXPECT_TRUE(same_triangle(m.triangles.col(0), Eigen::Vector3i(0, 1, 2)));
  EXPECT_TRUE(same_triangle(m.triangles.col(1), Eigen::Vector3i(1, 3, 2)));
  const tinygltf::Model& g = c->source->gltf;
  EXPECT_TRUE(g.extensionsUsed.empty());
  EXPECT_TRUE(g.extensionsRequired.empty());
  EXPECT_EQ(g.buffers[1].data.size(), 108u);
  EXPECT_EQ(g.buffers[0].data, bin.b);  // the BIN chunk is kept byte for byte

  // A corrupt stream is an error, not a crash.
  auto broken = glb;
  broken[broken.size() - bin.size() + o_idx] ^= 0xFF;
  expect_error(load_gltf_character_from_memory(broken, "q.glb", true), "q.glb", "");
}

// ---- OBJ folder
// ----------------------------------------------------------------------------------

void write_file(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

TEST(CharacterObjFolder, ShapesAndErrors) {
  test::TempDir dir;
  const std::string faces = "vt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nf 1/1 2/2 3/3\nf 2/4 4/1 3/2\n";
  write_file(dir.file("face_neutral.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0.5\n" + faces);
  write_file(dir.file("smile.obj"), "v 0 0 0\nv 1.5 0 0\nv 0 1 0\nv 1 1 0.5\n" + faces);
  write_file(dir.file("blink.obj"), "v 0 0 0.25\nv 1 0 0\nv 0 1 0\nv 1 1 0.5\n" + faces);
  write_file(dir.file("notes.txt"), "ignored");
  auto c = load_obj_folder_character(dir.path().string());
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_TRUE(c->Validate().ok());
  EXPECT_EQ(c->format, "obj-folder");
  const CharacterMesh& m = c->meshes[0];
  EXPECT_EQ(m.name, "face_neutral");
  EXPECT_EQ(m.neutral.cols(), 4);
  EXPECT_EQ(m.neutral.col(3), Eigen::Vector3d(1, 1, 0.5));
  ASSERT_EQ(m.triangles.cols(), 2);
  EXPECT_EQ(m.triangles.col(1), Eigen::Vector3i(1, 3, 2));
  ASSERT_EQ(m.targets.size(), 2u);
  EXPECT_EQ(m.targets[0].name, "blink");  // sorted by name
  EXPECT_EQ(m.targets[1].name, "smile");
  EXPECT_EQ(m.targets[0].deltas.col(0), Eigen::Vector3d(0, 0, 0.25));
  EXPECT_EQ(m.targets[1].deltas.col(1), Eigen::Vector3d(0.5, 0, 0));
  EXPECT_EQ(m.targets[1].deltas.col(0), Eigen::Vector3d::Zero());
  // load_character dispatches directories here
  auto d = load_character(dir.path().string());
  ASSERT_TRUE(d.ok()) << d.status().message();
  EXPECT_EQ(d->meshes[0].targets.size(), 2u);

  // Explicit neutral: the other files become targets.
  auto e = load_obj_folder_character(dir.path().string(), "smile.obj");
  ASSERT_TRUE(e.ok()) << e.status().message();
  EXPECT_EQ(e->meshes[0].targets[1].name, "face_neutral");
  EXPECT_EQ(e->meshes[0].targets[1].deltas.col(1), Eigen::Vector3d(-0.5, 0, 0));

  // A shape with another vertex count names the file and both counts.
  write_file(dir.file("broken.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\n");
  auto bad = load_obj_folder_character(dir.path().string());
  ASSERT_FALSE(bad.ok());
  const std::string& msg = bad.status().message();
  EXPECT_NE(msg.find("broken.obj"), std::string::npos) << msg;
  EXPECT_NE(msg.find("expected 4 vertices"), std::string::npos) << msg;
  EXPECT_NE(msg.find("found 3"), std::string::npos) << msg;
  std::remove(dir.file("broken.obj").c_str());

  write_file(dir.file("junk.obj"), "v 0 0 zero\n");
  auto junk = load_obj_folder_character(dir.path().string());
  ASSERT_FALSE(junk.ok());
  EXPECT_NE(junk.status().message().find("junk.obj: line 1: expected 3 vertex coordinates"),
            std::string::npos)
      << junk.status().message();
  std::remove(dir.file("junk.obj").c_str());

  write_file(dir.file("other_neutral.obj"), "v 0 0 0\n");
  auto ambiguous = load_obj_folder_character(dir.path().string());
  ASSERT_FALSE(ambiguous.ok());
  EXPECT_NE(ambiguous.status().message().find("2 candidates"), std::string::npos);
  EXPECT_FALSE(load_obj_folder_character(dir.path().string(), "missing.obj").ok());
}

// Found by fuzz_obj_folder: a neutral with the face `f /3/1` (no vertex index) reached OpenMesh's
// OBJ reader, whose assertion aborted the process. The strict reader now rejects it first, with
// the file and line. (The fuzzer packs a folder into one input; this one is a lone neutral.obj.)
// Loads tests/regressions/NAME as the neutral.obj of a folder and expects an error that
// contains `message`.
void expect_obj_neutral_error(const std::string& name, const std::string& message) {
  const std::string crash = std::string(RIGCAST_SOURCE_DIR) + "/tests/regressions/" + name;
  std::ifstream f(crash, std::ios::binary);
  ASSERT_TRUE(f) << crash;
  test::TempDir dir;
  write_file(dir.file("neutral.obj"),
             std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>()));
  auto c = load_obj_folder_character(dir.path().string());
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find(message), std::string::npos) << c.status().message();
}

TEST(CharacterObjFolderRegression, FaceWithoutAVertexIndexIsAnError) {
  expect_obj_neutral_error("fuzz_obj_folder_face_without_vertex_index.txt",
                           "neutral.obj: line 9: expected a vertex index, found '/3/1'");
}

// Found by fuzz_obj_folder: a neutral whose face line is "f\v33v ..." (a vertical tab after the
// f). The strict reader did not split on \v and skipped the line, OpenMesh's reader did and
// aborted on it; both now see a face, and the strict reader rejects its index first.
TEST(CharacterObjFolderRegression, FaceAfterAVerticalTabIsAnError) {
  expect_obj_neutral_error("fuzz_obj_folder_face_after_vertical_tab.txt",
                           "neutral.obj: line 4: expected a vertex index, found '33v'");
}

// ---- conformance on the shared data
// --------------------------------------------------------------

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

int target_index(const CharacterMesh& m, const std::string& name) {
  for (size_t k = 0; k < m.targets.size(); ++k)
    if (m.targets[k].name == name) return static_cast<int>(k);
  return -1;
}

std::vector<std::string> joint_names(const Character& c, int skin) {
  std::vector<std::string> out;
  for (int j : c.skins[skin].joints) out.push_back(c.nodes[j].name);
  return out;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

TEST(CharacterConformance, RocketboxGlb) {
  RIGCAST_REQUIRE_SHARED_DATA();
  const auto t0 = std::chrono::steady_clock::now();
  auto c = load_character(shared + "/rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb");
  std::printf("  load glb: %.1f ms\n", ms_since(t0));
  ASSERT_TRUE(c.ok()) << c.status().message();
  EXPECT_EQ(c->format, "glb");
  EXPECT_EQ(c->nodes.size(), 82u);
  ASSERT_EQ(c->meshes.size(), 1u);
  const CharacterMesh& m = c->meshes[0];
  EXPECT_EQ(m.neutral.cols(), 2553 + 1677 + 354);
  EXPECT_EQ(m.primitive_offsets, (std::vector<int>{0, 2553, 4230}));
  EXPECT_EQ(m.triangles.cols(), (12066 + 9120 + 906) / 3);  // the three index accessors
  ASSERT_EQ(m.targets.size(), 67u);
  EXPECT_EQ(m.targets[0].name, "AA_VI_00_Sil");
  EXPECT_EQ(m.targets[66].name, "AK_52_TongueOut");
  EXPECT_EQ(target_index(m, "AK_25_JawOpen"), 39);
  // Values checked with a Python reader of the same file.
  EXPECT_NEAR(m.neutral(1, 0), 0.9752961993217468, 1e-7);
  EXPECT_NEAR(m.neutral(0, 100), -0.1809985339641571, 1e-7);
  EXPECT_NEAR(m.neutral.row(0).maxCoeff(), 0.6741140484809875, 1e-7);  // accessor 0 max
  const Eigen::Matrix3Xd& jaw = m.targets[39].deltas;
  EXPECT_NEAR(jaw.colwise().norm().maxCoeff(), 0.01877453123034873, 1e-7);
  EXPECT_NEAR(jaw(1, 3430), -0.018734335899353027, 1e-7);
  ASSERT_EQ(c->skins.size(), 1u);
  EXPECT_EQ(c->skins[0].joints.size(), 80u);
  EXPECT_TRUE(contains(joint_names(*c, 0), "Bip01 MJaw"));
  const int root = c->find_node("Bip01");
  ASSERT_GE(root, 0);
  EXPECT_EQ(c->nodes[root].parent, -1);
  EXPECT_NEAR(c->nodes[root].scale.x(), 0.01, 1e-8);
  EXPECT_NEAR(Eigen::AngleAxisd(c->nodes[root].rotation).angle(), M_PI / 2, 1e-5);
  EXPECT_EQ(m.joints.cols(), m.neutral.cols());
  EXPECT_NEAR(m.weights.colwise().sum().minCoeff(), 1.0, 1e-6);
  const json s = character_summary_json(*c);
  EXPECT_EQ(s["meshes"][0]["morph_targets"].size(), 67u);
  EXPECT_EQ(s["meshes"][0]["primitives"][1], json({{"offset", 2553}, {"vertices", 1677}}));
  EXPECT_EQ(s["joints"].size(), 80u);
}

struct WorldGeometry {
  Eigen::Vector3d lo, hi;
  Eigen::Matrix3d linear;
};

WorldGeometry world_geometry(const Character& c) {
  const CharacterMesh& m = c.meshes[0];
  const Eigen::Affine3d w = node_world_transform(c, m.nodes.at(0));
  const Eigen::Matrix3Xd p = w * m.neutral;
  return {p.rowwise().minCoeff(), p.rowwise().maxCoeff(), w.linear()};
}

TEST(CharacterConformance, RocketboxMeshoptGlbMatchesUncompressed) {
  RIGCAST_REQUIRE_SHARED_DATA();
  auto a = load_character(shared + "/rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.glb");
  const auto t0 = std::chrono::steady_clock::now();
  auto b =
      load_character(shared + "/rigs/rocketbox/Male_Adult_08_facial_arkit_visemes.meshopt.glb");
  std::printf("  load meshopt glb: %.1f ms\n", ms_since(t0));
  ASSERT_TRUE(a.ok()) << a.status().message();
  ASSERT_TRUE(b.ok()) << b.status().message();
  const CharacterMesh& ma = a->meshes[0];
  const CharacterMesh& mb = b->meshes[0];
  EXPECT_EQ(mb.neutral.cols(), 4069);  // accessor 0 count
  EXPECT_EQ(mb.primitive_offsets, std::vector<int>{0});
  EXPECT_EQ(mb.triangles.cols(), 22092 / 3);
  // Quantized (uint16) mesh space: accessor 0 min/max from the JSON.
  EXPECT_EQ(mb.neutral.rowwise().minCoeff(), Eigen::Vector3d(73, 217, 220));
  EXPECT_EQ(mb.neutral.rowwise().maxCoeff(), Eigen::Vector3d(11851, 16166, 3179));
  ASSERT_EQ(mb.targets.size(), ma.targets.size());
  for (size_t k = 0; k < ma.targets.size(); ++k) EXPECT_EQ(mb.targets[k].name, ma.targets[k].name);
  EXPECT_EQ(b->skins.at(0).joints.size(), 80u);
  EXPECT_TRUE(contains(joint_names(*b, 0), "Bip01 MJaw"));
  // World-space bounding boxes agree within a few quantization steps (world units = m * 0.01).
  const WorldGeometry ga = world_geometry(*a), gb = world_geometry(*b);
  const double step = gb.linear.col(0).norm();  // one quantized unit in world space
  EXPECT_LT((ga.lo - gb.lo).cwiseAbs().maxCoeff(), 2 * step)
      << ga.lo.transpose() << " / " << gb.lo.transpose();
  EXPECT_LT((ga.hi - gb.hi).cwiseAbs().maxCoeff(), 2 * step)
      << ga.hi.transpose() << " / " << gb.hi.transpose();
  std::printf("  world bbox difference: %.3g / %.3g (quantization step %.3g)\n",
              (ga.lo - gb.lo).cwiseAbs().maxCoeff(), (ga.hi - gb.hi).cwiseAbs().maxCoeff(), step);
  // Skinned, the bind pose is in metres (gltfpack folds the dequantization into the inverse bind
  // matrices); both files agree within a quantization step of 0.11 mm.
  const Eigen::Matrix3Xd sa = test::skinned_rest(*a), sb = test::skinned_rest(*b);
  EXPECT_LT((sa.rowwise().maxCoeff() - sb.rowwise().maxCoeff()).cwiseAbs().maxCoeff(), 2e-4);
  EXPECT_LT((sa.rowwise().minCoeff() - sb.rowwise().minCoeff()).cwiseAbs().maxCoeff(), 2e-4);
  EXPECT_NEAR(sa.row(1).maxCoeff(), 1.8248, 1e-4);
  // Targets: the largest world-space delta agrees within quantization.
  for (const std::string name : {"AK_25_JawOpen", "AA_VI_01_PP", "AK_52_TongueOut"}) {
    const int ka = target_index(ma, name), kb = target_index(mb, name);
    ASSERT_GE(ka, 0);
    ASSERT_GE(kb, 0);
    const double da = (ga.linear * ma.targets[ka].deltas).colwise().norm().maxCoeff();
    const double db = (gb.linear * mb.targets[kb].deltas).colwise().norm().maxCoeff();
    EXPECT_GT(da, 0) << name;
    std::printf("  %s: max world |delta| %.4g (glb) vs %.4g (meshopt), step %.3g\n", name.c_str(),
                da, db, step);
    EXPECT_NEAR(da, db, 2 * step + 0.01 * da) << name;
  }
  // The decoded document no longer needs the extension, and its images/buffers are plain.
  ASSERT_TRUE(b->source && b->source->has_gltf);
  const tinygltf::Model& g = b->source->gltf;
  EXPECT_EQ(std::count(g.extensionsRequired.begin(), g.extensionsRequired.end(),
                       "EXT_meshopt_compression"),
            0);
  EXPECT_EQ(
      std::count(g.extensionsRequired.begin(), g.extensionsRequired.end(), "KHR_mesh_quantization"),
      1);
  for (const auto& bv : g.bufferViews)
    EXPECT_EQ(bv.extensions.count("EXT_meshopt_compression"), 0u);
  EXPECT_EQ(g.buffers.at(1).data.size(), 1286280u);
}

TEST(CharacterConformance, RocketboxFbx) {
  RIGCAST_REQUIRE_SHARED_DATA();
  for (const std::string file : {"Male_Adult_08_facial.fbx", "Female_Adult_01_facial.fbx"}) {
    const auto t0 = std::chrono::steady_clock::now();
    auto c = load_character(shared + "/rigs/rocketbox/" + file);
    std::printf("  load %s: %.1f ms\n", file.c_str(), ms_since(t0));
    ASSERT_TRUE(c.ok()) << c.status().message();
    EXPECT_EQ(c->format, "fbx");
    EXPECT_TRUE(c->Validate().ok());
    // One FBX mesh, split by Assimp into material primitives.
    ASSERT_EQ(c->meshes.size(), 1u) << file;
    const CharacterMesh& m = c->meshes[0];
    EXPECT_EQ(m.primitive_offsets.size(), 3u);
    ASSERT_EQ(m.targets.size(), 175u);
    EXPECT_EQ(m.targets[0].name, "AA_VI_00_Sil");
    const int jaw = target_index(m, "AK_25_JawOpen");
    ASSERT_GE(jaw, 0);
    for (const char* n : {"AA_VI_01_PP", "AK_52_TongueOut"}) EXPECT_GE(target_index(m, n), 0) << n;
    const double jaw_max = m.targets[jaw].deltas.colwise().norm().maxCoeff();
    EXPECT_GT(jaw_max, 0.5) << file;  // cm
    if (file == "Male_Adult_08_facial.fbx") {
      // The glb is the same character converted to metres by Blender: 0.018774531 m.
      EXPECT_NEAR(jaw_max, 1.8774531, 1e-4);
    }
    ASSERT_EQ(c->skins.size(), 1u);
    EXPECT_EQ(c->skins[0].joints.size(), 80u);
    EXPECT_TRUE(contains(joint_names(*c, 0), "Bip01 MJaw"));
    EXPECT_EQ(m.joints.cols(), m.neutral.cols());
    std::printf("  %s: %ld vertices, %ld triangles\n", file.c_str(),
                static_cast<long>(m.neutral.cols()), static_cast<long>(m.triangles.cols()));
  }
}

TEST(CharacterConformance, IctFaceKitFolder) {
  RIGCAST_REQUIRE_SHARED_DATA();
  const auto t0 = std::chrono::steady_clock::now();
  auto c = load_character(shared + "/rigs/ict-facekit");
  std::printf("  load ict-facekit: %.1f ms\n", ms_since(t0));
  ASSERT_TRUE(c.ok()) << c.status().message();
  const CharacterMesh& m = c->meshes[0];
  EXPECT_EQ(m.name, "generic_neutral_mesh");
  EXPECT_EQ(m.neutral.cols(), 26719);
  EXPECT_EQ(m.triangles.cols(), 52220);  // 25,836 quads + 548 triangles
  ASSERT_EQ(m.targets.size(), 2u);
  EXPECT_EQ(m.targets[0].name, "eyeBlink_L");
  EXPECT_EQ(m.targets[1].name, "jawOpen");
  // Values from a Python reader of the OBJ files.
  EXPECT_EQ(m.neutral.col(0), Eigen::Vector3d(0.0, -2.48251, 11.8387));
  EXPECT_EQ(m.neutral.col(26718), Eigen::Vector3d(-5.07248, 2.84276, 8.72492));
  Eigen::Index at;
  EXPECT_NEAR(m.targets[1].deltas.colwise().norm().maxCoeff(&at), 4.198653461122983, 1e-12);
  EXPECT_EQ(at, 964);
  EXPECT_NEAR(m.targets[1].deltas(1, 964), -3.01579, 1e-12);
  EXPECT_NEAR(m.targets[0].deltas.colwise().norm().maxCoeff(&at), 1.7791781896426229, 1e-12);
  EXPECT_EQ(at, 25452);
}

}  // namespace
}  // namespace rigcast
