#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "commands.h"
#include "run_command.h"
#include "s2d/core/error.h"
#include "s2d/core/pose.h"
#include "s2d/densify/model_file.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

std::string RunInfo(const std::string& path) {
  return testing::RunCommand(AddInfoCommand, {"info", path});
}

struct InfoCase {
  const char* folder;
  const char* format;
  const char* frames;
};

// `s2d info` reads every folder in ../shared/data, with the format and
// frame count the data README states.
TEST(InfoCommand, ReadsEverySharedDataFolder) {
  const InfoCase cases[] = {{"box_sequence", "format:        frame", "frames:        50"},
                            {"nyu_five", "color_depth", "frames:        5"},
                            {"iclnuim_five", "color_depth", "frames:        5"},
                            {"nyu_h5", "nyu_h5", "frames:        5"},
                            {"single_frames", "images", "frames:        3"},
                            {"kitti_three", "kitti", "frames:        3"}};
  for (const InfoCase& c : cases) {
    SCOPED_TRACE(c.folder);
    const std::string out = RunInfo(testing::SharedData(c.folder));
    EXPECT_NE(out.find(c.format), std::string::npos) << out;
    EXPECT_NE(out.find(c.frames), std::string::npos) << out;
    EXPECT_NE(out.find("intrinsics:"), std::string::npos) << out;
  }
}

TEST(InfoCommand, UnknownFolderIsAClearError) {
  const std::string dir = testing::MakeTempDir();
  try {
    RunInfo(dir);
    FAIL() << "no exception for an empty folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir), std::string::npos) << e.what();
  }
}

// --camera values that would give an empty map or NaN everywhere are errors
// naming the flag; before, `--camera nan,nan,1,1` was accepted with exit 0.
TEST(InfoCommand, ImpossibleCameraIsAnError) {
  for (const char* camera : {"nan,nan,1,1", "-500,500,320,240", "1e-30,1e-30,320,240",
                             "500,500,1e30,240"}) {
    try {
      testing::RunCommand(AddInfoCommand,
                          {"info", testing::SharedData("nyu_five"), "--camera", camera});
      ADD_FAILURE() << "no error for --camera " << camera;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("intrinsics"), std::string::npos) << e.what();
    }
  }
}

// A camera with lens distortion is given as OpenCV's coefficients after the
// four intrinsics; a count that fits neither form, or a NaN coefficient, is an error.
TEST(InfoCommand, CameraFlagTakesOpenCvDistortion) {
  const PinholeCamera five = ParseCamera("585,585,320,240,0.1,-0.2,0.001,0.002,0.3");
  EXPECT_DOUBLE_EQ(five.distortion().k1, 0.1);
  EXPECT_DOUBLE_EQ(five.distortion().k2, -0.2);
  EXPECT_DOUBLE_EQ(five.distortion().p1, 0.001);
  EXPECT_DOUBLE_EQ(five.distortion().p2, 0.002);
  EXPECT_DOUBLE_EQ(five.distortion().k3, 0.3);
  const PinholeCamera four = ParseCamera("585,585,320,240,0.1,-0.2,0,0");
  EXPECT_DOUBLE_EQ(four.distortion().k2, -0.2);
  EXPECT_DOUBLE_EQ(four.distortion().k3, 0);
  EXPECT_FALSE(ParseCamera("585,585,320,240").HasDistortion());
  for (const char* bad : {"585,585,320,240,0.1", "585,585,320,240,nan,0,0,0"}) {
    EXPECT_THROW(ParseCamera(bad), Error) << bad;
  }
}

// --register-depth: the depth camera's fx,fy,cx,cy, then where the colour
// camera sits in its frame; anything else is an error naming the option,
// in evalmap and eval too (before any work).
TEST(InfoCommand, RegisterDepthTakesIntrinsicsThenTheColourCamerasPosition) {
  const DepthRegistration r = ParseDepthRegistration("585,580,320,240,0.03,-0.01,0.002");
  EXPECT_DOUBLE_EQ(r.depth_camera.fx(), 585);
  EXPECT_DOUBLE_EQ(r.depth_camera.fy(), 580);
  EXPECT_TRUE(r.depth_from_colour.linear().isIdentity());
  EXPECT_TRUE(r.depth_from_colour.translation().isApprox(Eigen::Vector3d(0.03, -0.01, 0.002)));
  for (const char* bad : {"585,585,320,240", "585,585,320,240,0.03,0,nan", "0,585,320,240,0,0,0"}) {
    EXPECT_THROW(ParseDepthRegistration(bad), Error) << bad;
  }
  const std::string out = testing::MakeTempDir() + "/out";
  const std::vector<std::vector<std::string>> command_lines = {
      {"evalmap", "--register-depth", "585,585,320,240", "-o", out},
      {"eval", "--method", "delaunay", "--dataset", testing::SharedData("nyu_five"),
       "--register-depth", "585,585,320,240", "-o", out}};
  for (const auto& args : command_lines) {
    try {
      testing::RunCommand(args[0] == "eval" ? AddEvalCommand : AddEvalmapCommand, args);
      ADD_FAILURE() << "no error from " << args[0];
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("--register-depth '585,585,320,240'"), std::string::npos)
          << e.what();
    }
  }
}

// `--samples 12abc` ran as 12 and `-5` went on to the sampler.
TEST(EvalCommand, SampleCountsMustBeWholeNonNegativeNumbers) {
  for (const char* item : {"12abc", "-5", "x"}) {
    try {
      testing::RunCommand(AddEvalCommand, {"eval", "--method", "delaunay", "--dataset",
                                           testing::SharedData("nyu_five"), "--samples",
                                           std::string("0,") + item, "-o",
                                           testing::MakeTempDir()});
      ADD_FAILURE() << "no error for --samples 0," << item;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("--samples: '") + item + "'"),
                std::string::npos)
          << e.what();
    }
  }
}

// The perturbation applies to ground-truth samples only: asked for with the
// VO's landmarks, it is an error before any work, not a silent no-op.
TEST(EvalmapCommand, LandmarkNoiseNeedsGroundTruthSamples) {
  try {
    testing::RunCommand(AddEvalmapCommand, {"evalmap", "--landmark-noise", "0.02", "-o",
                                            testing::MakeTempDir() + "/out"});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("evalmap --landmarks gt) or evalmap --causes"),
              std::string::npos)
        << e.what();
  }
}

// A model file: its architecture, input, size and notes; a corrupt one names the file.
TEST(InfoCommand, DescribesAModelFile) {
  const std::string dir = testing::MakeTempDir();
  ModelFile file;
  file.spec.depth_prefill = "bilateral+delaunay";
  file.spec.predict_residual = true;
  file.notes = "trained by a test\nsecond line";
  file.tensors.push_back({"conv1.weight", {64, 5, 7, 7}, std::vector<float>(64 * 5 * 7 * 7, 0.5f)});
  WriteModelFile(dir + "/m.s2dm", file, true);
  const std::string out = RunInfo(dir + "/m.s2dm");
  EXPECT_NE(out.find("s2d model file, version 2 (CRC-32 checksum verified)"), std::string::npos) << out;
  EXPECT_NE(out.find("depth_prefill=bilateral+delaunay, residual"), std::string::npos) << out;
  EXPECT_NE(out.find("5 channels, 304x228"), std::string::npos) << out;
  EXPECT_NE(out.find("1 tensors, 0.02 M values"), std::string::npos) << out;
  EXPECT_NE(out.find("  second line"), std::string::npos) << out;
  // Told by its content: the older name .s2d, or any other, is described too.
  for (const char* name : {"/m.s2d", "/weights.bin"}) {
    std::filesystem::copy_file(dir + "/m.s2dm", dir + name);
    EXPECT_NE(RunInfo(dir + name).find("s2d model file, version 2"), std::string::npos) << name;
  }
  // Named .s2dm but not one, or cut short: an error naming the file.
  struct BadFile {
    const char *name, *bytes, *error;
  };
  for (const BadFile& bad : {BadFile{"/no_magic.s2dm", "PK\x03\x04 zip", ": not an s2d model file"},
                             BadFile{"/cut.s2dm", "S2DMODEL", ": "}}) {
    std::ofstream(dir + bad.name, std::ios::binary) << bad.bytes;
    try {
      RunInfo(dir + bad.name);
      ADD_FAILURE() << "no exception for " << bad.name;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(dir + bad.name + bad.error), std::string::npos)
          << e.what();
    }
  }
}

}  // namespace
}  // namespace s2d::app

namespace s2d::app {
namespace {

// `s2d evaltraj` end to end: an estimate that is the ground truth scaled by 2
// aligns back exactly with Sim(3) (scale 0.5) but not with SE(3).
TEST(EvalTrajCommand, ScaledEstimateAlignsWithSim3Only) {
  const std::string dir = testing::MakeTempDir();
  Trajectory gt, est;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d t(std::cos(0.3 * i), std::sin(0.3 * i), 0.05 * i);
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()));
    gt.push_back({1.0 + 0.1 * i, PoseFromTq(t, q)});
    est.push_back({1.0 + 0.1 * i + 0.005, PoseFromTq(2.0 * t, q)});
  }
  WriteTumTrajectory(dir + "/gt.txt", gt);
  WriteTumTrajectory(dir + "/est.txt", est);
  const std::string out =
      testing::RunCommand(AddEvalTrajCommand, {"evaltraj", dir + "/gt.txt", dir + "/est.txt"});
  EXPECT_NE(out.find("matched poses:   20"), std::string::npos) << out;
  EXPECT_NE(out.find("ATE Sim(3):      0.0000 m RMSE (scale est->gt 0.5000)"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("ATE SE(3):       0.0000"), std::string::npos) << out;
}

// --gt-camera-offset: an estimate of a camera 2.5 cm beside the ground truth's
// one, on a rig that turns, matches exactly only once the ground truth is
// moved there; the per-window scales show the difference as drift.
TEST(EvalTrajCommand, CameraOffsetMovesTheGroundTruthToTheEstimatesCamera) {
  const std::string dir = testing::MakeTempDir();
  Trajectory gt;
  for (int i = 0; i < 300; ++i) {
    const double turn = i < 100 ? 0 : i < 200 ? 0.015 * (i - 100) : 1.5;
    const Eigen::Quaterniond q(Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitY()));
    gt.push_back({i / 30.0, PoseFromTq(Eigen::Vector3d(0.003 * i, 0, 0), q)});
  }
  const Eigen::Vector3d offset(-0.025, 0, 0);
  WriteTumTrajectory(dir + "/gt.txt", gt);
  WriteTumTrajectory(dir + "/est.txt", OffsetCameraTrajectory(gt, offset));
  const std::string plain =
      testing::RunCommand(AddEvalTrajCommand, {"evaltraj", dir + "/gt.txt", dir + "/est.txt"});
  EXPECT_NE(plain.find("Sim(3) scale per 100 ground-truth frames:"), std::string::npos) << plain;
  EXPECT_EQ(plain.find("scale drift 0.00 %"), std::string::npos) << plain;
  const std::string moved = testing::RunCommand(
      AddEvalTrajCommand,
      {"evaltraj", dir + "/gt.txt", dir + "/est.txt", "--gt-camera-offset", "-0.025,0,0"});
  EXPECT_NE(moved.find("ATE SE(3):       0.0000 m"), std::string::npos) << moved;
  EXPECT_NE(moved.find("1.000 1.000 1.000 -> scale drift 0.00 %"), std::string::npos) << moved;
  try {
    testing::RunCommand(AddEvalTrajCommand, {"evaltraj", dir + "/gt.txt", dir + "/est.txt",
                                             "--gt-camera-offset", "0.02,0"});
    ADD_FAILURE() << "two numbers accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--gt-camera-offset '0.02,0': expected three"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace s2d::app
