// Conformance on real capture data: the two AnimFace takes (one actor, two sessions) as two
// speakers, eye markers dropped, stabilised on forehead + nose bridge.
#include <gtest/gtest.h>

#include <cmath>

#include "rigcast/pca/evaluation.h"
#include "rigcast/pca/marker_selection.h"
#include "rigcast/take/stabilize.h"
#include "rigcast/take/take_io.h"
#include "test_util.h"

namespace rigcast {
namespace {

MarkerTake read_for_test(const std::string& path) {
  auto take = read_take(path);
  EXPECT_TRUE(take.ok()) << take.status().message();
  return take.ok() ? std::move(take).value() : MarkerTake{};
}

TEST(AnimFaceConformance, SelfBeatsAllBeatsHeldOut) {
  RIGCAST_REQUIRE_SHARED_DATA();
  const std::string dir = shared + "/mocap/animface/";
  std::vector<Speaker> speakers = {{"cheeks", {read_for_test(dir + "CheeksMoCap.trc")}},
                                   {"eyebrows", {read_for_test(dir + "EyebrowsMoCap.trc")}}};
  ASSERT_EQ(speakers[0].takes[0].marker_count(), 41);
  ASSERT_EQ(speakers[0].takes[0].frame_count(), 1499);
  ASSERT_EQ(speakers[1].takes[0].frame_count(), 902);

  StabilizeSettings stab{{"ForeHead_M", "ForeHead_L", "ForeHead_R", "NoseTop"}, {}};
  auto reports = stabilize_speakers(speakers, stab);
  ASSERT_TRUE(reports.ok()) << reports.status().message();
  for (const StabilizeReport& r : *reports) {
    EXPECT_TRUE(r.excluded_frames.empty());
    // Forehead skin moves with the brows, and the second session's head shape is fitted onto
    // the first session's reference: 0.74 mm and 2.24 mm RMS.
    EXPECT_LT(r.residual_rms_mm, 3.0);
    std::cout << "stabilisation residual RMS " << r.residual_rms_mm << " mm, max "
              << r.residual_max_mm << " mm\n";
  }
  ASSERT_TRUE(select_markers(speakers, {{}, "Leye_.*|Reye_.*"}).ok());
  ASSERT_EQ(speakers[0].takes[0].marker_count(), 33);
  ASSERT_EQ(speakers[1].takes[0].marker_count(), 33);

  auto eval = pca_evaluation(speakers);
  ASSERT_TRUE(eval.ok()) << eval.status().message();
  const int d = eval->dimension;
  ASSERT_EQ(d, 99);
  ASSERT_EQ(eval->rmse.size(), 6u * d);
  for (int t = 0; t < 2; ++t) {
    const RmseRow* self = &eval->rmse[(3 * t + 0) * d];
    const RmseRow* all = &eval->rmse[(3 * t + 1) * d];
    const RmseRow* held = &eval->rmse[(3 * t + 2) * d];
    EXPECT_EQ(self->method, 1);
    EXPECT_EQ(held->method, 3);
    // The stable markers are part of the data, and a least-squares rigid fit puts 6 exact
    // linear constraints on them (their centroid is the reference's, and the antisymmetric part
    // of their cross-covariance with the reference is 0). Every stabilised frame therefore
    // lies in a (d - 6)-dimensional affine subspace shared by all takes, and RMSE(k) = 0 for
    // k >= d - 6 under every method (up to the scatter formula's rounding floor, ~1e-9 mm).
    for (int k = 1; k < d - 6; ++k) {
      EXPECT_LT(self[k - 1].rmse_mm, all[k - 1].rmse_mm) << self[k - 1].label << " k=" << k;
      EXPECT_LT(all[k - 1].rmse_mm, held[k - 1].rmse_mm) << all[k - 1].label << " k=" << k;
    }
    EXPECT_GT(self[d - 8].rmse_mm, 1e-4);  // k = d - 7: still real motion
    for (int k = d - 6; k <= d; ++k) {
      EXPECT_LT(self[k - 1].rmse_mm, 1e-6) << k;
      EXPECT_LT(all[k - 1].rmse_mm, 1e-6) << k;
      EXPECT_LT(held[k - 1].rmse_mm, 1e-6) << k;
    }
    EXPECT_EQ(self[d - 1].rmse_mm, 0.0);
    EXPECT_EQ(held[d - 1].rmse_mm, 0.0);
    for (int m = 0; m < 3; ++m) {
      const RmseRow* row = &eval->rmse[(3 * t + m) * d];
      std::cout << row->label << ": k=1 " << row[0].rmse_mm << ", k=6 " << row[5].rmse_mm
                << ", k=33 " << row[32].rmse_mm << ", k=92 " << row[91].rmse_mm << ", k=93 "
                << row[92].rmse_mm << " mm\n";
    }
  }
  // Per marker at k = 6: the mouth region errs most, the stable markers least.
  double mouth = 0, forehead = 0;
  for (const MarkerRmseRow& r : eval->per_marker) {
    if (r.method != 3) continue;
    if (r.marker.rfind("Mouth_", 0) == 0) mouth = std::max(mouth, r.rmse_mm);
    if (r.marker == "ForeHead_M") forehead = r.rmse_mm;
  }
  EXPECT_GT(mouth, forehead);
  std::cout << "held-out k=6: worst mouth marker " << mouth << " mm, ForeHead_M " << forehead
            << " mm\nbins cheeks.eyebrows:";
  for (const KBinRow& b : eval->bins)
    if (b.label == "cheeks.eyebrows") std::cout << " " << b.range.first << "-" << b.range.last;
  std::cout << "\n";
}

}  // namespace
}  // namespace rigcast
