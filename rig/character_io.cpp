#include "rigcast/rig/character_io.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "rigcast/rig/character_assimp.h"
#include "rigcast/rig/character_gltf.h"
#include "rigcast/rig/character_obj_folder.h"

namespace rigcast {

namespace {

bool starts_with_glb_magic(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  char magic[4] = {};
  const bool ok = std::fread(magic, 1, 4, f) == 4;
  std::fclose(f);
  return ok && magic[0] == 'g' && magic[1] == 'l' && magic[2] == 'T' && magic[3] == 'F';
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext;
}

}  // namespace

bool is_character_path(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return true;
  const std::string ext = lower_extension(path);
  return ext == ".glb" || ext == ".gltf" || ext == ".fbx" || ext == ".dae" || ext == ".obj";
}

Expected<Character> load_character(const std::string& path, const std::string& neutral) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return load_obj_folder_character(path, neutral);
  if (!std::filesystem::exists(path, ec)) return IoError(path + ": cannot open: no such file");
  const std::string ext = lower_extension(path);
  if (ext == ".gltf" || ext == ".glb" || starts_with_glb_magic(path))
    return load_gltf_character(path);
  // Files a hurried user gives in the character's place.
  if (ext == ".c3d" || ext == ".trc" || ext == ".csv")
    return InvalidInput(path +
                        ": a marker take; expected a character (.glb, .gltf, .fbx, .dae, "
                        ".obj or a folder of OBJ shapes): are the character and the takes "
                        "swapped?");
  if (ext == ".json")
    return InvalidInput(path +
                        ": a JSON file; expected a character (.glb, .gltf, .fbx, .dae, "
                        ".obj or a folder of OBJ shapes): is it the map?");
  return load_assimp_character(path);
}

nlohmann::json character_summary_json(const Character& c) {
  using nlohmann::json;
  json j;
  j["file"] = c.file;
  j["format"] = c.format;
  j["nodes"] = c.nodes.size();
  json meshes = json::array();
  for (const CharacterMesh& m : c.meshes) {
    json jm;
    jm["name"] = m.name;
    jm["vertices"] = m.neutral.cols();
    jm["triangles"] = m.triangles.cols();
    json prims = json::array();
    for (size_t p = 0; p < m.primitive_offsets.size(); ++p) {
      const int end = p + 1 < m.primitive_offsets.size() ? m.primitive_offsets[p + 1]
                                                         : static_cast<int>(m.neutral.cols());
      prims.push_back(
          {{"offset", m.primitive_offsets[p]}, {"vertices", end - m.primitive_offsets[p]}});
    }
    jm["primitives"] = std::move(prims);
    json targets = json::array();
    for (const MorphTarget& t : m.targets) targets.push_back(t.name);
    jm["morph_targets"] = std::move(targets);
    jm["skinned"] = m.joints.size() > 0;
    meshes.push_back(std::move(jm));
  }
  j["meshes"] = std::move(meshes);
  json skins = json::array();
  json joints = json::array();
  std::set<int> seen;
  for (const CharacterSkin& s : c.skins) {
    json names = json::array();
    for (int n : s.joints) {
      const std::string& name =
          n >= 0 && n < static_cast<int>(c.nodes.size()) ? c.nodes[n].name : "";
      names.push_back(name);
      if (seen.insert(n).second) joints.push_back(name);
    }
    skins.push_back({{"name", s.name}, {"joints", std::move(names)}});
  }
  j["skins"] = std::move(skins);
  j["joints"] = std::move(joints);
  j["animations"] = c.animations;
  return j;
}

}  // namespace rigcast
