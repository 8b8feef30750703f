// One animation clip as solvers produce it and the glTF writer stores it: sampled at a fixed
// rate, LINEAR between samples, channels addressed by character node.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rigcast/core/status.h"

namespace rigcast {

// Every channel holds a value per frame; `keys` (optional) are the frames the file keeps
// (sorted, the first and last frame among them; empty = every frame), as keyframe reduction
// (keyframe_reduction.h) chooses them: playback interpolates between them.
struct WeightChannel {
  int node = -1;           // a node that instantiates a mesh with K morph targets
  Eigen::MatrixXd values;  // K x T, unitless morph weights, all of the mesh's targets in order
  std::vector<int> keys;
};

struct RotationChannel {
  int node = -1;
  Eigen::Matrix4Xd values;  // 4 x T, unit quaternions (x, y, z, w), the node's local rotation
  std::vector<int> keys;
};

struct TranslationChannel {
  int node = -1;
  Eigen::Matrix3Xd values;  // 3 x T, the node's local translation, file units
  std::vector<int> keys;
};

struct AnimationClip {
  std::string name;
  double rate_hz = 0;  // > 0
  int frames = 0;      // T >= 1
  std::vector<WeightChannel> weights;
  std::vector<RotationChannel> rotations;
  std::vector<TranslationChannel> translations;

  // Rules: name non-empty; rate > 0 and finite; frames >= 1; every channel has T columns, a
  // node >= 0 and finite values; quaternions have unit norm (1e-6); keys, where given, rise
  // strictly from 0 to T - 1.
  Status Validate() const;
};

}  // namespace rigcast
