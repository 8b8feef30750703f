#include "rigcast/rig/live_link_csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "rigcast/core/atomic_file.h"
#include "rigcast/core/printable.h"
#include "rigcast/rig/arkit_names.h"

namespace rigcast {
namespace {

constexpr int kShapes = kArkitShapes;  // columns 2 .. 53
constexpr int kColumns = 63;           // Timecode, BlendShapeCount and the 61 values
constexpr int kValues = 61;            // what BlendShapeCount says

// ARKit index of Live Link column 2 + i.
const std::vector<int>& column_shapes() {
  static const std::vector<int> shapes = [] {
    std::vector<int> s;
    for (int i = 0; i < kShapes; ++i) s.push_back(arkit_match(live_link_columns()[2 + i]).index);
    return s;
  }();
  return shapes;
}

std::string timecode(double seconds, double rate) {
  // Whole frames from 00:00:00:00, so a take's frame 1 at 60 Hz is 00:00:00:01.000.
  const double frames = seconds * rate;
  const double whole = std::floor(frames + 1e-6);
  const double sub = std::max(0.0, frames - whole);
  const double second = std::floor(whole / rate + 1e-9);
  const long long ff = std::llround(whole - std::ceil(second * rate - 1e-9));
  const long long s = static_cast<long long>(second);
  char buf[48];
  std::snprintf(buf, sizeof buf, "%02lld:%02lld:%02lld:%02lld.%03lld", s / 3600, s / 60 % 60,
                s % 60, std::max(0ll, ff), std::min(999ll, std::llround(sub * 1000)));
  return buf;
}

struct Timecode {
  double seconds = 0;  // HH:MM:SS
  double frame = 0;    // FF.fff
};

bool parse_timecode(std::string_view s, Timecode* t) {
  int part[4] = {0, 0, 0, 0};
  size_t at = 0;
  for (int k = 0; k < 4; ++k) {
    const auto [end, ec] = std::from_chars(s.data() + at, s.data() + s.size(), part[k]);
    if (ec != std::errc() || part[k] < 0) return false;
    at = static_cast<size_t>(end - s.data());
    if (k < 3) {
      if (at >= s.size() || s[at] != ':') return false;
      ++at;
    }
  }
  double sub = 0;
  if (at < s.size()) {
    if (s[at] != '.') return false;
    const std::string_view digits = s.substr(at + 1);
    if (digits.empty() || digits.size() > 9) return false;
    int v = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
    if (ec != std::errc() || end != digits.data() + digits.size()) return false;
    sub = v / std::pow(10.0, static_cast<double>(digits.size()));
  }
  if (part[1] > 59 || part[2] > 59) return false;
  t->seconds = part[0] * 3600.0 + part[1] * 60.0 + part[2];
  t->frame = part[3] + sub;
  return true;
}

void split(std::string_view line, std::vector<std::string_view>* out) {
  out->clear();
  size_t at = 0;
  while (true) {
    const size_t comma = line.find(',', at);
    std::string_view f = line.substr(at, comma == std::string_view::npos ? line.npos : comma - at);
    while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\t' || f.back() == '\r'))
      f.remove_suffix(1);
    out->push_back(f);
    if (comma == std::string_view::npos) break;
    at = comma + 1;
  }
}

// The ARKit shape a mesh target stands for: its map name's (target_names: map -> mesh) when
// that is an ARKit spelling, else its own.
ArkitMatch target_shape(const std::string& target,
                        const std::map<std::string, std::string>& target_names) {
  for (const auto& [map_name, mesh_name] : target_names)
    if (mesh_name == target)
      if (ArkitMatch m = arkit_match(map_name); m.index >= 0) return m;
  return arkit_match(target);
}

int arkit_target_count(const CharacterMesh& mesh,
                       const std::map<std::string, std::string>& target_names) {
  int n = 0;
  for (const MorphTarget& t : mesh.targets) n += target_shape(t.name, target_names).index >= 0;
  return n;
}

}  // namespace

const std::vector<std::string>& live_link_columns() {
  static const std::vector<std::string> kNames = {"Timecode",
                                                  "BlendShapeCount",
                                                  "EyeBlinkLeft",
                                                  "EyeLookDownLeft",
                                                  "EyeLookInLeft",
                                                  "EyeLookOutLeft",
                                                  "EyeLookUpLeft",
                                                  "EyeSquintLeft",
                                                  "EyeWideLeft",
                                                  "EyeBlinkRight",
                                                  "EyeLookDownRight",
                                                  "EyeLookInRight",
                                                  "EyeLookOutRight",
                                                  "EyeLookUpRight",
                                                  "EyeSquintRight",
                                                  "EyeWideRight",
                                                  "JawForward",
                                                  "JawRight",
                                                  "JawLeft",
                                                  "JawOpen",
                                                  "MouthClose",
                                                  "MouthFunnel",
                                                  "MouthPucker",
                                                  "MouthRight",
                                                  "MouthLeft",
                                                  "MouthSmileLeft",
                                                  "MouthSmileRight",
                                                  "MouthFrownLeft",
                                                  "MouthFrownRight",
                                                  "MouthDimpleLeft",
                                                  "MouthDimpleRight",
                                                  "MouthStretchLeft",
                                                  "MouthStretchRight",
                                                  "MouthRollLower",
                                                  "MouthRollUpper",
                                                  "MouthShrugLower",
                                                  "MouthShrugUpper",
                                                  "MouthPressLeft",
                                                  "MouthPressRight",
                                                  "MouthLowerDownLeft",
                                                  "MouthLowerDownRight",
                                                  "MouthUpperUpLeft",
                                                  "MouthUpperUpRight",
                                                  "BrowDownLeft",
                                                  "BrowDownRight",
                                                  "BrowInnerUp",
                                                  "BrowOuterUpLeft",
                                                  "BrowOuterUpRight",
                                                  "CheekPuff",
                                                  "CheekSquintLeft",
                                                  "CheekSquintRight",
                                                  "NoseSneerLeft",
                                                  "NoseSneerRight",
                                                  "TongueOut",
                                                  "HeadYaw",
                                                  "HeadPitch",
                                                  "HeadRoll",
                                                  "LeftEyeYaw",
                                                  "LeftEyePitch",
                                                  "LeftEyeRoll",
                                                  "RightEyeYaw",
                                                  "RightEyePitch",
                                                  "RightEyeRoll"};
  return kNames;
}

Status ArkitCurves::Validate() const {
  if (!(rate_hz > 0) || !std::isfinite(rate_hz))
    return InvalidInput("rate: expected a finite rate > 0 Hz");
  if (!(start_seconds >= 0) || !std::isfinite(start_seconds))
    return InvalidInput("start: expected a finite time >= 0 s");
  const Eigen::Index t = weights.cols();
  if (t < 1 || weights.rows() != kShapes) return InvalidInput("weights: expected 52 x T, T >= 1");
  if (head.rows() != 3 || head.cols() != t) return InvalidInput("head: expected 3 x T");
  if (eyes.rows() != 6 || eyes.cols() != t) return InvalidInput("eyes: expected 6 x T");
  if (!weights.allFinite() || !head.allFinite() || !eyes.allFinite())
    return InvalidInput("values: expected finite numbers");
  return Status::Ok();
}

Status write_live_link_csv(const ArkitCurves& c, std::FILE* f, const std::string& path) {
  if (Status s = c.Validate(); !s.ok()) return InvalidInput(path + ": " + s.message());
  const auto& cols = live_link_columns();
  for (int i = 0; i < kColumns; ++i) std::fprintf(f, i ? ",%s" : "%s", cols[i].c_str());
  std::fputc('\n', f);
  const std::vector<int>& shape = column_shapes();
  for (Eigen::Index t = 0; t < c.weights.cols(); ++t) {
    std::fprintf(f, "%s,%d", timecode(c.start_seconds + t / c.rate_hz, c.rate_hz).c_str(), kValues);
    for (int i = 0; i < kShapes; ++i) std::fprintf(f, ",%.6f", c.weights(shape[i], t));
    for (int i = 0; i < 3; ++i) std::fprintf(f, ",%.6f", c.head(i, t));
    for (int i = 0; i < 6; ++i) std::fprintf(f, ",%.6f", c.eyes(i, t));
    std::fputc('\n', f);
  }
  return std::ferror(f) ? IoError(path + ": write failed") : Status::Ok();
}

Status write_live_link_csv(const ArkitCurves& c, const std::string& path) {
  // The writer validates first; a refusal leaves no file (write_file_atomic).
  return write_file_atomic(path, [&](std::FILE* f) { return write_live_link_csv(c, f, path); });
}

Expected<ArkitCurves> read_live_link_csv(const std::string& path, double rate_hz) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError(path + ": cannot open");
  std::string line;
  std::vector<std::string_view> f;
  if (!std::getline(in, line))
    return InvalidInput(path + ": line 1: expected the Live Link Face header, found an empty file");
  if (line.size() >= 3 && line.compare(0, 3, "\xef\xbb\xbf") == 0) line.erase(0, 3);  // BOM
  split(line, &f);
  const auto& cols = live_link_columns();
  for (int i = 0; i < kColumns; ++i) {
    if (i >= static_cast<int>(f.size()))
      return InvalidInput(path + ": line 1: column " + std::to_string(i + 1) + ": expected '" +
                          cols[i] + "' (the Live Link Face layout), found the end of the header");
    if (f[i] != cols[i])
      return InvalidInput(path + ": line 1: column " + std::to_string(i + 1) + ": expected '" +
                          cols[i] + "' (the Live Link Face layout), found " + quoted(f[i]));
  }
  if (f.size() > static_cast<size_t>(kColumns))
    return InvalidInput(path + ": line 1: column 64: expected the end of the header after '" +
                        cols.back() + "', found " + quoted(f[kColumns]));
  std::vector<Timecode> times;
  std::vector<std::vector<double>> rows;
  int64_t number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty() || line == "\r") continue;
    split(line, &f);
    const std::string where = path + ": line " + std::to_string(number) + ": ";
    if (f.size() != static_cast<size_t>(kColumns))
      return InvalidInput(where + "expected 63 fields as in the header, found " +
                          std::to_string(f.size()));
    Timecode tc;
    if (!parse_timecode(f[0], &tc))
      return InvalidInput(where + "Timecode: expected HH:MM:SS:FF(.fff), found " + quoted(f[0]));
    std::vector<double> v(kColumns - 2);
    for (int i = 2; i < kColumns; ++i) {
      const std::string_view s = f[i];
      const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v[i - 2]);
      if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v[i - 2]))
        return InvalidInput(where + cols[i] + ": expected a number, found " + quoted(s));
    }
    times.push_back(tc);
    rows.push_back(std::move(v));
  }
  if (rows.empty())
    return InvalidInput(path + ": expected at least 1 frame after the header, found none");
  double rate = rate_hz;
  if (!(rate > 0)) {
    double top = 0;
    for (const Timecode& t : times) top = std::max(top, std::floor(t.frame));
    if (times.back().seconds - times.front().seconds < 1 || top < 1)
      return InvalidInput(path +
                          ": Timecode: the frames span less than a second, so the rate "
                          "is unknown (give option 'rate')");
    rate = top + 1;
  }
  std::vector<double> t(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    t[i] = times[i].seconds + times[i].frame / rate;
    if (i && t[i] < t[i - 1])
      return InvalidInput(path + ": Timecode: frame " + std::to_string(i + 1) +
                          " comes before the one above it; expected times in order");
  }
  ArkitCurves c;
  c.rate_hz = rate;
  c.start_seconds = t.front();
  const int64_t frames = std::llround((t.back() - t.front()) * rate) + 1;
  if (frames > 64 * static_cast<int64_t>(rows.size()) + 64)
    return InvalidInput(path + ": Timecode: gaps between rows are larger than 64 frames");
  c.weights.resize(kShapes, frames);
  c.head.resize(3, frames);
  c.eyes.resize(6, frames);
  const std::vector<int>& shape = column_shapes();
  size_t r = 0;
  for (int64_t k = 0; k < frames; ++k) {
    const double at = c.start_seconds + k / rate;
    while (r + 1 < rows.size() && t[r + 1] <= at + 1e-9) ++r;
    const size_t s = std::min(r + 1, rows.size() - 1);
    const double span = t[s] - t[r];
    const double a = span > 0 ? std::clamp((at - t[r]) / span, 0.0, 1.0) : 0.0;
    auto value = [&](int col) { return (1 - a) * rows[r][col] + a * rows[s][col]; };
    for (int i = 0; i < kShapes; ++i) c.weights(shape[i], k) = value(i);
    for (int i = 0; i < 3; ++i) c.head(i, k) = value(kShapes + i);
    for (int i = 0; i < 6; ++i) c.eyes(i, k) = value(kShapes + 3 + i);
  }
  return c;
}

Expected<ArkitCurves> arkit_curves(const Character& character, const AnimationClip& clip,
                                   const std::map<std::string, std::string>& target_names) {
  int best = -1, best_count = 0;
  for (size_t m = 0; m < character.meshes.size(); ++m)
    if (const int n = arkit_target_count(character.meshes[m], target_names); n > best_count)
      best = static_cast<int>(m), best_count = n;
  if (best < 0)
    return InvalidInput(character.file +
                        ": no mesh has ARKit-named morph targets (jawOpen, "
                        "AK_25_JawOpen, ...): nothing to write as ARKit curves");
  const WeightChannel* ch = nullptr;
  for (const WeightChannel& w : clip.weights)
    if (w.node >= 0 && w.node < static_cast<int>(character.nodes.size()) &&
        character.nodes[w.node].mesh == best)
      ch = &w;
  if (!ch)
    return InvalidInput(character.file + ": clip '" + clip.name + "': no weights for mesh '" +
                        character.meshes[best].name + "'");
  const CharacterMesh& mesh = character.meshes[best];
  ArkitCurves c;
  c.rate_hz = clip.rate_hz;
  c.weights = Eigen::MatrixXd::Zero(kShapes, clip.frames);
  c.head = Eigen::MatrixXd::Zero(3, clip.frames);
  c.eyes = Eigen::MatrixXd::Zero(6, clip.frames);
  Eigen::MatrixXd sides = Eigen::MatrixXd::Zero(kShapes, clip.frames);
  std::vector<int> whole(kShapes, 0), halves(kShapes, 0);
  for (size_t j = 0; j < mesh.targets.size(); ++j) {
    const ArkitMatch m = target_shape(mesh.targets[j].name, target_names);
    if (m.index < 0) continue;
    if (m.split == ArkitSide::kNone) {
      c.weights.row(m.index) = ch->values.row(j);
      whole[m.index] = 1;
    } else {
      sides.row(m.index) += ch->values.row(j);
      ++halves[m.index];
    }
  }
  for (int i = 0; i < kShapes; ++i)
    if (!whole[i] && halves[i]) c.weights.row(i) = sides.row(i) / halves[i];
  return c;
}

Expected<AnimationClip> arkit_clip(const Character& character, const ArkitCurves& curves,
                                   const std::string& name,
                                   const std::map<std::string, std::string>& target_names) {
  RIGCAST_RETURN_IF_ERROR(curves.Validate());
  AnimationClip clip;
  clip.name = name;
  clip.rate_hz = curves.rate_hz;
  clip.frames = static_cast<int>(curves.weights.cols());
  for (const CharacterMesh& mesh : character.meshes) {
    if (arkit_target_count(mesh, target_names) == 0) continue;
    Eigen::MatrixXd v = Eigen::MatrixXd::Zero(mesh.targets.size(), clip.frames);
    for (size_t j = 0; j < mesh.targets.size(); ++j)
      if (const ArkitMatch m = target_shape(mesh.targets[j].name, target_names); m.index >= 0)
        v.row(j) = curves.weights.row(m.index);
    for (int node : mesh.nodes) clip.weights.push_back({node, v});
  }
  if (clip.weights.empty())
    return InvalidInput(character.file +
                        ": no mesh has ARKit-named morph targets (jawOpen, "
                        "AK_25_JawOpen, ...) for the curves to drive");
  return clip;
}

}  // namespace rigcast
