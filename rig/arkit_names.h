// The ARKit 52 blendshape vocabulary, and which of a rig's morph targets are which, whatever the
// spelling: "jawOpen", "JawOpen", "jaw_open", "AK_25_JawOpen", "mouthSmile_L",
// "mouthSmileLeft", "blendShape1.mouthSmileLeft", "eyeBlink.L", ... ARKit's shapes are defined by
// meaning (Apple: "jawOpen: opening of the lower jaw"), which is what makes weights comparable,
// and copyable, between rigs.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace rigcast {

constexpr int kArkitShapes = 52;

// ARKit's own spelling of shape i (0 <= i < 52, Apple's order: browDownLeft ... tongueOut).
const char* arkit_name(int i);

enum class ArkitSide { kNone, kLeft, kRight };

struct ArkitMatch {
  int index = -1;  // 0..51, or -1: not an ARKit shape
  // A side the rig splits a one-sided ARKit shape into ("browInnerUp_L", "cheekPuff_R"); kNone
  // when the target is the ARKit shape itself (sides included: "mouthSmile_L" is
  // mouthSmileLeft, kNone).
  ArkitSide split = ArkitSide::kNone;
};

// Which ARKit shape a morph target's name spells. Case, separators ('_', '-', '.', ' ', camel
// case), a leading namespace ("blendShape1.") and a leading vendor prefix ("AK_25_", "ARKit_",
// "BS_") do not matter; "L"/"Left" and "R"/"Right" as words of their own are sides.
ArkitMatch arkit_match(std::string_view target_name);

// The named antagonist pairs (ARKit indices): shapes that pull one part two opposite ways, so a
// face never shows both (jawLeft/jawRight, mouthLeft/mouthRight).
const std::vector<std::pair<int, int>>& arkit_antagonists();

}  // namespace rigcast
