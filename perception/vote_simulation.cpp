#include "rigcast/perception/vote_simulation.h"

#include <cmath>

#include "rigcast/perception/seeded_random.h"

namespace rigcast {

Expected<std::vector<Vote>> simulated_votes(const PerceptionPlan& plan,
                                            const SimulationOptions& o) {
  if (!(o.lapse >= 0 && o.lapse <= 1))
    return InvalidInput("option 'lapse': expected a number in [0, 1]");
  if (!(o.threshold_mm >= 0) || !(o.slope_mm >= 0) || !(o.spread >= 0))
    return InvalidInput(
        "option 'threshold_mm', option 'slope_mm', option 'spread': expected numbers >= 0");
  if (plan.conditions.empty() || plan.dimension < 1)
    return InvalidInput("simulate: the plan has no conditions");
  double threshold = o.threshold_mm;
  if (threshold == 0) {
    const int k = std::max(1, static_cast<int>(std::lround(plan.dimension / 3.0)));
    for (const auto& c : plan.conditions) threshold += c.rmse_mm[k - 1];
    threshold /= static_cast<double>(plan.conditions.size());
  }
  if (!(threshold > 0)) threshold = 1e-3;  // all errors zero: any positive scale will do
  const double slope = o.slope_mm > 0 ? o.slope_mm : threshold / 4;
  SeededRandom rng(o.seed);
  std::vector<Vote> votes;
  const int width = std::max<int>(2, static_cast<int>(std::to_string(plan.subjects).size()));
  for (int s = 0; s < plan.subjects; ++s) {
    // Box-Muller from two of our own uniforms (std::normal_distribution is not portable).
    const double u1 = 1.0 - rng.uniform(), u2 = rng.uniform();
    const double z = std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
    const double ts = threshold * std::exp(o.spread * z);
    std::string name = std::to_string(s + 1);
    name = std::string(width - std::min<int>(width, name.size()), '0') + name;
    for (int id : plan.playlists[s]) {
      const PlanComparison& c = plan.comparisons[id - 1];
      const PlanCondition& cond = plan.conditions[c.condition];
      const double p = o.lapse / 2 + (1 - o.lapse) / (1 + std::exp(-(c.rmse_mm - ts) / slope));
      Vote v;
      v.subject = name;
      v.sentence = c.sentence;
      v.target = cond.target;
      v.method = cond.method;
      v.bin = c.bin;
      v.k = c.k;
      v.original_left = c.original_left;
      v.different = rng.uniform() < p;
      v.simulated = true;
      votes.push_back(std::move(v));
    }
  }
  return votes;
}

}  // namespace rigcast
