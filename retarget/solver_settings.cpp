#include "rigcast/retarget/solver_settings.h"

#include <cmath>
#include <cstdio>

namespace rigcast {
namespace {

using nlohmann::json;

Status error(const std::string& file, const std::string& field, const std::string& expected,
             const json& v) {
  std::string found = v.dump();
  if (found.size() > 60) found = found.substr(0, 57) + "...";
  return InvalidInput(file + ": " + field + ": expected " + expected + ", found " + found);
}

Status number(const std::string& file, const json& v, const std::string& field, double& out) {
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    return error(file, field, "a finite number", v);
  out = v.get<double>();
  return Status::Ok();
}

Status string(const std::string& file, const json& v, const std::string& field, std::string& out) {
  if (!v.is_string() || v.get<std::string>().empty())
    return error(file, field, "a non-empty string", v);
  out = v.get<std::string>();
  return Status::Ok();
}

std::string g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

Status parse_joints(const json& js, const std::string& file, const std::string& field,
                    const std::set<std::string>* markers, std::vector<JointCorrespondence>& out) {
  if (!js.is_array()) return error(file, field, "an array of joint objects", js);
  for (size_t i = 0; i < js.size(); ++i) {
    const std::string f = field + "[" + std::to_string(i) + "]";
    const auto& e = js[i];
    if (!e.is_object()) return error(file, f, "an object with \"name\"", e);
    JointCorrespondence jc;
    RIGCAST_RETURN_IF_ERROR(string(file, e.value("name", json()), f + ".name", jc.name));
    for (const auto& other : out)
      if (other.name == jc.name)
        return error(file, f + ".name", "a joint not named before", e["name"]);
    if (e.contains("hinge")) {
      const auto& h = e["hinge"];
      if (!h.is_object()) return error(file, f + ".hinge", "an object with \"axis\"", h);
      jc.hinge = true;
      const json axis = h.value("axis", json());
      if (!axis.is_array() || axis.size() != 3)
        return error(file, f + ".hinge.axis", "an array of 3 numbers", axis);
      for (int k = 0; k < 3; ++k)
        RIGCAST_RETURN_IF_ERROR(
            number(file, axis[k], f + ".hinge.axis[" + std::to_string(k) + "]", jc.axis[k]));
      if (!(jc.axis.norm() > 1e-12))
        return error(file, f + ".hinge.axis", "a non-zero vector", h["axis"]);
      jc.axis.normalize();
      if (h.contains("min"))
        RIGCAST_RETURN_IF_ERROR(number(file, h["min"], f + ".hinge.min", jc.min_deg));
      if (h.contains("max"))
        RIGCAST_RETURN_IF_ERROR(number(file, h["max"], f + ".hinge.max", jc.max_deg));
      if (jc.min_deg > jc.max_deg || jc.min_deg < -180 || jc.max_deg > 180)
        return error(file, f + ".hinge", "-180 <= min <= max <= 180 (degrees)", h);
    }
    if (e.contains("translate")) {
      if (!e["translate"].is_boolean())
        return error(file, f + ".translate", "true or false", e["translate"]);
      jc.translate = e["translate"].get<bool>();
    }
    if (e.contains("markers")) {
      if (!e["markers"].is_array())
        return error(file, f + ".markers", "an array of marker names", e["markers"]);
      for (size_t k = 0; k < e["markers"].size(); ++k) {
        std::string name;
        const std::string fk = f + ".markers[" + std::to_string(k) + "]";
        RIGCAST_RETURN_IF_ERROR(string(file, e["markers"][k], fk, name));
        if (markers && !markers->count(name))
          return error(file, fk, "a marker of \"markers\"", e["markers"][k]);
        jc.markers.push_back(name);
      }
    }
    out.push_back(std::move(jc));
  }
  return Status::Ok();
}

json joints_json(const std::vector<JointCorrespondence>& joints, const json& old) {
  json js = json::array();
  const json prev = old.is_array() ? old : json::array();
  for (const JointCorrespondence& jc : joints) {
    json e = json::object();
    for (const auto& o : prev)  // keep fields rigcast does not know
      if (o.is_object() && o.contains("name") && o["name"].is_string() && o["name"] == jc.name)
        e = o;
    e["name"] = jc.name;
    if (jc.hinge)
      e["hinge"] = {{"axis", {jc.axis.x(), jc.axis.y(), jc.axis.z()}},
                    {"min", jc.min_deg},
                    {"max", jc.max_deg}};
    else
      e.erase("hinge");
    e["translate"] = jc.translate;
    if (!jc.markers.empty())
      e["markers"] = jc.markers;
    else
      e.erase("markers");
    js.push_back(e);
  }
  return js;
}

template <class M>
const typename M::mapped_type& held(const M& m, const std::string& name) {
  static const typename M::mapped_type kEmpty{};
  const auto it = m.find(name);
  return it == m.end() ? kEmpty : it->second;
}

}  // namespace

const char* setting_type_name(SettingType type) {
  switch (type) {
    case SettingType::kNumber:
      return "number";
    case SettingType::kNames:
      return "names";
    case SettingType::kRanges:
      return "ranges";
    case SettingType::kValues:
      return "values";
    case SettingType::kJoints:
      return "joints";
  }
  return "unknown";
}

double SolverSettings::number(const std::string& name) const {
  const auto it = numbers_.find(name);
  return it == numbers_.end() ? 0.0 : it->second;
}
const std::vector<std::string>& SolverSettings::names(const std::string& name) const {
  return held(names_, name);
}
const std::map<std::string, std::pair<double, double>>& SolverSettings::ranges(
    const std::string& name) const {
  return held(ranges_, name);
}
const std::map<std::string, double>& SolverSettings::values(const std::string& name) const {
  return held(values_, name);
}
const std::vector<JointCorrespondence>& SolverSettings::joints(const std::string& name) const {
  return held(joints_, name);
}
void SolverSettings::set_names(const std::string& name, std::vector<std::string> v) {
  names_[name] = std::move(v);
}
void SolverSettings::set_ranges(const std::string& name,
                                std::map<std::string, std::pair<double, double>> v) {
  ranges_[name] = std::move(v);
}
void SolverSettings::set_values(const std::string& name, std::map<std::string, double> v) {
  values_[name] = std::move(v);
}
void SolverSettings::set_joints(const std::string& name, std::vector<JointCorrespondence> v) {
  joints_[name] = std::move(v);
}

void SolverSettings::set_default(const SettingSpec& spec) {
  switch (spec.type) {
    case SettingType::kNumber:
      numbers_[spec.name] = spec.default_number;
      break;
    case SettingType::kNames:
      names_[spec.name].clear();
      break;
    case SettingType::kRanges:
      ranges_[spec.name].clear();
      break;
    case SettingType::kValues:
      values_[spec.name].clear();
      break;
    case SettingType::kJoints:
      joints_[spec.name].clear();
      break;
  }
}

void SolverSettings::assign(const SettingSpec& spec, const SolverSettings& from) {
  switch (spec.type) {
    case SettingType::kNumber:
      numbers_[spec.name] = from.number(spec.name);
      break;
    case SettingType::kNames:
      names_[spec.name] = from.names(spec.name);
      break;
    case SettingType::kRanges:
      ranges_[spec.name] = from.ranges(spec.name);
      break;
    case SettingType::kValues:
      values_[spec.name] = from.values(spec.name);
      break;
    case SettingType::kJoints:
      joints_[spec.name] = from.joints(spec.name);
      break;
  }
}

Status parse_setting(const SettingSpec& spec, const json& v, const std::string& file,
                     const std::string& field, const std::set<std::string>* markers,
                     SolverSettings& out) {
  switch (spec.type) {
    case SettingType::kNumber: {
      double x = 0;
      RIGCAST_RETURN_IF_ERROR(number(file, v, field, x));
      if (x < spec.min || x > spec.max) {
        const bool lo = std::isfinite(spec.min), hi = std::isfinite(spec.max);
        return error(file, field,
                     lo && hi ? "a number in [" + g(spec.min) + ", " + g(spec.max) + "]"
                     : lo     ? "a number >= " + g(spec.min)
                              : "a number <= " + g(spec.max),
                     v);
      }
      out.set_number(spec.name, x);
      return Status::Ok();
    }
    case SettingType::kNames: {
      if (!v.is_array()) return error(file, field, "an array of target names", v);
      std::vector<std::string> names;
      for (size_t i = 0; i < v.size(); ++i) {
        std::string t;
        RIGCAST_RETURN_IF_ERROR(string(file, v[i], field + "[" + std::to_string(i) + "]", t));
        names.push_back(t);
      }
      out.set_names(spec.name, std::move(names));
      return Status::Ok();
    }
    case SettingType::kRanges: {
      if (!v.is_object()) return error(file, field, "an object", v);
      std::map<std::string, std::pair<double, double>> ranges;
      for (auto it = v.begin(); it != v.end(); ++it) {
        const std::string f = field + "." + it.key();
        if (!it.value().is_array() || it.value().size() != 2)
          return error(file, f, "[lower, upper]", it.value());
        double lo, hi;
        RIGCAST_RETURN_IF_ERROR(number(file, it.value()[0], f + "[0]", lo));
        RIGCAST_RETURN_IF_ERROR(number(file, it.value()[1], f + "[1]", hi));
        if (lo > hi) return error(file, f, "lower <= upper", it.value());
        ranges[it.key()] = {lo, hi};
      }
      out.set_ranges(spec.name, std::move(ranges));
      return Status::Ok();
    }
    case SettingType::kValues: {
      if (!v.is_object()) return error(file, field, "an object", v);
      std::map<std::string, double> values;
      for (auto it = v.begin(); it != v.end(); ++it) {
        double x;
        RIGCAST_RETURN_IF_ERROR(number(file, it.value(), field + "." + it.key(), x));
        values[it.key()] = x;
      }
      out.set_values(spec.name, std::move(values));
      return Status::Ok();
    }
    case SettingType::kJoints: {
      std::vector<JointCorrespondence> joints;
      RIGCAST_RETURN_IF_ERROR(parse_joints(v, file, field, markers, joints));
      out.set_joints(spec.name, std::move(joints));
      return Status::Ok();
    }
  }
  return Internal(field + ": unknown setting type");
}

json setting_json(const SettingSpec& spec, const SolverSettings& s, const json& old,
                  bool empty_is_null) {
  switch (spec.type) {
    case SettingType::kNumber:
      return s.number(spec.name);
    case SettingType::kNames: {
      const auto& v = s.names(spec.name);
      return v.empty() && empty_is_null ? json() : json(v);
    }
    case SettingType::kRanges: {
      const auto& v = s.ranges(spec.name);
      if (v.empty()) return empty_is_null ? json() : json::object();
      json o = json::object();
      for (const auto& [k, lh] : v) o[k] = {lh.first, lh.second};
      return o;
    }
    case SettingType::kValues: {
      const auto& v = s.values(spec.name);
      if (v.empty()) return empty_is_null ? json() : json::object();
      return json(v);
    }
    case SettingType::kJoints: {
      const auto& v = s.joints(spec.name);
      return v.empty() && empty_is_null ? json() : joints_json(v, old);
    }
  }
  return json();
}

json setting_spec_json(const SettingSpec& spec) {
  json j = {{"name", spec.name}, {"type", setting_type_name(spec.type)}, {"help", spec.help}};
  switch (spec.type) {
    case SettingType::kNumber:
      j["default"] = spec.default_number;
      j["min"] = std::isfinite(spec.min) ? json(spec.min) : json();
      j["max"] = std::isfinite(spec.max) ? json(spec.max) : json();
      break;
    case SettingType::kNames:
    case SettingType::kJoints:
      j["default"] = json::array();
      break;
    case SettingType::kRanges:
    case SettingType::kValues:
      j["default"] = json::object();
      break;
  }
  return j;
}

}  // namespace rigcast
