// What a retarget looks like: a contact sheet of the character's face posed by the solved clip
// at a few telling frames, front and three-quarter views, the warped markers drawn on it (green)
// beside the points the face puts them at (red), each view labelled with its frame number and
// why it was chosen. Rendered by rigcast's own rasteriser (media/mesh_raster.h): no GPU, no
// display.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/retarget/pipeline.h"
#include "rigcast/rig/animation_clip.h"

namespace rigcast {

struct PreviewFrame {
  int frame = 0;      // 0-based frame of the clip
  std::string label;  // "neutral", "widest", "worst fit" or "" (evenly spaced)
};

// The frames a sheet shows, in frame order: the one whose markers are nearest their neutral
// points, the one whose markers move farthest from them (on a speech take, the widest mouth
// opening), the one with the largest fit error, then evenly spaced frames until `count` (or
// every frame of a shorter clip). `displacement` and `fit_error` have one entry per frame (mm,
// NaN = unknown); a frame picked twice keeps its first label.
std::vector<PreviewFrame> preview_frames(const Eigen::VectorXd& displacement,
                                         const Eigen::VectorXd& fit_error, int count);

struct PreviewOptions {
  int view_width = 400, view_height = 300;  // pixels of one view
  int frames = 8;                           // frames on the sheet (>= 6 asked for)
};

struct PreviewReport {
  std::vector<PreviewFrame> frames;
  int width = 0, height = 0;  // of the sheet, pixels
};

// Writes the clip's contact sheet to `path` (PNG). `targets`: 3N x T, the warped markers the
// solve fitted (retarget_clip's `warped`), in the bound mesh's space.
Expected<PreviewReport> write_retarget_preview(const RetargetRig& rig, const AnimationClip& clip,
                                               const Eigen::MatrixXd& targets,
                                               const std::string& path,
                                               const PreviewOptions& options = {});

}  // namespace rigcast
