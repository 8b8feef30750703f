// Ground-truth retargeting: known, speech-like ARKit weight curves drive virtual markers on a
// capture rig; rigcast retargets them onto that rig and onto the other ARKit rigs in
// ../shared/data/rigs, and the solved weights are compared with the truth by ARKit name
// (tests/transfer_eval.h). Goals (issue 22): self r >= 0.97; onto another rig r >= 0.6 and
// MAE <= 0.16 (aim r >= 0.8, MAE <= 0.1); jawOpen r >= 0.95; antagonists <= 0.05; at most 1
// weight a frame at the bound.
// Run: build/bench/bench_transfer [frames] [shared data folder]
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "transfer_eval.h"

using namespace rigcast;

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 3000;
  const std::string shared = argc > 2 ? argv[2] : RIGCAST_SOURCE_DIR "/../shared/data";
  if (!std::filesystem::is_directory(shared)) {
    std::printf("skipped: no shared data\n");
    return 0;
  }
  const std::string src = RIGCAST_SOURCE_DIR;
  const std::vector<transfer::Rig> rigs = {
      {"ict", shared + "/rigs/ict-facekit-full", 975, 968, 6331, 5826, 4841},
      {"rocketbox_male", src + "/samples/characters/rocketbox_male_08.glb", 3423, 3441, 3874, 3406,
       3418},
      {"rocketbox_female", shared + "/rigs/rocketbox/Female_Adult_01_facial.fbx", 3066, 2971, 3638,
       3160, 3051}};
  const double rate = 60;
  const Eigen::MatrixXd truth = transfer::speech_curves(frames, rate, 7);
  const std::string dir =
      (std::filesystem::temp_directory_path() / "rigcast_bench_transfer").string();
  std::printf("%d frames of speech-like ARKit curves at %g Hz; maps and virtual takes in %s\n",
              frames, rate, dir.c_str());
  std::printf("%-16s %-16s %6s %6s %6s %6s %6s %6s %6s %6s %6s %7s\n", "source", "target", "shapes",
              "r", "MAE", "MAE0", "jaw r", "antag", "bnd/f", "bndmax", "cmpnd", "fit mm");
  for (const bool calibrate : {false, true}) {
    std::printf(calibrate ? "-- each target calibrated on a range-of-motion take (range_mode 2)\n"
                          : "-- defaults (hold_compounds 1, antagonists 1, range_mode 1)\n");
    for (const auto& s : rigs) {
      for (const auto& t : rigs) {
        transfer::Case c{s, t, src + "/samples/animface_cheeks.c3d", dir, calibrate};
        auto score = transfer::run(c, truth, rate);
        if (!score.ok()) {
          std::printf("%-16s %-16s error: %s\n", s.name.c_str(), t.name.c_str(),
                      score.status().message().c_str());
          continue;
        }
        const auto& r = *score;
        std::printf("%-16s %-16s %6d %6.3f %6.3f %6.3f %6.3f %6.3f %6.2f %6.0f %6.3f %7.2f\n",
                    s.name.c_str(), t.name.c_str(), r.shapes, r.mean_r, r.mae, r.mae_zero, r.jaw_r,
                    r.antagonists, r.at_bound_mean, r.at_bound_max, r.compound_share,
                    r.fit_rmse_mm);
        std::fflush(stdout);
      }
    }
  }
  // A viseme-driven source: the Rocketbox male's 15 visemes. Solved back on it with the visemes
  // free, they must come back; with the defaults (visemes held) the ARKit shapes carry the
  // motion, and only the fit and the sanity of the weights can be judged.
  std::printf("-- viseme-driven: the Rocketbox male's visemes drive the markers\n");
  const Eigen::MatrixXd vis = transfer::viseme_curves(frames, rate, 7);
  for (const auto& t : rigs) {
    for (int hold : {0, 1}) {
      if (hold == 0 && t.name != "rocketbox_male") continue;
      transfer::Case c{rigs[1], t, src + "/samples/animface_cheeks.c3d", dir};
      c.truth_names = transfer::rocketbox_visemes();
      c.hold_compounds = hold;
      auto score = transfer::run(c, vis, rate);
      if (!score.ok()) {
        std::printf("visemes -> %s error: %s\n", t.name.c_str(), score.status().message().c_str());
        continue;
      }
      const auto& r = *score;
      std::printf(
          "rocketbox_male   %-16s hold_compounds %d: visemes compared %2d, r %6.3f, "
          "antag %.3f, pinned/frame %.2f (max %.0f), fit %.2f mm\n",
          t.name.c_str(), hold, r.shapes, r.mean_r, r.antagonists, r.at_bound_mean, r.at_bound_max,
          r.fit_rmse_mm);
      std::fflush(stdout);
    }
  }
  std::printf("-- semantic transfer: solved on the reference, copied by ARKit name\n");
  std::printf("%-16s %-16s %-16s %6s %6s %6s %6s %6s %6s %7s\n", "source", "reference", "target",
              "shapes", "r", "MAE", "jaw r", "antag", "bnd/f", "fit mm");
  for (const auto& s : rigs)
    for (const auto& ref : rigs)
      for (const auto& t : rigs) {
        if (ref.name == t.name || ref.name == s.name) continue;
        transfer::Case c{s, t, src + "/samples/animface_cheeks.c3d", dir};
        c.reference = ref;
        auto score = transfer::run(c, truth, rate);
        if (!score.ok()) {
          std::printf("%-16s %-16s %-16s error: %s\n", s.name.c_str(), ref.name.c_str(),
                      t.name.c_str(), score.status().message().c_str());
          continue;
        }
        const auto& r = *score;
        std::printf("%-16s %-16s %-16s %6d %6.3f %6.3f %6.3f %6.3f %6.2f %7.2f\n", s.name.c_str(),
                    ref.name.c_str(), t.name.c_str(), r.shapes, r.mean_r, r.mae, r.jaw_r,
                    r.antagonists, r.at_bound_mean, r.fit_rmse_mm);
        std::fflush(stdout);
      }
  return 0;
}
