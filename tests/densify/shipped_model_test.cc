// The README's headline claim about the shipped model, on fixed data with the
// fixed sampling seed of `s2d eval`: at 200 samples it beats the best classical
// fill on the synthetic hold-out and on real NYU frames, a room it never saw.
// The bounds sit between the measured values (README, "Depth completion") and
// the claim, so a model or fill change that breaks the claim fails here, and so
// does one that moves the published numbers by more than a few per cent.
#include <gtest/gtest.h>

#include <string>

#include "s2d/densify/evaluation.h"
#include "testing/testing.h"

namespace s2d {
namespace {

struct Result {
  double cnn_rmse = 0;
  double best_fill_rmse = 0;
  std::string best_fill;
  double ratio = 0;  // cnn / best fill, on the same frames and samples
};

Result EvaluateShippedModel(const std::string& dataset) {
  EvalOptions options;
  options.methods = {"model:" + testing::SourceDir() + "/models/s2d_rgbd_r18_upproj_synth.s2dm",
                     "nearest", "delaunay", "ipbasic", "bilateral"};
  options.dataset = dataset;
  options.samples = {200};
  options.num_panels = 0;
  options.quiet = true;
  const EvalReport report = RunEvaluation(options);
  Result r;
  for (const EvalRow& row : report.rows) {
    if (row.method.find("s2d_rgbd_r18_upproj_synth") == std::string::npos) continue;
    r.cnn_rmse = row.metrics.rmse;
    r.best_fill = row.baseline;
    r.ratio = row.ratio_to_baseline;
  }
  for (const EvalRow& row : report.rows) {
    if (row.method == r.best_fill) r.best_fill_rmse = row.metrics.rmse;
  }
  return r;
}

// README: 0.175 m against 0.219 m for the bilateral fill, 0.80x, on the 48
// views of rooms 800000..800005.
TEST(ShippedModel, BeatsTheBestFillOnTheSyntheticHoldOut) {
  const Result r = EvaluateShippedModel("synthetic:800000:48");
  EXPECT_EQ(r.best_fill, "bilateral");
  EXPECT_NEAR(r.cnn_rmse, 0.175, 0.005);
  EXPECT_NEAR(r.best_fill_rmse, 0.219, 0.005);
  EXPECT_LT(r.ratio, 0.82);  // the claim is < 1; the README says 0.80
}

// README: 0.540 m against 0.602 m for the bilateral fill, 0.90x, on the five
// real NYU Depth v2 frames of the sample data.
TEST(ShippedModel, BeatsTheBestFillOnRealNyuFrames) {
  const Result r = EvaluateShippedModel(testing::SharedData("nyu_five"));
  EXPECT_EQ(r.best_fill, "bilateral");
  EXPECT_NEAR(r.cnn_rmse, 0.540, 0.01);
  EXPECT_NEAR(r.best_fill_rmse, 0.602, 0.01);
  EXPECT_LT(r.ratio, 0.93);  // the claim is < 1; the README says 0.90
}

}  // namespace
}  // namespace s2d
