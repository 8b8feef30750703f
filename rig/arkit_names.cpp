#include "rigcast/rig/arkit_names.h"

#include <algorithm>
#include <cctype>

namespace rigcast {
namespace {

constexpr const char* kNames[kArkitShapes] = {
    "browDownLeft",      "browDownRight",      "browInnerUp",         "browOuterUpLeft",
    "browOuterUpRight",  "cheekPuff",          "cheekSquintLeft",     "cheekSquintRight",
    "eyeBlinkLeft",      "eyeBlinkRight",      "eyeLookDownLeft",     "eyeLookDownRight",
    "eyeLookInLeft",     "eyeLookInRight",     "eyeLookOutLeft",      "eyeLookOutRight",
    "eyeLookUpLeft",     "eyeLookUpRight",     "eyeSquintLeft",       "eyeSquintRight",
    "eyeWideLeft",       "eyeWideRight",       "jawForward",          "jawLeft",
    "jawOpen",           "jawRight",           "mouthClose",          "mouthDimpleLeft",
    "mouthDimpleRight",  "mouthFrownLeft",     "mouthFrownRight",     "mouthFunnel",
    "mouthLeft",         "mouthLowerDownLeft", "mouthLowerDownRight", "mouthPressLeft",
    "mouthPressRight",   "mouthPucker",        "mouthRight",          "mouthRollLower",
    "mouthRollUpper",    "mouthShrugLower",    "mouthShrugUpper",     "mouthSmileLeft",
    "mouthSmileRight",   "mouthStretchLeft",   "mouthStretchRight",   "mouthUpperUpLeft",
    "mouthUpperUpRight", "noseSneerLeft",      "noseSneerRight",      "tongueOut"};

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Words of a name: split at separators, at lower->upper case steps and at letter/digit steps.
std::vector<std::string> words(std::string_view s) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(lower(cur)), cur.clear();
  };
  for (size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    if (!cur.empty()) {
      const unsigned char p = static_cast<unsigned char>(cur.back());
      if ((std::islower(p) && std::isupper(c)) || (std::isdigit(p) != 0) != (std::isdigit(c) != 0))
        flush();
    }
    cur.push_back(static_cast<char>(c));
  }
  flush();
  return out;
}

int find_name(const std::string& key) {
  for (int i = 0; i < kArkitShapes; ++i)
    if (lower(kNames[i]) == key) return i;
  return -1;
}

}  // namespace

const char* arkit_name(int i) { return i >= 0 && i < kArkitShapes ? kNames[i] : ""; }

ArkitMatch arkit_match(std::string_view name) {
  // A namespace ("blendShape1.jawOpen", "Face|jawOpen"): the last part names the shape.
  const size_t cut = name.find_last_of(".|:");
  if (cut != std::string_view::npos && cut + 1 < name.size()) {
    const std::string_view rest = name.substr(cut + 1);
    // "eyeBlink.L" keeps its side: only a part longer than a side is a name of its own.
    if (rest.size() > 5) name = rest;
  }
  std::vector<std::string> w = words(name);
  // Vendor prefixes and numbering before the name.
  static const char* kPrefixes[] = {"ak", "arkit", "bs", "blendshape", "blendshapes", "shape"};
  while (w.size() > 1 &&
         (std::all_of(w[0].begin(), w[0].end(), ::isdigit) ||
          std::find(std::begin(kPrefixes), std::end(kPrefixes), w[0]) != std::end(kPrefixes)))
    w.erase(w.begin());
  ArkitSide side = ArkitSide::kNone;
  std::string stem;
  for (size_t i = 0; i < w.size(); ++i) {
    if (w.size() > 1 && (w[i] == "l" || w[i] == "left")) {
      side = ArkitSide::kLeft;
    } else if (w.size() > 1 && (w[i] == "r" || w[i] == "right")) {
      side = ArkitSide::kRight;
    } else if (!std::all_of(w[i].begin(), w[i].end(), ::isdigit)) {
      stem += w[i];
    }
  }
  ArkitMatch m;
  if (stem.empty()) return m;
  const char* suffix = side == ArkitSide::kLeft ? "left" : side == ArkitSide::kRight ? "right" : "";
  m.index = find_name(stem + suffix);
  if (m.index >= 0 || side == ArkitSide::kNone) return m;
  // A side of a shape ARKit has only once (browInnerUp, cheekPuff, mouthClose, ...).
  m.index = find_name(stem);
  if (m.index >= 0) m.split = side;
  return m;
}

const std::vector<std::pair<int, int>>& arkit_antagonists() {
  static const std::vector<std::pair<int, int>> pairs = {
      {find_name("jawleft"), find_name("jawright")},
      {find_name("mouthleft"), find_name("mouthright")}};
  return pairs;
}

}  // namespace rigcast
