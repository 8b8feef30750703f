// Simulated viewers for the perceptual test, for demos and tests of the analysis: each viewer
// answers "different" with probability
//   p = lapse / 2 + (1 - lapse) / (1 + exp(-(rmse - threshold_s) / slope))
// where rmse is the reconstruction RMSE (mm) of the comparison shown (a logistic psychometric
// curve with lapses: even an identical pair is called different lapse/2 of the time, and a very
// poor one same as often). threshold_s = threshold * exp(spread * z_s) varies by viewer
// (z_s standard normal). Seeded; the same plan and options give the same votes on every
// platform.
#pragma once

#include <cstdint>
#include <vector>

#include "rigcast/core/status.h"
#include "rigcast/perception/perception_plan.h"
#include "rigcast/perception/vote_analysis.h"

namespace rigcast {

struct SimulationOptions {
  uint64_t seed = 1;
  // mm; 0 = the mean over the plan's conditions of the RMSE at k = round(d / 3) (the paper
  // chose k = 33 of 99).
  double threshold_mm = 0;
  double slope_mm = 0;  // 0 = threshold / 4
  double lapse = 0.1;   // in [0, 1]
  double spread = 0.25;
};

// One vote per trial of every playlist, subjects in order ("01", "02", ...), trials in order.
Expected<std::vector<Vote>> simulated_votes(const PerceptionPlan& plan,
                                            const SimulationOptions& options);

}  // namespace rigcast
