// Removal of rigid head motion: every frame is moved by the rigid transform (rotation +
// translation, no scale) that best fits its stable markers (forehead, nose bridge, ...) onto a
// reference shape, so what remains is facial deformation in the reference's head space.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/take/marker_take.h"

namespace rigcast {

// What a basis records about how its data were stabilised.
struct StabilizeSettings {
  std::vector<std::string> stable_markers;  // S names; empty = no stabilisation
  // 3 x S, mm, columns in the order of stable_markers: the shape each frame is fitted onto, in
  // head space. Empty (0 columns) = stable_reference() of the first take of the first speaker.
  Eigen::Matrix3Xd reference;
};

struct StabilizeReport {
  int frames = 0;  // frames in the take
  // 0-based frames with fewer than 3 valid stable markers (or only collinear ones): the rigid
  // motion is unknown there, so every marker of the frame is set missing (NaN, valid = 0) and
  // the frame drops out of all statistics. The take keeps its frame count (and timing).
  std::vector<int> excluded_frames;
  // Distance |R p + t - q| of each valid stable marker p from its reference position q after
  // the fit, over all stabilised frames: RMS and maximum, mm.
  double residual_rms_mm = 0.0;
  double residual_max_mm = 0.0;
  // Per frame, the head's rotation away from the reference pose (R_f^-1, capture space):
  // what the stabilisation took out. Identity on excluded frames.
  std::vector<Eigen::Quaterniond> head;
};

// The mean shape of the stable markers over the frames of `take` where all of them are valid
// (3 x S, mm, in the order of `stable_markers`): a Procrustes mean. It starts from the plain
// per-marker mean of those frames and refines it twice by rigidly fitting every such frame
// onto the current mean and averaging the fitted shapes, so head rotation within the take does
// not blur it. Its coordinates stay close to the take's own (mean head pose).
// Errors: a name not in the take, a duplicate name, fewer than 3 names, no frame with all
// stable markers valid, or a degenerate (collinear) mean shape.
Expected<Eigen::Matrix3Xd> stable_reference(const MarkerTake& take,
                                            const std::vector<std::string>& stable_markers);

// Stabilises `take` in place: frame f, with valid stable markers P_f (3 x S_f, S_f >= 3), gets
// x -> R_f x + t_f for every marker, where (R_f, t_f) = rigid_fit(P_f, matching columns of
// `reference`). Missing samples stay missing. `reference` is 3 x S in the order of
// `stable_markers`, mm. Runs in parallel over frames; the result does not depend on threads.
Expected<StabilizeReport> stabilize(MarkerTake& take,
                                    const std::vector<std::string>& stable_markers,
                                    const Eigen::Matrix3Xd& reference);

}  // namespace rigcast
