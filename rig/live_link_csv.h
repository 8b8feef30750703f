// The Live Link Face CSV: what Epic's iPhone app records, and what Unreal's LiveLinkFaceImporter,
// Unity and Blender add-ons read. One row per frame:
//   Timecode (HH:MM:SS:FF.fff), BlendShapeCount (61), the 52 ARKit weights in Live Link's order
//   (EyeBlinkLeft ... TongueOut), HeadYaw, HeadPitch, HeadRoll, LeftEyeYaw, LeftEyePitch,
//   LeftEyeRoll, RightEyeYaw, RightEyePitch, RightEyeRoll (radians).
// The curves convert to and from a character's animation by ARKit meaning (arkit_names.h),
// whatever the rig calls its targets.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/rig/animation_clip.h"
#include "rigcast/rig/character.h"

namespace rigcast {

// The 63 columns, in order: Timecode, BlendShapeCount, and the 61 values it counts.
const std::vector<std::string>& live_link_columns();

struct ArkitCurves {
  double rate_hz = 0;        // > 0
  double start_seconds = 0;  // time of frame 0 (the timecode's origin is 00:00:00:00)
  Eigen::MatrixXd weights;   // 52 x T, ARKit order (arkit_name(i)), unitless
  Eigen::MatrixXd head;      // 3 x T: yaw, pitch, roll, radians (0 where unknown)
  Eigen::MatrixXd eyes;      // 6 x T: left yaw, pitch, roll, right yaw, pitch, roll, radians

  // Rules: rate > 0 and finite; start >= 0; T >= 1; every matrix has T columns; finite values.
  Status Validate() const;
};

// Writes `curves` as a Live Link Face CSV (atomically); weights with 6 decimals.
Status write_live_link_csv(const ArkitCurves& curves, const std::string& path);
// The same into an open file (one of several written together); `path` names it in errors.
Status write_live_link_csv(const ArkitCurves& curves, std::FILE* f, const std::string& path);

// Reads a Live Link Face CSV. The header must be the 63 columns in order (else an error naming
// the first column that differs). Frames are placed by their timecodes: the rate is
// `rate_hz` when > 0, else the frame field's cycle (its largest value + 1, over a take of at
// least a second), and rows are resampled onto that rate linearly, so dropped or repeated
// phone frames do not shift the timing.
Expected<ArkitCurves> read_live_link_csv(const std::string& path, double rate_hz = 0);

// The ARKit curves of `clip` on `character`: from the weight channel of the mesh with the most
// ARKit-named targets (a split shape, browInnerUp_L/_R, gives the mean of its sides; shapes
// the rig lacks are 0). `target_names` (a map's: map name -> mesh target name) names targets
// whose own names are not ARKit spellings. Head and eyes are 0 (the caller fills the head from
// the stabilisation). Error: no mesh with ARKit
// targets, or no weight channel for it.
Expected<ArkitCurves> arkit_curves(const Character& character, const AnimationClip& clip,
                                   const std::map<std::string, std::string>& target_names = {});

// An animation of `character` from ARKit curves: every mesh's ARKit-named targets (both sides
// of a split shape) take their shape's curve, other targets stay at 0. Error: no mesh with
// ARKit-named targets.
Expected<AnimationClip> arkit_clip(const Character& character, const ArkitCurves& curves,
                                   const std::string& name,
                                   const std::map<std::string, std::string>& target_names = {});

}  // namespace rigcast
