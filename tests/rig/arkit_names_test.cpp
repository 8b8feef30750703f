// The ARKit vocabulary in the spellings real rigs use (Rocketbox, ICT FaceKit, Apple, Maya and
// Blender exports), and names that are not ARKit.
#include "rigcast/rig/arkit_names.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace rigcast {
namespace {

int index_of(const char* n) { return arkit_match(n).index; }

TEST(ArkitNames, EverySpellingOfAShapeIsThatShape) {
  const int jaw = index_of("jawOpen");
  ASSERT_GE(jaw, 0);
  EXPECT_STREQ(arkit_name(jaw), "jawOpen");
  for (const char* n : {"JawOpen", "jaw_open", "AK_25_JawOpen", "blendShape1.jawOpen",
                        "ARKit_jawOpen", "JAW_OPEN", "jaw-open"})
    EXPECT_EQ(index_of(n), jaw) << n;
  const int smile_l = index_of("mouthSmileLeft");
  for (const char* n : {"mouthSmile_L", "MouthSmileLeft", "AK_44_MouthSmileLeft", "mouth_smile_l",
                        "mouthSmile.L", "L_mouthSmile"})
    EXPECT_EQ(index_of(n), smile_l) << n;
  EXPECT_EQ(arkit_match("mouthSmile_L").split, ArkitSide::kNone);
  EXPECT_EQ(index_of("eyeBlink_R"), index_of("eyeBlinkRight"));
  // Sides of a shape ARKit has once (ICT FaceKit splits browInnerUp and cheekPuff).
  const ArkitMatch brow = arkit_match("browInnerUp_L");
  EXPECT_EQ(brow.index, index_of("browInnerUp"));
  EXPECT_EQ(brow.split, ArkitSide::kLeft);
  EXPECT_EQ(arkit_match("cheekPuff_R").split, ArkitSide::kRight);
}

TEST(ArkitNames, OtherVocabulariesAreNotArkit) {
  for (const char* n :
       {"AA_VI_10_aa", "AU_12_L_LipCornerPuller", "SR_34_Mouth_Smile_Left", "HB_07_MouthSmile",
        "cheekRaiser_L", "PupilDilate_L", "_Neutral", "", "Left", "mouth", "jawOpenWide"})
    EXPECT_EQ(index_of(n), -1) << n;
}

TEST(ArkitNames, FiftyTwoDistinctNamesEachFoundAgain) {
  std::set<std::string> seen;
  for (int i = 0; i < kArkitShapes; ++i) {
    seen.insert(arkit_name(i));
    EXPECT_EQ(index_of(arkit_name(i)), i) << arkit_name(i);
  }
  EXPECT_EQ(seen.size(), 52u);
  EXPECT_STREQ(arkit_name(52), "");
  for (const auto& [a, b] : arkit_antagonists()) {
    EXPECT_GE(a, 0);
    EXPECT_GE(b, 0);
  }
}

}  // namespace
}  // namespace rigcast
