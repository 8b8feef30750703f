#include "rigcast/retarget/correspondence_map.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <string_view>

#include "rigcast/core/atomic_file.h"
#include "rigcast/core/byte_source.h"
#include "rigcast/core/closest_name.h"
#include "rigcast/retarget/rig_solver.h"
#include "rigcast/rig/arkit_names.h"

namespace rigcast {
namespace {

// A face in mm lies within a kilometre of its origin; past that, coordinates are a unit or
// export mistake, and their squares overflow the warp's arithmetic.
constexpr double kMaxPositionMm = 1e6;

class Reader {
 public:
  Reader(const std::string& file) : file_(file) {}
  Status error(const std::string& field, const std::string& expected, const nlohmann::json& v) {
    std::string found = v.dump();
    if (found.size() > 60) found = found.substr(0, 57) + "...";
    return InvalidInput(file_ + ": " + field + ": expected " + expected + ", found " + found);
  }
  Status number(const nlohmann::json& v, const std::string& field, double& out) {
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      return error(field, "a finite number", v);
    out = v.get<double>();
    return Status::Ok();
  }
  Status integer(const nlohmann::json& v, const std::string& field, int& out, int lo) {
    if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > (1ll << 31) - 1)
      return error(field, "an integer >= " + std::to_string(lo), v);
    out = static_cast<int>(v.get<int64_t>());
    return Status::Ok();
  }
  Status string(const nlohmann::json& v, const std::string& field, std::string& out) {
    if (!v.is_string() || v.get<std::string>().empty())
      return error(field, "a non-empty string", v);
    out = v.get<std::string>();
    return Status::Ok();
  }
  Status vec3(const nlohmann::json& v, const std::string& field, Eigen::Vector3d& out) {
    if (!v.is_array() || v.size() != 3) return error(field, "an array of 3 numbers", v);
    for (int i = 0; i < 3; ++i)
      RIGCAST_RETURN_IF_ERROR(number(v[i], field + "[" + std::to_string(i) + "]", out[i]));
    return Status::Ok();
  }

 private:
  std::string file_;
};

// "solver": the type (a registered one) and the settings the registered solvers declare; keys
// none declares are warned about (a typo, most likely) and ignored.
Status parse_solver(const nlohmann::json& s, Reader& r, const std::string& file,
                    const std::set<std::string>& marker_names, CorrespondenceMap& m) {
  if (!s.is_object()) return r.error("solver", "an object", s);
  if (s.contains("type")) {
    RIGCAST_RETURN_IF_ERROR(r.string(s["type"], "solver.type", m.solver_type));
    std::string types;
    bool known = false;
    for (const RigSolverEntry& e : rig_solver_registry()) {
      known = known || e.type == m.solver_type;
      types += (types.empty() ? "" : ", ") + e.type;
    }
    if (!known) return r.error("solver.type", "one of " + types, s["type"]);
  }
  // A key no solver declares is ignored, and most likely a typo: say so.
  std::vector<std::string> declared = {"type"};
  for (const SettingSpec& spec : all_solver_settings()) declared.push_back(spec.name);
  for (auto it = s.begin(); it != s.end(); ++it)
    if (std::find(declared.begin(), declared.end(), it.key()) == declared.end()) {
      const std::string near = closest_name(it.key(), declared);
      m.warnings.push_back(file + ": solver." + it.key() + ": not a setting of any solver" +
                           (near.empty() ? "" : " (did you mean '" + near + "'?)") +
                           "; ignored (`rigcast map schema` lists them)");
    }
  for (const SettingSpec& spec : all_solver_settings())
    if (s.contains(spec.name))
      RIGCAST_RETURN_IF_ERROR(
          parse_setting(spec, s[spec.name], file, "solver." + spec.name, &marker_names, m.solver));
  return Status::Ok();
}

// "reference": the semantic-transfer source (see correspondence_map.h).
Status parse_reference(const nlohmann::json& ref, Reader& r, ReferenceRig& out) {
  if (!ref.is_object()) return r.error("reference", "an object", ref);
  for (auto it = ref.begin(); it != ref.end(); ++it)
    if (it.key() != "character" && it.key() != "map" && it.key() != "multipliers" &&
        it.key() != "offsets")
      return r.error("reference." + it.key(),
                     "one of the fields character, map, multipliers, offsets", it.value());
  RIGCAST_RETURN_IF_ERROR(
      r.string(ref.value("character", nlohmann::json()), "reference.character", out.character));
  RIGCAST_RETURN_IF_ERROR(r.string(ref.value("map", nlohmann::json()), "reference.map", out.map));
  for (const char* field : {"multipliers", "offsets"}) {
    if (!ref.contains(field)) continue;
    const std::string f = std::string("reference.") + field;
    if (!ref[field].is_object())
      return r.error(f, "an object of numbers by ARKit name", ref[field]);
    auto& values = std::string(field) == "multipliers" ? out.multipliers : out.offsets;
    for (auto it = ref[field].begin(); it != ref[field].end(); ++it) {
      if (arkit_match(it.key()).index < 0)
        return r.error(f + "." + it.key(), "an ARKit shape name (jawOpen, mouthSmileLeft, ...)",
                       nlohmann::json(it.key()));
      double v = 0;
      RIGCAST_RETURN_IF_ERROR(r.number(it.value(), f + "." + it.key(), v));
      values[it.key()] = v;
    }
  }
  return Status::Ok();
}

// "made_for": what the map was made for (see correspondence_map.h).
Status parse_made_for(const nlohmann::json& o, Reader& r, MapOrigin& out) {
  if (!o.is_object()) return r.error("made_for", "an object", o);
  for (auto it = o.begin(); it != o.end(); ++it)
    if (it.key() != "character" && it.key() != "mesh_vertices" && it.key() != "vertices")
      return r.error("made_for." + it.key(), "one of the fields character, mesh_vertices, vertices",
                     it.value());
  if (o.contains("character"))
    RIGCAST_RETURN_IF_ERROR(r.string(o["character"], "made_for.character", out.character));
  RIGCAST_RETURN_IF_ERROR(r.integer(o.value("mesh_vertices", nlohmann::json()),
                                    "made_for.mesh_vertices", out.mesh_vertices, 1));
  if (!o.contains("vertices")) return Status::Ok();
  if (!o["vertices"].is_object())
    return r.error("made_for.vertices", "an object of [x, y, z] by vertex index", o["vertices"]);
  for (auto it = o["vertices"].begin(); it != o["vertices"].end(); ++it) {
    const std::string f = "made_for.vertices." + it.key();
    int v = -1;
    const auto [end, ec] = std::from_chars(it.key().data(), it.key().data() + it.key().size(), v);
    if (ec != std::errc() || end != it.key().data() + it.key().size() || v < 0 ||
        v >= out.mesh_vertices)
      return r.error(f, "a vertex index below mesh_vertices", nlohmann::json(it.key()));
    RIGCAST_RETURN_IF_ERROR(r.vec3(it.value(), f, out.vertices[v]));
  }
  return Status::Ok();
}

}  // namespace

MapOrigin map_origin(const std::string& character, const Eigen::Matrix3Xd& mesh) {
  MapOrigin o;
  o.character = std::filesystem::path(character).filename().string();
  o.mesh_vertices = static_cast<int>(mesh.cols());
  const int picks = std::min<int>(16, o.mesh_vertices);
  for (int i = 0; i < picks; ++i) {
    const int v = static_cast<int>((static_cast<int64_t>(i) * o.mesh_vertices) / picks);
    o.vertices[v] = mesh.col(v);
  }
  return o;
}

Status check_map_origin(const MapOrigin& origin, const Eigen::Matrix3Xd& mesh, double mesh_unit_mm,
                        const std::string& map_file, const std::string& character,
                        const std::string& mesh_name) {
  if (origin.empty()) return Status::Ok();
  const std::string made = origin.character.empty() ? "another character" : origin.character;
  const std::string fix =
      "; make a map for it (rigcast map init), or give option 'any_character' to use this one "
      "anyway";
  if (mesh.cols() != origin.mesh_vertices)
    return InvalidInput(map_file + ": made_for: made for " + made + " (mesh of " +
                        std::to_string(origin.mesh_vertices) + " vertices), not for " + character +
                        " (mesh '" + mesh_name + "' of " + std::to_string(mesh.cols()) +
                        " vertices)" + fix);
  double worst = 0;
  for (const auto& [v, p] : origin.vertices) worst = std::max(worst, (mesh.col(v) - p).norm());
  worst *= mesh_unit_mm;
  if (worst > 5.0 || !std::isfinite(worst)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.1f", worst);
    return InvalidInput(map_file + ": made_for: made for " + made + ", not for " + character +
                        ": mesh '" + mesh_name + "' has as many vertices, but they sit up to " +
                        buf + " mm from where they were" + fix);
  }
  return Status::Ok();
}

std::string CorrespondenceMap::mesh_target(const std::string& name) const {
  auto it = target_names.find(name);
  return it == target_names.end() ? name : it->second;
}

std::string CorrespondenceMap::neutral_take_path() const {
  if (neutral_take.empty()) return {};
  const std::filesystem::path p(neutral_take);
  if (p.is_absolute() || file.empty()) return neutral_take;
  return (std::filesystem::path(file).parent_path() / p).lexically_normal().string();
}

std::string CorrespondenceMap::resolve(const std::string& path) const {
  if (path.empty()) return {};
  const std::filesystem::path p(path);
  if (p.is_absolute() || file.empty()) return path;
  return (std::filesystem::path(file).parent_path() / p).lexically_normal().string();
}

Expected<CorrespondenceMap> parse_correspondence_map(const std::string& text,
                                                     const std::string& file) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) {
    // What it is instead, when it is something a hurried user gives in the map's place.
    const std::string_view h(text.data(), std::min<size_t>(text.size(), 64));
    const std::string what =
        h.substr(0, 4) == "glTF" ? ", found a binary glTF (the character?)"
        : h.size() > 2 && h[1] == 'P' && h[0] >= 2 && h[0] < 32 ? ", found a C3D file (a take?)"
        : h.find("PathFileType") != std::string_view::npos      ? ", found a TRC file (a take?)"
                                                                : "";
    return InvalidInput(file + ": expected a JSON document (rigcast-map)" + what);
  }
  if (!j.is_object()) return InvalidInput(file + ": expected a JSON object (rigcast-map)");
  Reader r(file);
  CorrespondenceMap m;
  m.file = file;
  // value() with a typed default throws on a wrong type; check the type first.
  if (!j.contains("format") || !j["format"].is_string() || j["format"] != "rigcast-map")
    return r.error("format", "\"rigcast-map\"", j.value("format", nlohmann::json()));
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"].get<int>() != 1)
    return r.error("version", "1", j.value("version", nlohmann::json()));
  if (j.contains("mesh")) {
    if (j["mesh"].is_number_integer()) {
      int idx = 0;
      RIGCAST_RETURN_IF_ERROR(r.integer(j["mesh"], "mesh", idx, 0));
      m.mesh = std::to_string(idx);
    } else {
      RIGCAST_RETURN_IF_ERROR(r.string(j["mesh"], "mesh", m.mesh));
    }
  }
  if (j.contains("mesh_unit_mm")) {
    RIGCAST_RETURN_IF_ERROR(r.number(j["mesh_unit_mm"], "mesh_unit_mm", m.mesh_unit_mm));
    if (!(m.mesh_unit_mm > 0)) return r.error("mesh_unit_mm", "a number > 0", j["mesh_unit_mm"]);
  }
  if (!j.contains("markers") || !j["markers"].is_array() || j["markers"].empty())
    return r.error("markers", "a non-empty array", j.value("markers", nlohmann::json()));
  std::map<std::string, int> seen;
  for (size_t i = 0; i < j["markers"].size(); ++i) {
    const auto& e = j["markers"][i];
    const std::string f = "markers[" + std::to_string(i) + "]";
    if (!e.is_object()) return r.error(f, "an object", e);
    MarkerCorrespondence c;
    RIGCAST_RETURN_IF_ERROR(r.string(e.value("name", nlohmann::json()), f + ".name", c.name));
    if (!seen.emplace(c.name, static_cast<int>(i)).second)
      return r.error(f + ".name", "a name not used before", e["name"]);
    if (e.contains("vertex")) {
      RIGCAST_RETURN_IF_ERROR(r.integer(e["vertex"], f + ".vertex", c.vertex, 0));
    } else if (e.contains("triangle")) {
      RIGCAST_RETURN_IF_ERROR(r.integer(e["triangle"], f + ".triangle", c.triangle, 0));
      RIGCAST_RETURN_IF_ERROR(
          r.vec3(e.value("barycentric", nlohmann::json()), f + ".barycentric", c.barycentric));
      if (std::abs(c.barycentric.sum() - 1) > 1e-6 || c.barycentric.minCoeff() < -1e-9)
        return r.error(f + ".barycentric", "3 weights >= 0 that sum to 1", e["barycentric"]);
    } else {
      return r.error(f, "a \"vertex\" or a \"triangle\" with \"barycentric\"", e);
    }
    m.markers.push_back(c);
  }
  if (!j.contains("neutral") || !j["neutral"].is_object())
    return r.error("neutral", "an object with \"take\" or \"positions\"",
                   j.value("neutral", nlohmann::json()));
  const auto& n = j["neutral"];
  if (n.contains("take")) {
    RIGCAST_RETURN_IF_ERROR(r.string(n["take"], "neutral.take", m.neutral_take));
    if (n.contains("frame"))
      RIGCAST_RETURN_IF_ERROR(r.integer(n["frame"], "neutral.frame", m.neutral_frame, 0));
  } else if (n.contains("positions") && n["positions"].is_object()) {
    for (auto it = n["positions"].begin(); it != n["positions"].end(); ++it) {
      Eigen::Vector3d p;
      RIGCAST_RETURN_IF_ERROR(r.vec3(it.value(), "neutral.positions." + it.key(), p));
      if (p.cwiseAbs().maxCoeff() > kMaxPositionMm)
        return r.error("neutral.positions." + it.key(),
                       "coordinates within 1e6 mm of the origin (a face, in mm)", it.value());
      m.neutral_positions[it.key()] = p;
    }
    for (const auto& c : m.markers)
      if (!m.neutral_positions.count(c.name))
        return r.error("neutral.positions." + c.name, "a position for every marker",
                       nlohmann::json());
  } else {
    return r.error("neutral", "an object with \"take\" or \"positions\"", n);
  }
  if (j.contains("stabilize")) {
    if (!j["stabilize"].is_array())
      return r.error("stabilize", "an array of marker names", j["stabilize"]);
    for (size_t i = 0; i < j["stabilize"].size(); ++i) {
      std::string s;
      RIGCAST_RETURN_IF_ERROR(
          r.string(j["stabilize"][i], "stabilize[" + std::to_string(i) + "]", s));
      m.stabilize.push_back(s);
    }
    if (!m.stabilize.empty() && m.stabilize.size() < 3)
      return r.error("stabilize", "at least 3 marker names", j["stabilize"]);
  }
  if (j.contains("rbf")) {
    const auto& b = j["rbf"];
    if (!b.is_object()) return r.error("rbf", "an object", b);
    if (b.contains("kernel")) {
      RIGCAST_RETURN_IF_ERROR(r.string(b["kernel"], "rbf.kernel", m.rbf_kernel));
      if (m.rbf_kernel != "linear" && m.rbf_kernel != "thin-plate" && m.rbf_kernel != "cubic" &&
          m.rbf_kernel != "gaussian" && m.rbf_kernel != "multiquadric")
        return r.error("rbf.kernel", "linear (thin-plate), cubic, gaussian or multiquadric",
                       b["kernel"]);
    }
    if (b.contains("shape"))
      RIGCAST_RETURN_IF_ERROR(r.number(b["shape"], "rbf.shape", m.rbf_shape));
    if (b.contains("lambda"))
      RIGCAST_RETURN_IF_ERROR(r.number(b["lambda"], "rbf.lambda", m.rbf_lambda));
  }
  if (j.contains("solver")) {
    std::set<std::string> marker_names;
    for (const auto& [name, index] : seen) marker_names.insert(name);
    RIGCAST_RETURN_IF_ERROR(parse_solver(j["solver"], r, file, marker_names, m));
  }
  if (j.contains("target_names")) {
    if (!j["target_names"].is_object())
      return r.error("target_names", "an object", j["target_names"]);
    for (auto it = j["target_names"].begin(); it != j["target_names"].end(); ++it) {
      std::string v;
      RIGCAST_RETURN_IF_ERROR(r.string(it.value(), "target_names." + it.key(), v));
      m.target_names[it.key()] = v;
    }
  }
  if (j.contains("reference"))
    RIGCAST_RETURN_IF_ERROR(parse_reference(j["reference"], r, m.reference));
  if (j.contains("made_for")) RIGCAST_RETURN_IF_ERROR(parse_made_for(j["made_for"], r, m.made_for));
  if (j.contains("head_joint"))
    RIGCAST_RETURN_IF_ERROR(r.string(j["head_joint"], "head_joint", m.head_joint));
  // A top-level key one or two letters from a known one is a typo; other keys ("comment",
  // a pipeline's own) are kept quietly.
  const std::vector<std::string> top = {
      "format", "version", "mesh",         "mesh_unit_mm", "markers",  "neutral",   "stabilize",
      "rbf",    "solver",  "target_names", "reference",    "made_for", "head_joint"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(top.begin(), top.end(), it.key()) == top.end()) {
      const std::string near = closest_name(it.key(), top);
      if (!near.empty())
        m.warnings.push_back(file + ": " + it.key() + ": not a field of a map (did you mean '" +
                             near + "'?); ignored");
    }
  m.document = std::move(j);
  return m;
}

Expected<CorrespondenceMap> load_correspondence_map(const std::string& path) {
  auto src = open_file_source(path);
  if (!src.ok()) return src.status();
  if ((*src)->size() > (64u << 20))
    return InvalidInput(path + ": a map larger than 64 MB is not a map");
  auto text = read_all(**src);
  if (!text.ok()) return text.status();
  return parse_correspondence_map(*text, path);
}

nlohmann::json correspondence_map_json(const CorrespondenceMap& m) {
  nlohmann::json j = m.document.is_object() ? m.document : nlohmann::json::object();
  j["format"] = "rigcast-map";
  j["version"] = 1;
  if (!m.mesh.empty()) j["mesh"] = m.mesh;
  j["mesh_unit_mm"] = m.mesh_unit_mm;
  // Per-marker objects keep their unknown fields when the marker keeps its name.
  std::map<std::string, nlohmann::json> old;
  if (j.contains("markers") && j["markers"].is_array())
    for (const auto& e : j["markers"])
      if (e.is_object() && e.contains("name") && e["name"].is_string()) old[e["name"]] = e;
  nlohmann::json markers = nlohmann::json::array();
  for (const auto& c : m.markers) {
    nlohmann::json e = old.count(c.name) ? old[c.name] : nlohmann::json::object();
    e["name"] = c.name;
    e.erase("vertex");
    e.erase("triangle");
    e.erase("barycentric");
    if (c.vertex >= 0) {
      e["vertex"] = c.vertex;
    } else {
      e["triangle"] = c.triangle;
      e["barycentric"] = {c.barycentric.x(), c.barycentric.y(), c.barycentric.z()};
    }
    markers.push_back(e);
  }
  j["markers"] = markers;
  nlohmann::json n =
      j.contains("neutral") && j["neutral"].is_object() ? j["neutral"] : nlohmann::json::object();
  n.erase("take"), n.erase("frame"), n.erase("positions");
  if (!m.neutral_take.empty()) {
    n["take"] = m.neutral_take;
    n["frame"] = m.neutral_frame;
  } else {
    nlohmann::json p = nlohmann::json::object();
    for (const auto& [name, v] : m.neutral_positions) p[name] = {v.x(), v.y(), v.z()};
    n["positions"] = p;
  }
  j["neutral"] = n;
  if (!m.stabilize.empty())
    j["stabilize"] = m.stabilize;
  else
    j.erase("stabilize");
  nlohmann::json rbf =
      j.contains("rbf") && j["rbf"].is_object() ? j["rbf"] : nlohmann::json::object();
  rbf["kernel"] = m.rbf_kernel;
  rbf["shape"] = m.rbf_shape;
  rbf["lambda"] = m.rbf_lambda;
  j["rbf"] = rbf;
  nlohmann::json s =
      j.contains("solver") && j["solver"].is_object() ? j["solver"] : nlohmann::json::object();
  s["type"] = m.solver_type;
  // A number is written when the map's solver type declares it, the file had it, or it is not
  // the default; the other settings when they hold something.
  std::set<std::string> declared;
  for (const RigSolverEntry& e : rig_solver_registry())
    if (e.type == m.solver_type)
      for (const SettingSpec& spec : e.settings) declared.insert(spec.name);
  for (const SettingSpec& spec : all_solver_settings()) {
    nlohmann::json v = setting_json(spec, m.solver, s.value(spec.name, nlohmann::json()));
    if (spec.type == SettingType::kNumber && !declared.count(spec.name) && !s.contains(spec.name) &&
        m.solver.number(spec.name) == spec.default_number)
      v = nullptr;
    if (v.is_null())
      s.erase(spec.name);
    else
      s[spec.name] = std::move(v);
  }
  j["solver"] = s;
  if (!m.target_names.empty())
    j["target_names"] = m.target_names;
  else
    j.erase("target_names");
  if (!m.reference.empty()) {
    nlohmann::json ref = {{"character", m.reference.character}, {"map", m.reference.map}};
    if (!m.reference.multipliers.empty()) ref["multipliers"] = m.reference.multipliers;
    if (!m.reference.offsets.empty()) ref["offsets"] = m.reference.offsets;
    j["reference"] = ref;
  } else {
    j.erase("reference");
  }
  if (!m.head_joint.empty())
    j["head_joint"] = m.head_joint;
  else
    j.erase("head_joint");
  if (!m.made_for.empty()) {
    nlohmann::json o = {{"mesh_vertices", m.made_for.mesh_vertices}};
    if (!m.made_for.character.empty()) o["character"] = m.made_for.character;
    nlohmann::json v = nlohmann::json::object();
    for (const auto& [i, p] : m.made_for.vertices) v[std::to_string(i)] = {p.x(), p.y(), p.z()};
    o["vertices"] = v;
    j["made_for"] = o;
  } else {
    j.erase("made_for");
  }
  return j;
}

Status save_correspondence_map(const CorrespondenceMap& m, const std::string& path) {
  const std::string text = correspondence_map_json(m).dump(2) + "\n";
  return write_file_atomic(path, [&](std::FILE* f) -> Status {
    return std::fwrite(text.data(), 1, text.size(), f) == text.size()
               ? Status::Ok()
               : IoError(path + ": write failed");
  });
}

}  // namespace rigcast
