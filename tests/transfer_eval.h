// A ground truth for retargeting: known ARKit weight curves drive virtual markers on one
// character (the "capture rig"); rigcast retargets those markers onto that character and onto
// others, and the solved weights are compared with the known ones shape by shape, by ARKit name.
// Shared by bench/bench_transfer.cpp and tests/retarget/transfer_test.cpp.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "rigcast/app/map_init.h"
#include "rigcast/retarget/pipeline.h"
#include "rigcast/retarget/surface_points.h"
#include "rigcast/rig/arkit_names.h"
#include "rigcast/rig/character_io.h"
#include "rigcast/take/take_io.h"

namespace rigcast::transfer {

// A character and the vertices of map init's five landmarks on it (forehead between the brows'
// tops, chin, left and right mouth corner, nose tip).
struct Rig {
  std::string name, file;
  int forehead = -1, chin = -1, mouth_left = -1, mouth_right = -1, nose_tip = -1;
};

// 52 x T ARKit weights in [0, 1], smooth and speech-like: syllables at about 4.5 Hz in phrases
// with pauses open the jaw (the lower lip and the mouth's stretch with it), rounded vowels
// funnel and pucker, bilabials close and press, smiles come and go on both sides a little
// apart, brows rise on stressed words, eyes blink every few seconds, and the jaw and mouth
// drift left or right (never both ways at once). Deterministic for a seed.
inline Eigen::MatrixXd speech_curves(int frames, double rate, unsigned seed = 1) {
  auto id = [](const char* n) { return arkit_match(n).index; };
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(kArkitShapes, frames);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  // A raised-cosine bump of `width` seconds at time c, height h, onto shape s.
  auto bump = [&](int s, double c, double width, double h) {
    const int a = std::max(0, static_cast<int>((c - width) * rate));
    const int b = std::min(frames - 1, static_cast<int>((c + width) * rate) + 1);
    for (int f = a; f <= b; ++f) {
      const double x = (f / rate - c) / width;
      if (std::abs(x) < 1) w(s, f) = std::max(w(s, f), h * 0.5 * (1 + std::cos(M_PI * x)));
    }
  };
  const double seconds = frames / rate;
  double t = 0.3;
  while (t < seconds) {
    const double phrase = 1.5 + 2.0 * u(rng);  // seconds of speech, then a pause
    const double loud = 0.5 + 0.5 * u(rng);
    for (double s = t; s < std::min(t + phrase, seconds); s += 0.18 + 0.08 * u(rng)) {
      const double open = loud * (0.25 + 0.7 * u(rng));
      bump(id("jawOpen"), s, 0.12, open);
      bump(id("mouthLowerDownLeft"), s, 0.11, 0.6 * open);
      bump(id("mouthLowerDownRight"), s, 0.11, 0.55 * open);
      const double kind = u(rng);
      if (kind < 0.2) {  // rounded vowel
        bump(id("mouthFunnel"), s, 0.14, 0.4 + 0.5 * u(rng));
        bump(id("mouthPucker"), s, 0.14, 0.3 + 0.5 * u(rng));
      } else if (kind < 0.35) {  // bilabial
        bump(id("mouthClose"), s - 0.08, 0.07, 0.3 + 0.4 * u(rng));
        bump(id("mouthPressLeft"), s - 0.08, 0.07, 0.3 * u(rng));
        bump(id("mouthPressRight"), s - 0.08, 0.07, 0.3 * u(rng));
      } else if (kind < 0.55) {  // spread vowel
        bump(id("mouthStretchLeft"), s, 0.12, 0.2 + 0.4 * u(rng));
        bump(id("mouthStretchRight"), s, 0.12, 0.2 + 0.4 * u(rng));
        bump(id("mouthUpperUpLeft"), s, 0.12, 0.3 * u(rng));
        bump(id("mouthUpperUpRight"), s, 0.12, 0.3 * u(rng));
      }
    }
    if (u(rng) < 0.7) {  // a stressed word lifts the brows
      const double c = t + phrase * u(rng), h = 0.4 + 0.5 * u(rng);
      bump(id("browInnerUp"), c, 0.35, h);
      bump(id("browOuterUpLeft"), c, 0.35, 0.8 * h);
      bump(id("browOuterUpRight"), c, 0.35, 0.75 * h);
    } else {  // or a frown
      const double c = t + phrase * u(rng), h = 0.3 + 0.5 * u(rng);
      bump(id("browDownLeft"), c, 0.4, h);
      bump(id("browDownRight"), c, 0.4, h);
    }
    if (u(rng) < 0.5) {  // a smile over the phrase
      const double c = t + 0.5 * phrase, h = 0.3 + 0.6 * u(rng);
      bump(id("mouthSmileLeft"), c, 0.5 * phrase, h);
      bump(id("mouthSmileRight"), c + 0.05, 0.5 * phrase, 0.9 * h);
      bump(id("cheekSquintLeft"), c, 0.5 * phrase, 0.5 * h);
      bump(id("cheekSquintRight"), c + 0.05, 0.5 * phrase, 0.45 * h);
    }
    // The jaw and the mouth drift to one side per phrase.
    const bool left = u(rng) < 0.5;
    bump(id(left ? "jawLeft" : "jawRight"), t + 0.5 * phrase, 0.5 * phrase, 0.3 * u(rng));
    bump(id(u(rng) < 0.5 ? "mouthLeft" : "mouthRight"), t + 0.5 * phrase, 0.4 * phrase,
         0.35 * u(rng));
    t += phrase + 0.3 + 0.6 * u(rng);
  }
  for (double b = 1.0 + 2.0 * u(rng); b < seconds; b += 2.5 + 2.5 * u(rng)) {
    bump(id("eyeBlinkLeft"), b, 0.09, 1.0);
    bump(id("eyeBlinkRight"), b, 0.09, 1.0);
  }
  return w;
}

// 52 x T: a range-of-motion session, every ARKit shape raised to 1 and back in turn (`seconds`
// each), as an actor performs one for calibration.
inline Eigen::MatrixXd range_of_motion_curves(double rate, double seconds = 1.0) {
  const int each = static_cast<int>(seconds * rate);
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(kArkitShapes, kArkitShapes * each + 1);
  for (int s = 0; s < kArkitShapes; ++s)
    for (int f = 0; f < each; ++f) w(s, s * each + f) = 0.5 * (1 - std::cos(2 * M_PI * f / each));
  return w;
}

// The bound mesh's weights of a solved clip (K x T, the mesh's targets in order).
inline Eigen::MatrixXd clip_weights(const RetargetRig& rig, const AnimationClip& clip) {
  const CharacterMesh& mesh = rig.character->meshes[rig.binding.mesh];
  for (const auto& ch : clip.weights)
    if (std::find(mesh.nodes.begin(), mesh.nodes.end(), ch.node) != mesh.nodes.end())
      return ch.values;
  return Eigen::MatrixXd::Zero(mesh.targets.size(), clip.frames);
}

// Per target of `mesh`, the truth row it plays (-1: none): its ARKit shape (sides of split
// shapes included), or with `names` its place among them.
inline std::vector<int> truth_rows(const CharacterMesh& mesh,
                                   const std::vector<std::string>& names = {}) {
  std::vector<int> rows;
  for (const auto& t : mesh.targets) {
    if (names.empty()) {
      rows.push_back(arkit_match(t.name).index);
      continue;
    }
    const auto it = std::find(names.begin(), names.end(), t.name);
    rows.push_back(it == names.end() ? -1 : static_cast<int>(it - names.begin()));
  }
  return rows;
}

// 15 x T weights of the Rocketbox visemes (AA_VI_00_Sil ... AA_VI_14_U): speech as a string of
// visemes, each held 0.1-0.2 s with raised-cosine crossfades (coarticulation), in phrases with
// pauses. Deterministic for a seed.
inline std::vector<std::string> rocketbox_visemes() {
  return {"AA_VI_00_Sil", "AA_VI_01_PP", "AA_VI_02_FF", "AA_VI_03_TH", "AA_VI_04_DD",
          "AA_VI_05_KK",  "AA_VI_06_CH", "AA_VI_07_SS", "AA_VI_08_nn", "AA_VI_09_RR",
          "AA_VI_10_aa",  "AA_VI_11_E",  "AA_VI_12_I",  "AA_VI_13_O",  "AA_VI_14_U"};
}
inline Eigen::MatrixXd viseme_curves(int frames, double rate, unsigned seed = 1) {
  Eigen::MatrixXd w = Eigen::MatrixXd::Zero(15, frames);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::uniform_int_distribution<int> pick(1, 14);
  const double seconds = frames / rate;
  for (double t = 0.3; t < seconds;) {
    const double phrase = 1.5 + 2.0 * u(rng);
    for (double s = t; s < std::min(t + phrase, seconds);) {
      const double hold = 0.1 + 0.1 * u(rng), h = 0.5 + 0.5 * u(rng);
      const int v = pick(rng);
      const int a = static_cast<int>((s - 0.06) * rate),
                b = static_cast<int>((s + hold + 0.06) * rate);
      for (int f = std::max(0, a); f <= std::min(frames - 1, b); ++f) {
        const double x = (f / rate - s) / hold;  // 0..1 inside the hold, fading 60 ms either side
        const double edge = x < 0 ? 0.5 * (1 + std::cos(M_PI * std::min(1.0, -x * hold / 0.06)))
                            : x > 1
                                ? 0.5 * (1 + std::cos(M_PI * std::min(1.0, (x - 1) * hold / 0.06)))
                                : 1.0;
        w(v, f) = std::max(w(v, f), h * edge);
      }
      s += hold;
    }
    t += phrase + 0.3 + 0.6 * u(rng);
  }
  return w;
}

struct Score {
  int shapes = 0;             // ARKit shapes compared: the markers see them on both rigs
  double mean_r = 0;          // mean per-shape Pearson r (shapes whose truth varies)
  double mae = 0;             // mean absolute error over those shapes and frames
  double mae_zero = 0;        // what writing 0 everywhere would score
  double jaw_r = NAN;         // jawOpen's r
  double antagonists = 0;     // max over frames of min(w_a, w_b), jawLeft/Right, mouthLeft/Right
  double at_bound_max = 0;    // most weights >= 0.99 in a frame
  double at_bound_mean = 0;   // mean number of weights >= 0.99 per frame
  double compound_share = 0;  // share of the total weight on targets that are not ARKit shapes
  double fit_rmse_mm = 0;
  double solve_seconds = 0;
};

inline double pearson(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd x = a.array() - a.mean(), y = b.array() - b.mean();
  const double d = std::sqrt(x.squaredNorm() * y.squaredNorm());
  return d > 0 ? x.dot(y) / d : NAN;
}

// Largest displacement (mm) any marker point gets from each target at weight 1.
inline Eigen::VectorXd target_reach_mm(const CharacterMesh& mesh, const CorrespondenceMap& map) {
  const Eigen::MatrixXd d = surface_deltas(mesh, map);
  Eigen::VectorXd reach = Eigen::VectorXd::Zero(d.cols());
  for (Eigen::Index k = 0; k < d.cols(); ++k)
    for (Eigen::Index i = 0; i + 2 < d.rows(); i += 3)
      reach[k] = std::max(reach[k], d.block<3, 1>(i, k).norm() * map.mesh_unit_mm);
  return reach;
}

// One source onto one target. `dir` holds the files made on the way (maps, the virtual take).
struct Case {
  Rig source, target;
  std::string neutral_take;  // the actor take whose frame 0 places the source's markers
  std::string dir;
  // A range-of-motion take (range_of_motion_curves) on the source calibrates the target's map
  // (solver.range_takes, range_mode 2); otherwise the map's default (its neutral take, mode 1).
  bool calibrate = false;
  int range_mode = -1;      // >= 0: the target map's solver.range_mode (else map init's default)
  int hold_compounds = -1;  // >= 0: the target map's solver.hold_compounds
  // Non-empty: the truth's rows are these target names (a viseme set, say) instead of the
  // ARKit 52, on the source and when comparing.
  std::vector<std::string> truth_names = {};
  // Semantic transfer: solve on this rig (its map made like the target's) and copy the weights
  // to the target by ARKit name (the map's "reference"); empty name = the target itself.
  Rig reference = {};
};

inline Expected<Score> run(const Case& c, const Eigen::MatrixXd& truth, double rate) {
  namespace fs = std::filesystem;
  fs::create_directories(c.dir);
  auto init = [&](const Rig& r, const std::string& take, const std::string& out) {
    MapInitOptions o;
    o.markers = take;
    o.character = r.file;
    o.landmarks = {{"ForeHead_M", r.forehead},
                   {"Chin", r.chin},
                   {"Mouth_Lend", r.mouth_left},
                   {"Mouth_Rend", r.mouth_right},
                   {"NoseHead", r.nose_tip}};
    o.drop = "Leye_.*|Reye_.*";
    o.stabilize = {"none"};
    o.out = out;
    return map_init(o, nullptr);
  };
  // The source: its map from the actor's neutral frame, then markers driven by the truth.
  const std::string src_map = c.dir + "/" + c.source.name + ".source.map.json";
  RIGCAST_RETURN_IF_ERROR(init(c.source, c.neutral_take, src_map));
  auto src_char = load_character(c.source.file);
  if (!src_char.ok()) return src_char.status();
  auto smap = load_correspondence_map(src_map);
  if (!smap.ok()) return smap.status();
  auto smesh = map_mesh_index(*src_char, *smap);
  if (!smesh.ok()) return smesh.status();
  const CharacterMesh& sm = src_char->meshes[*smesh];
  auto q = surface_points(sm, *smap);
  if (!q.ok()) return q.status();
  const Eigen::MatrixXd d = surface_deltas(sm, *smap);
  const std::vector<int> src_rows = truth_rows(sm, c.truth_names);
  const int t = static_cast<int>(truth.cols());
  const Eigen::Map<const Eigen::VectorXd> q0(q->data(), q->size());
  std::vector<std::string> names;
  for (const auto& m : smap->markers) names.push_back(m.name);
  auto markers = [&](const Eigen::MatrixXd& arkit) {
    Eigen::MatrixXd wk = Eigen::MatrixXd::Zero(d.cols(), arkit.cols());
    for (size_t k = 0; k < src_rows.size(); ++k)
      if (src_rows[k] >= 0) wk.row(k) = arkit.row(src_rows[k]);
    MarkerTake m = make_empty_take(names, static_cast<int>(arkit.cols()));
    m.rate_hz = rate;
    m.positions = ((d * wk).colwise() + q0) * smap->mesh_unit_mm;
    update_validity(m);
    return m;
  };
  MarkerTake take = markers(truth);
  const std::string virtual_take = c.dir + "/" + c.source.name + ".virtual.c3d";
  RIGCAST_RETURN_IF_ERROR(write_take(take, virtual_take));
  const std::string rom_take = c.dir + "/" + c.source.name + ".rom.c3d";
  if (c.calibrate)
    RIGCAST_RETURN_IF_ERROR(write_take(markers(range_of_motion_curves(rate)), rom_take));
  const Eigen::VectorXd src_reach = target_reach_mm(sm, *smap);

  // The target: its map from the virtual take's neutral frame, then the retarget.
  const std::string dst_map = c.dir + "/" + c.source.name + "_to_" + c.target.name + ".map.json";
  RIGCAST_RETURN_IF_ERROR(init(c.target, virtual_take, dst_map));
  auto dst_char = load_character(c.target.file);
  if (!dst_char.ok()) return dst_char.status();
  auto dmap = load_correspondence_map(dst_map);
  if (!dmap.ok()) return dmap.status();
  if (c.range_mode >= 0) dmap->solver.set_number("range_mode", c.range_mode);
  if (c.hold_compounds >= 0) dmap->solver.set_number("hold_compounds", c.hold_compounds);
  if (c.calibrate) {
    dmap->solver.set_names("range_takes", {rom_take});
    dmap->solver.set_number("range_mode", 2);
  }
  if (!c.reference.name.empty()) {
    const std::string ref_map =
        c.dir + "/" + c.source.name + "_to_" + c.reference.name + ".ref.map.json";
    RIGCAST_RETURN_IF_ERROR(init(c.reference, virtual_take, ref_map));
    dmap->reference.character = fs::absolute(c.reference.file).string();
    dmap->reference.map = fs::absolute(ref_map).string();
  }
  auto rig = retarget_rig(std::make_shared<const Character>(std::move(*dst_char)), *dmap, "");
  if (!rig.ok()) return rig.status();
  AnimationClip clip;
  ClipReport rep;
  RIGCAST_RETURN_IF_ERROR(retarget_clip(*rig, take, "transfer", clip, rep));
  const CharacterMesh& dm = rig->character->meshes[rig->binding.mesh];
  const Eigen::MatrixXd w = clip_weights(*rig, clip);
  const std::vector<int> dst_rows = truth_rows(dm, c.truth_names);
  const Eigen::VectorXd dst_reach = target_reach_mm(dm, *rig->map);

  // Compare every ARKit shape both rigs show at the markers (1 mm or more at weight 1).
  Score s;
  s.fit_rmse_mm = rep.fit_rmse_mm;
  s.solve_seconds = rep.solve_seconds;
  double r_sum = 0, abs_sum = 0, zero_sum = 0;
  int r_n = 0, abs_n = 0;
  for (size_t k = 0; k < dst_rows.size(); ++k) {
    const int a = dst_rows[k];
    if (a < 0 || dst_reach[k] < 1.0) continue;
    bool seen = false;
    for (size_t j = 0; j < src_rows.size(); ++j)
      seen = seen || (src_rows[j] == a && src_reach[j] >= 1.0);
    if (!seen) continue;
    ++s.shapes;
    const Eigen::VectorXd g = truth.row(a).transpose(), x = w.row(k).transpose();
    abs_sum += (g - x).cwiseAbs().sum(), zero_sum += g.cwiseAbs().sum(), abs_n += t;
    const double r = pearson(g, x);
    if (std::isfinite(r))
      r_sum += r, ++r_n;
    else if (g.maxCoeff() - g.minCoeff() > 0)
      ++r_n;  // a constant answer to a moving truth: r 0
    if (c.truth_names.empty() && std::string(arkit_name(a)) == "jawOpen")
      s.jaw_r = std::isfinite(r) ? r : 0;
  }
  s.mean_r = r_n ? r_sum / r_n : NAN;
  s.mae = abs_n ? abs_sum / abs_n : NAN;
  s.mae_zero = abs_n ? zero_sum / abs_n : NAN;
  const std::vector<int> dst_arkit = truth_rows(dm);  // antagonists and compounds go by ARKit
  for (const auto& [a, b] : arkit_antagonists())
    for (size_t i = 0; i < dst_rows.size(); ++i)
      for (size_t j = 0; j < dst_rows.size(); ++j)
        if (dst_arkit[i] == a && dst_arkit[j] == b)
          s.antagonists = std::max(s.antagonists, w.row(i).cwiseMin(w.row(j)).maxCoeff());
  double total = 0, compound = 0, bound_sum = 0;
  for (int f = 0; f < t; ++f) {
    int at = 0;
    for (Eigen::Index k = 0; k < w.rows(); ++k) {
      at += w(k, f) >= 0.99;
      total += std::abs(w(k, f));
      if (dst_arkit[k] < 0) compound += std::abs(w(k, f));
    }
    s.at_bound_max = std::max<double>(s.at_bound_max, at);
    bound_sum += at;
  }
  s.at_bound_mean = bound_sum / t;
  s.compound_share = total > 0 ? compound / total : 0;
  return s;
}

}  // namespace rigcast::transfer
