#include <algorithm>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <sys/wait.h>
#include <unistd.h>

#include "commands.h"
#include "run_command.h"
#include "model_path.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "s2d/core/image_io.h"
#include "s2d/core/metrics.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

// `s2d densify <args>`; returns its stdout.
std::string RunCli(std::vector<std::string> args) {
  args.insert(args.begin(), "densify");
  return testing::RunCommand(AddDensifyCommand, args);
}

struct DensifyRun {
  std::string stdout_text;
  cv::Mat depth;    // metres, from the written 16-bit PNG
  cv::Mat trusted;  // from out_trusted.png
};

// Densifies NYU frame 1 from 200 samples of its own depth (same seed for every
// backend, so that they see the same samples).
DensifyRun DensifyNyuFrame(const std::string& out_dir, std::vector<std::string> extra_args) {
  const std::string out = out_dir + "/dense.png";
  std::vector<std::string> args = {"--rgb", testing::SharedData("nyu_five/color/1.png"),
                                   "--depth", testing::SharedData("nyu_five/depth/1.pgm"),
                                   "--samples", "200", "--seed", "3", "-o", out};
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  DensifyRun run;
  run.stdout_text = RunCli(args);
  run.depth = ReadDepth16(out, 1000);
  run.trusted = cv::imread(out_dir + "/dense_trusted.png", cv::IMREAD_GRAYSCALE);
  EXPECT_TRUE(FileExists(out_dir + "/dense_preview.png"));
  EXPECT_TRUE(FileExists(out_dir + "/dense_sparse.png"));
  return run;
}

// With no --backend and no --model, `s2d densify` runs the shipped CNN (the
// options' default backend): the effective config names the shipped model, and
// on one real NYU frame it beats the Delaunay fill inside the samples' hull, a
// check that the command wires the model up. The claim against the best fill
// over all of nyu_five is tests/densify/shipped_model_test.cc's.
TEST(DensifyCommand, DefaultsToTheShippedModel) {
  const cv::Mat gt = ReadDepth16(testing::SharedData("nyu_five/depth/1.pgm"), 1000);
  const DensifyRun cnn = DensifyNyuFrame(testing::MakeTempDir(), {});
  const DensifyRun delaunay = DensifyNyuFrame(testing::MakeTempDir(), {"--backend", "delaunay"});
  // The effective config names the file it loaded (relative when run in the
  // source tree, absolute from anywhere else).
  const std::string key = "model_path: ";
  const size_t at = cnn.stdout_text.find(key);
  ASSERT_NE(at, std::string::npos) << cnn.stdout_text;
  const size_t end = cnn.stdout_text.find('\n', at);
  const std::string used = cnn.stdout_text.substr(at + key.size(), end - at - key.size());
  EXPECT_TRUE(std::filesystem::equivalent(used, JoinPath(testing::SourceDir(), kShippedModel)))
      << used;
  ASSERT_EQ(cnn.depth.size(), gt.size());
  ASSERT_EQ(cnn.trusted.size(), gt.size());
  // Same samples, so the same trusted region.
  EXPECT_EQ(cv::countNonZero(cnn.trusted != delaunay.trusted), 0);
  const DepthMetrics m_cnn = ComputeDepthMetrics(cnn.depth, gt, cnn.trusted);
  const DepthMetrics m_delaunay = ComputeDepthMetrics(delaunay.depth, gt, delaunay.trusted);
  EXPECT_GT(m_cnn.valid_pixels, gt.total() / 3);
  EXPECT_LT(m_cnn.rmse, m_delaunay.rmse) << "cnn " << m_cnn.rmse << " delaunay " << m_delaunay.rmse;
  EXPECT_GT(m_cnn.delta1, 0.8);
}

TEST(DensifyCommand, ARunReplacesTheFilesOfTheEarlierRunAsOneUnit) {
  const std::string dir = testing::MakeTempDir();
  // Run 1 samples the depth and writes dense_sparse.png beside dense.png.
  DensifyNyuFrame(dir, {"--backend", "delaunay"});
  // Run 2 repeats from that file: it is this run's input, so it stays.
  const std::string rgb = testing::SharedData("nyu_five/color/1.png");
  RunCli({"--rgb", rgb, "--sparse", dir + "/dense_sparse.png", "--backend", "nearest", "-o",
          dir + "/dense.png"});
  EXPECT_TRUE(FileExists(dir + "/dense_sparse.png"));
  // Run 3 reads its samples from elsewhere and writes no dense_sparse.png: the
  // one of run 1 would be a stale file beside run 3's depth, so it goes. A
  // temporary file of a killed writer goes too.
  const std::string other = testing::MakeTempDir() + "/samples.png";
  std::filesystem::copy_file(dir + "/dense_sparse.png", other);
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  const std::string leftover = dir + "/dense.tmp" + std::to_string(child) + "_0.png";
  AtomicWriteText(leftover, "");
  RunCli({"--rgb", rgb, "--sparse", other, "--backend", "nearest", "-o", dir + "/dense.png"});
  EXPECT_EQ(ListDirectory(dir),
            (std::vector<std::string>{"dense.png", "dense_preview.png", "dense_trusted.png"}));
}

TEST(DensifyCommand, SparseImageOfAnotherSizeNamesTheFile) {
  const std::string dir = testing::MakeTempDir();
  const std::string sparse = dir + "/small_sparse.png";
  WriteDepth16(sparse, cv::Mat(10, 10, CV_32F, cv::Scalar(1.0f)), 1000);
  try {
    RunCli({"--rgb", testing::SharedData("nyu_five/color/1.png"), "--sparse", sparse,
            "--backend", "delaunay", "-o", dir + "/dense.png"});
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(sparse), std::string::npos) << e.what();
  }
  EXPECT_FALSE(FileExists(dir + "/dense.png"));
}

TEST(DensifyCommand, MissingModelFileNamesIt) {
  const std::string dir = testing::MakeTempDir();
  try {
    DensifyNyuFrame(dir, {"--model", dir + "/no_such_model.s2dm"});
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/no_such_model.s2dm"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(FileExists(dir + "/dense.png"));
}

std::string RunError(const std::vector<std::string>& args) {
  try {
    RunCli(args);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

std::string DensifyError(std::vector<std::string> extra) {
  std::vector<std::string> args = {"--rgb", testing::SharedData("nyu_five/color/1.png"), "--depth",
                                   testing::SharedData("nyu_five/depth/1.pgm")};
  if (std::find(extra.begin(), extra.end(), "--backend") == extra.end()) {
    extra.insert(extra.end(), {"--backend", "nearest"});
  }
  args.insert(args.end(), extra.begin(), extra.end());
  try {
    RunCli(args);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

// Bad flags and output paths fail before any work, naming the flag or path;
// before, each of these ran and exited 0 (or failed only after the work).
TEST(DensifyCommand, BadFlagsAndOutputPathsAreErrorsBeforeWork) {
  const std::string dir = testing::MakeTempDir();
  const std::string out = dir + "/dense.png";
  auto expect = [](const std::string& e, const std::string& part) {
    EXPECT_NE(e.find(part), std::string::npos) << e;
  };
  expect(DensifyError({"-o", dir}), dir + ": -o names a folder");
  expect(DensifyError({"-o", dir + "/missing/dense.png"}), "does not exist");
  expect(DensifyError({"-o", dir + "/dense.exr"}), "must be a .png");
  for (const char* scale : {"0", "-1", "nan", "inf"}) {
    expect(DensifyError({"--depth-scale", scale, "-o", out}), "--depth-scale");
  }
  expect(DensifyError({"--samples", "0", "-o", out}), "--samples 0");
  for (const char* d : {"-1", "nan"}) {
    expect(DensifyError({"--max-distance-px", d, "-o", out}), "--max-distance-px");
  }
  expect(DensifyError({"--threads", "0", "-o", out}), "--threads 0");
  // A frame outside the limits (1x480) fails where it is read, before any output.
  const std::string narrow = testing::MakeTempDir() + "/narrow.png";
  cv::imwrite(narrow, cv::Mat(480, 1, CV_16U, cv::Scalar(1000)));
  expect(RunError({"--depth", narrow, "--backend", "nearest", "-o", out}), "aspect ratio 480");
  // A bad model fails before the sampled input is written beside -o.
  const std::string not_a_model = testing::MakeTempDir() + "/m.s2dm";
  AtomicWriteText(not_a_model, "not a model");
  expect(DensifyError({"--backend", "cnn", "--model", not_a_model, "-o", out}), not_a_model);
  EXPECT_TRUE(ListDirectory(dir).empty());  // nothing written by any of them
}

}  // namespace
}  // namespace s2d::app
