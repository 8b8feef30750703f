// Keyframe reduction with a bound: per channel, the fewest keys (near enough: Ramer-Douglas-
// Peucker, as ozz-animation's offline optimiser decimates) such that LINEAR playback between
// them, as glTF plays it (lerp for weights and translations, slerp for rotations), stays within
// a tolerance of the solved value at every original frame. Deterministic.
#pragma once

#include <cstdint>
#include <vector>

#include "rigcast/rig/animation_clip.h"

namespace rigcast {

struct KeyTolerance {
  double weight = 0;       // morph weight units (max over a channel's targets)
  double degrees = 0;      // rotation: the angle between played and solved
  double mm = 0;           // translation: the distance between played and solved
  double mm_per_unit = 1;  // the file's translations are in these units

  // One bound E for every kind, each in its own unit (retarget --max-error, batch max_error).
  static KeyTolerance uniform(double e, double mm_per_unit) { return {e, e, e, mm_per_unit}; }
};

// What a clip's channels keep, and the largest deviation of their playback from the solved
// values measured at every frame (per kind of channel; 0 where the clip has none).
struct KeyReport {
  int64_t keys_before = 0, keys_after = 0;  // summed over channels
  double weight_error = 0, degrees_error = 0, mm_error = 0;
};

// Sets every channel's `keys` (a channel already reduced starts again from all frames) and
// reports the largest deviation of the result's playback from the values at every frame.
// Tolerances <= 0 keep every frame of that kind of channel.
KeyReport reduce_keys(AnimationClip& clip, const KeyTolerance& tolerance);

}  // namespace rigcast
