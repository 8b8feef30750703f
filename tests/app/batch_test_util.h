// Shared by the batch tests: a synthetic face, its identity map and `lines` takes of rig motion,
// and a manifest over them.
#pragma once

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "retarget/retarget_test_util.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast::test {

// Markers made by the rig itself: smooth random weights over `frames` at 100 Hz.
inline MarkerTake sheet_motion(const CharacterMesh& mesh, const CorrespondenceMap& map, int frames,
                               uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 2 * M_PI);
  std::vector<std::string> names;
  for (const auto& c : map.markers) names.push_back(c.name);
  MarkerTake take = make_empty_take(names, frames);
  take.rate_hz = 100;
  auto q = surface_points(mesh, map);
  const Eigen::MatrixXd d = surface_deltas(mesh, map);
  double phase[4], speed[4];
  for (int k = 0; k < 4; ++k) phase[k] = u(rng), speed[k] = 0.02 + 0.01 * k;
  for (int t = 0; t < frames; ++t) {
    Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(q->data(), q->size());
    for (int k = 0; k < 4; ++k)
      x += d.col(k) * std::clamp(0.5 + 0.7 * std::sin(speed[k] * t + phase[k]), 0.0, 1.0);
    take.positions.col(t) = map.mesh_unit_mm * x;
  }
  update_validity(take);
  return take;
}

// In `dir`: face/ (OBJ folder), map.json, takes/line_NN.c3d; returns the take paths.
inline std::vector<std::string> write_batch_inputs(const std::string& dir, int lines, int frames) {
  namespace fs = std::filesystem;
  fs::create_directories(dir + "/face");
  fs::create_directories(dir + "/takes");
  write_sheet_face(dir + "/face");
  auto c = load_character(dir + "/face");
  std::vector<int> verts;
  for (int v = 0; v < 144; v += 7) verts.push_back(v);
  CorrespondenceMap map = identity_map(c->meshes[0].neutral, verts, 10.0);
  map.solver.set_number("smoothing", 0.1);
  (void)save_correspondence_map(map, dir + "/map.json");
  std::vector<std::string> takes;
  for (int i = 0; i < lines; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "takes/line_%02d.c3d", i);
    takes.push_back(dir + "/" + name);
    (void)write_take(sheet_motion(c->meshes[0], map, frames, 100 + i), takes.back());
  }
  return takes;
}

// A manifest over those inputs: `characters` copies of the face (named face_A, face_B, ...,
// with different smoothing so their outputs differ), every take a line.
inline nlohmann::json batch_manifest_json(int lines, int characters, const std::string& mode) {
  nlohmann::json j = {{"format", "rigcast-batch"}, {"version", 1}};
  for (int c = 0; c < characters; ++c)
    j["characters"].push_back({{"name", std::string("face_") + char('A' + c)},
                               {"file", "face"},
                               {"map", "map.json"},
                               {"solver", {{"smoothing", 0.05 * (c + 1)}}}});
  for (int i = 0; i < lines; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "takes/line_%02d.c3d", i);
    j["lines"].push_back({{"take", name}});
  }
  j["output"] = {{"mode", mode}, {"folder", "out"}};
  return j;
}

inline void write_json(const nlohmann::json& j, const std::string& path) {
  std::ofstream(path) << j.dump(2);
}

// Every regular file under `dir` but the run reports (they hold timings), relative path -> bytes.
inline std::map<std::string, std::string> tree_bytes(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string().rfind("report", 0) != 0)
      out[std::filesystem::relative(e.path(), dir).string()] = slurp(e.path().string());
  return out;
}

}  // namespace rigcast::test
