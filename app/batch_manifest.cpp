#include "rigcast/app/batch_manifest.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "rigcast/retarget/rig_solver.h"

namespace rigcast {
namespace {

using nlohmann::json;

class Reader {
 public:
  Reader(const std::string& file, std::filesystem::path base) : file_(file), base_(base) {}
  Status error(const std::string& field, const std::string& expected, const json& v) const {
    std::string found = v.is_null() ? "nothing" : v.dump();
    if (found.size() > 60) found = found.substr(0, 57) + "...";
    return InvalidInput(file_ + ": " + field + ": expected " + expected + ", found " + found);
  }
  Status string(const json& v, const std::string& field, std::string& out) const {
    if (!v.is_string() || v.get<std::string>().empty())
      return error(field, "a non-empty string", v);
    out = v.get<std::string>();
    return Status::Ok();
  }
  Status number(const json& v, const std::string& field, double& out) const {
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      return error(field, "a finite number", v);
    out = v.get<double>();
    return Status::Ok();
  }
  Status name(const json& v, const std::string& field, std::string& out) const {
    RIGCAST_RETURN_IF_ERROR(string(v, field, out));
    for (char c : out)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
        return error(field, "a name of letters, digits, '_', '-', '.' (used in file names)", v);
    if (out == "." || out == "..") return error(field, "a name other than . and ..", v);
    return Status::Ok();
  }
  // A path: ${VAR} expanded from the environment, then resolved against the manifest's folder.
  Status path(const json& v, const std::string& field, std::string& out) const {
    std::string raw;
    RIGCAST_RETURN_IF_ERROR(string(v, field, raw));
    std::string s;
    for (size_t i = 0; i < raw.size(); ++i) {
      if (raw.compare(i, 2, "${") != 0) {
        s += raw[i];
        continue;
      }
      const size_t end = raw.find('}', i);
      if (end == std::string::npos) return error(field, "a closing } after ${", v);
      const std::string var = raw.substr(i + 2, end - i - 2);
      const char* val = std::getenv(var.c_str());
      if (!val) return error(field, "environment variable " + var + " to be set", v);
      s += val;
      i = end;
    }
    std::filesystem::path p(s);
    out = (p.is_absolute() ? p : base_ / p).lexically_normal().string();
    return Status::Ok();
  }
  Status known_keys(const json& obj, const std::string& field,
                    const std::set<std::string>& keys) const {
    for (auto it = obj.begin(); it != obj.end(); ++it)
      if (!keys.count(it.key())) {
        std::string list;
        for (const auto& k : keys) list += (list.empty() ? "" : ", ") + k;
        return InvalidInput(file_ + ": " + (field.empty() ? "" : field + ".") + it.key() +
                            ": expected one of the fields " + list + ", found an unknown field");
      }
    return Status::Ok();
  }

 private:
  std::string file_;
  std::filesystem::path base_;
};

Status parse_solver(const Reader& r, const json& s, const std::string& f, BatchCharacter& c,
                    const std::string& file) {
  if (!s.is_object()) return r.error(f, "an object", s);
  const std::vector<SettingSpec> specs = all_solver_settings();
  std::set<std::string> keys = {"type"};
  for (const SettingSpec& spec : specs) keys.insert(spec.name);
  RIGCAST_RETURN_IF_ERROR(r.known_keys(s, f, keys));
  if (s.contains("type")) RIGCAST_RETURN_IF_ERROR(r.string(s["type"], f + ".type", c.solver_type));
  for (const SettingSpec& spec : specs) {
    if (!s.contains(spec.name)) continue;
    RIGCAST_RETURN_IF_ERROR(
        parse_setting(spec, s[spec.name], file, f + "." + spec.name, nullptr, c.solver));
    c.solver_keys.insert(spec.name);
  }
  return Status::Ok();
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The manifest's "output" object into m (mode, folder, name pattern, max_error).
Status parse_output(const json& out, const std::filesystem::path& base, Reader& r,
                    BatchManifest& m) {
  if (!out.is_object()) return r.error("output", "an object", out);
  RIGCAST_RETURN_IF_ERROR(r.known_keys(out, "output", {"mode", "folder", "name", "max_error"}));
  if (out.contains("max_error")) {
    const json& e = out["max_error"];
    if (!e.is_number() || !(e.get<double>() >= 0) || !std::isfinite(e.get<double>()))
      return r.error("output.max_error", "a number >= 0", e);
    m.max_error = e.get<double>();
  }
  const std::string mode = out.value("mode", json("per_character")).is_string()
                               ? out.value("mode", std::string("per_character"))
                               : std::string();
  if (mode == "per_character") {
    m.mode = BatchOutputMode::kPerCharacter;
  } else if (mode == "per_line") {
    m.mode = BatchOutputMode::kPerLine;
  } else {
    return r.error("output.mode", "\"per_character\" or \"per_line\"", out["mode"]);
  }
  m.folder = base.empty() ? "." : base.lexically_normal().string();
  if (out.contains("folder"))
    RIGCAST_RETURN_IF_ERROR(r.path(out["folder"], "output.folder", m.folder));
  m.name_pattern =
      m.mode == BatchOutputMode::kPerCharacter ? "{character}.glb" : "{character}/{line}.glb";
  if (out.contains("name"))
    RIGCAST_RETURN_IF_ERROR(r.string(out["name"], "output.name", m.name_pattern));
  const bool has_c = m.name_pattern.find("{character}") != std::string::npos;
  const bool has_l = m.name_pattern.find("{line}") != std::string::npos;
  if (!has_c || (m.mode == BatchOutputMode::kPerLine) != has_l)
    return r.error("output.name",
                   m.mode == BatchOutputMode::kPerLine
                       ? "a pattern with {character} and {line} (one file per pair)"
                       : "a pattern with {character} and no {line} (one file per character)",
                   out.value("name", json()));
  if (!ends_with(m.name_pattern, ".glb") && !ends_with(m.name_pattern, ".gltf"))
    return r.error("output.name", "a name ending in .glb or .gltf", out.value("name", json()));
  if (std::filesystem::path(m.name_pattern).is_absolute() ||
      m.name_pattern.find("..") != std::string::npos)
    return r.error("output.name", "a relative name inside the output folder",
                   out.value("name", json()));
  return Status::Ok();
}

}  // namespace

Expected<BatchManifest> parse_batch_manifest(const std::string& text, const std::string& file) {
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return InvalidInput(file + ": expected a JSON document (rigcast-batch)");
  if (!j.is_object()) return InvalidInput(file + ": expected a JSON object (rigcast-batch)");
  const std::filesystem::path base = std::filesystem::path(file).parent_path();
  Reader r(file, base);
  RIGCAST_RETURN_IF_ERROR(r.known_keys(
      j, "",
      {"format", "version", "characters", "basis", "speaker", "lines", "output", "comment"}));
  if (j.contains("format") && j["format"] != "rigcast-batch")
    return r.error("format", "\"rigcast-batch\"", j["format"]);
  if (j.contains("version") && j["version"] != 1) return r.error("version", "1", j["version"]);
  BatchManifest m;
  m.file = file;

  const json chars = j.value("characters", json());
  if (!chars.is_array() || chars.empty())
    return r.error("characters", "a non-empty array of characters", chars);
  std::set<std::string> char_names;
  for (size_t i = 0; i < chars.size(); ++i) {
    const json& e = chars[i];
    const std::string f = "characters[" + std::to_string(i) + "]";
    if (!e.is_object()) return r.error(f, "an object", e);
    RIGCAST_RETURN_IF_ERROR(
        r.known_keys(e, f, {"name", "file", "neutral", "map", "solver", "any_character"}));
    BatchCharacter c;
    RIGCAST_RETURN_IF_ERROR(r.name(e.value("name", json()), f + ".name", c.name));
    if (!char_names.insert(c.name).second)
      return r.error(f + ".name", "a name not used before", e["name"]);
    RIGCAST_RETURN_IF_ERROR(r.path(e.value("file", json()), f + ".file", c.file));
    if (e.contains("neutral"))
      RIGCAST_RETURN_IF_ERROR(r.string(e["neutral"], f + ".neutral", c.neutral));
    RIGCAST_RETURN_IF_ERROR(r.path(e.value("map", json()), f + ".map", c.map));
    if (e.contains("solver"))
      RIGCAST_RETURN_IF_ERROR(parse_solver(r, e["solver"], f + ".solver", c, file));
    if (e.contains("any_character")) {
      if (!e["any_character"].is_boolean())
        return r.error(f + ".any_character", "true or false", e["any_character"]);
      c.any_character = e["any_character"].get<bool>();
    }
    m.characters.push_back(std::move(c));
  }

  std::string default_basis, default_speaker;
  if (j.contains("basis")) RIGCAST_RETURN_IF_ERROR(r.path(j["basis"], "basis", default_basis));
  if (j.contains("speaker"))
    RIGCAST_RETURN_IF_ERROR(r.string(j["speaker"], "speaker", default_speaker));

  const json lines = j.value("lines", json());
  if (!lines.is_array() || lines.empty())
    return r.error("lines", "a non-empty array of lines", lines);
  std::set<std::string> line_names;
  for (size_t i = 0; i < lines.size(); ++i) {
    const json& e = lines[i];
    const std::string f = "lines[" + std::to_string(i) + "]";
    if (!e.is_object()) return r.error(f, "an object", e);
    RIGCAST_RETURN_IF_ERROR(r.known_keys(
        e, f,
        {"name", "take", "params", "basis", "speaker", "static_only", "rate_hz", "characters"}));
    BatchLine l;
    if (e.contains("take") == e.contains("params"))
      return r.error(f, "one of \"take\" or \"params\"", e);
    if (e.contains("take")) {
      RIGCAST_RETURN_IF_ERROR(r.path(e["take"], f + ".take", l.take));
      for (const char* k : {"basis", "speaker", "static_only"})
        if (e.contains(k)) return r.error(f + "." + k, "no such field with \"take\"", e[k]);
    } else {
      RIGCAST_RETURN_IF_ERROR(r.path(e["params"], f + ".params", l.params));
      l.basis = default_basis;
      l.speaker = default_speaker;
      if (e.contains("basis")) RIGCAST_RETURN_IF_ERROR(r.path(e["basis"], f + ".basis", l.basis));
      if (e.contains("speaker"))
        RIGCAST_RETURN_IF_ERROR(r.string(e["speaker"], f + ".speaker", l.speaker));
      if (l.basis.empty()) return r.error(f + ".basis", "a basis (here or top-level)", json());
      if (l.speaker.empty())
        return r.error(f + ".speaker", "a basis speaker (here or top-level)", json());
      if (e.contains("static_only")) {
        if (!e["static_only"].is_boolean())
          return r.error(f + ".static_only", "true or false", e["static_only"]);
        l.static_only = e["static_only"].get<bool>();
      }
    }
    if (e.contains("name")) {
      RIGCAST_RETURN_IF_ERROR(r.name(e["name"], f + ".name", l.name));
    } else {
      l.name = std::filesystem::path(l.take.empty() ? l.params : l.take).stem().string();
      json stem = l.name;
      RIGCAST_RETURN_IF_ERROR(r.name(stem, f + ".name (from the file name)", l.name));
    }
    if (!line_names.insert(l.name).second)
      return r.error(f + ".name", "a line name not used before", json(l.name));
    if (e.contains("rate_hz")) {
      RIGCAST_RETURN_IF_ERROR(r.number(e["rate_hz"], f + ".rate_hz", l.rate_hz));
      if (!(l.rate_hz > 0)) return r.error(f + ".rate_hz", "a number > 0", e["rate_hz"]);
    }
    if (e.contains("characters")) {
      const json& cs = e["characters"];
      if (!cs.is_array() || cs.empty())
        return r.error(f + ".characters", "a non-empty array of character names", cs);
      for (size_t k = 0; k < cs.size(); ++k) {
        const std::string g = f + ".characters[" + std::to_string(k) + "]";
        std::string name;
        RIGCAST_RETURN_IF_ERROR(r.string(cs[k], g, name));
        if (!char_names.count(name)) return r.error(g, "a name from \"characters\"", cs[k]);
        if (std::find(l.characters.begin(), l.characters.end(), name) != l.characters.end())
          return r.error(g, "a character not listed before", cs[k]);
        l.characters.push_back(name);
      }
    }
    m.lines.push_back(std::move(l));
  }

  RIGCAST_RETURN_IF_ERROR(parse_output(j.value("output", json::object()), base, r, m));
  return m;
}

Expected<BatchManifest> load_batch_manifest(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return IoError(path + ": cannot open the manifest");
  std::stringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return IoError(path + ": cannot read the manifest");
  return parse_batch_manifest(ss.str(), path);
}

std::string batch_output_path(const BatchManifest& m, const std::string& line,
                              const std::string& character) {
  std::string name = m.name_pattern;
  auto replace = [&](const std::string& key, const std::string& value) {
    for (size_t p; (p = name.find(key)) != std::string::npos;) name.replace(p, key.size(), value);
  };
  replace("{character}", character);
  replace("{line}", line);
  return (std::filesystem::path(m.folder) / name).lexically_normal().string();
}

}  // namespace rigcast
