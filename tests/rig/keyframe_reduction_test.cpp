// Keyframe reduction with a bound: a constant channel keeps 2 keys, a ramp 2, a slerp at
// constant speed 2; speech-like curves keep fewer keys and play back within the bound at every
// frame (measured independently here); tolerance 0 keeps every frame; the result is the same
// every run.
#include "rigcast/rig/keyframe_reduction.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

namespace rigcast {
namespace {

AnimationClip clip_of(int frames) {
  AnimationClip c;
  c.name = "c";
  c.rate_hz = 60;
  c.frames = frames;
  return c;
}

TEST(KeyframeReduction, ConstantRampAndSteadyTurnKeepTwoKeys) {
  AnimationClip c = clip_of(500);
  WeightChannel w;
  w.node = 0;
  w.values.resize(3, 500);
  for (int t = 0; t < 500; ++t) w.values.col(t) << 0.3, t / 499.0, 1 - 0.5 * t / 499.0;
  c.weights.push_back(w);
  RotationChannel r;
  r.node = 1;
  r.values.resize(4, 500);
  for (int t = 0; t < 500; ++t) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.6 * t / 499.0, Eigen::Vector3d::UnitX()));
    r.values.col(t) << q.x(), q.y(), q.z(), q.w();
  }
  c.rotations.push_back(r);
  TranslationChannel tr;
  tr.node = 2;
  tr.values.resize(3, 500);
  for (int t = 0; t < 500; ++t) tr.values.col(t) << 0.01, 0.002 * t, 0;
  c.translations.push_back(tr);
  const KeyReport k = reduce_keys(c, {1e-6, 1e-4, 1e-4, 1000});
  EXPECT_EQ(c.weights[0].keys, (std::vector<int>{0, 499}));
  EXPECT_EQ(c.rotations[0].keys, (std::vector<int>{0, 499}));
  EXPECT_EQ(c.translations[0].keys, (std::vector<int>{0, 499}));
  EXPECT_EQ(k.keys_before, 1500);
  EXPECT_EQ(k.keys_after, 6);
  EXPECT_LT(k.weight_error, 1e-12);
  EXPECT_TRUE(c.Validate().ok());
}

// Smooth speech-like curves (sums of sines, clamped) with 0.002 of noise, 20 targets.
WeightChannel speechy(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 0.002);
  WeightChannel w;
  w.node = 0;
  w.values.resize(20, frames);
  for (int k = 0; k < 20; ++k) {
    // 0.5 to 2 Hz and up to 3 Hz at 60 Hz: syllable-rate motion.
    const double f1 = 0.05 + 0.15 * u(rng), f2 = 0.3 * u(rng), p = 6.28 * u(rng);
    for (int t = 0; t < frames; ++t)
      w.values(k, t) =
          std::clamp(0.4 + 0.4 * std::sin(f1 * t + p) + 0.2 * std::sin(f2 * t) + g(rng), 0.0, 1.0);
  }
  return w;
}

TEST(KeyframeReduction, SpeechLikeCurvesStayWithinTheBoundAtEveryFrame) {
  for (const double tol : {0.002, 0.01, 0.05}) {
    AnimationClip c = clip_of(3000);
    c.weights.push_back(speechy(3000, 5));
    const Eigen::MatrixXd solved = c.weights[0].values;
    const KeyReport k = reduce_keys(c, {tol, tol, tol, 1});
    const std::vector<int>& keys = c.weights[0].keys;
    ASSERT_GE(keys.size(), 2u);
    // Below the noise (0.002 here) nearly every frame is needed; well above it far fewer.
    if (tol >= 0.05) EXPECT_LT(static_cast<int64_t>(keys.size()), 3000 / 2) << tol;
    // Playback as a glTF player does it, independently of the library.
    double worst = 0;
    for (size_t i = 1; i < keys.size(); ++i)
      for (int t = keys[i - 1]; t <= keys[i]; ++t) {
        const double a = (t - keys[i - 1]) / double(keys[i] - keys[i - 1]);
        const Eigen::VectorXd played = (1 - a) * solved.col(keys[i - 1]) + a * solved.col(keys[i]);
        worst = std::max(worst, (played - solved.col(t)).cwiseAbs().maxCoeff());
      }
    EXPECT_LE(worst, tol) << tol;
    EXPECT_DOUBLE_EQ(worst, k.weight_error);
    AnimationClip again = clip_of(3000);
    again.weights.push_back(speechy(3000, 5));
    reduce_keys(again, {tol, tol, tol, 1});
    EXPECT_EQ(again.weights[0].keys, keys);  // deterministic
  }
  // Looser bounds keep fewer keys.
  AnimationClip a = clip_of(3000), b = clip_of(3000);
  a.weights.push_back(speechy(3000, 5));
  b.weights.push_back(speechy(3000, 5));
  EXPECT_GT(reduce_keys(a, {0.002, 1, 1, 1}).keys_after,
            reduce_keys(b, {0.05, 1, 1, 1}).keys_after);
}

TEST(KeyframeReduction, ZeroToleranceKeepsEveryFrame) {
  AnimationClip c = clip_of(100);
  c.weights.push_back(speechy(100, 1));
  const KeyReport k = reduce_keys(c, {0, 0, 0, 1});
  EXPECT_EQ(k.keys_after, 100);
  EXPECT_EQ(c.weights[0].keys.size(), 100u);
  AnimationClip one = clip_of(1);
  one.weights.push_back(speechy(1, 1));
  EXPECT_EQ(reduce_keys(one, {0.1, 0.1, 0.1, 1}).keys_after, 1);
}

TEST(KeyframeReduction, BadKeysAreRefusedByValidate) {
  AnimationClip c = clip_of(10);
  c.weights.push_back(speechy(10, 1));
  c.weights[0].keys = {0, 5, 5, 9};
  EXPECT_FALSE(c.Validate().ok());
  c.weights[0].keys = {1, 9};
  EXPECT_FALSE(c.Validate().ok());
  c.weights[0].keys = {0, 4, 9};
  EXPECT_TRUE(c.Validate().ok());
}

}  // namespace
}  // namespace rigcast
