// Every command prints the settings it runs with before it starts, as YAML
// under "# effective <command> config", so that a log says how it was run.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <string>
#include <vector>

#include "commands.h"
#include "run_command.h"
#include "s2d/core/pose.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

// The YAML block after "# effective <what> config", up to the blank line that
// ends it. Fails the test if the output does not start with the header.
YAML::Node EffectiveConfig(const std::string& out, const std::string& what) {
  const std::string header = "# effective " + what + " config\n";
  EXPECT_EQ(out.rfind(header, 0), 0u) << out.substr(0, 200);
  if (out.rfind(header, 0) != 0) return YAML::Node();
  const size_t end = out.find("\n\n", header.size());
  EXPECT_NE(end, std::string::npos) << "no blank line after the block:\n" << out;
  return YAML::Load(out.substr(header.size(), end - header.size()));
}

TEST(EffectiveConfig, EvalPrintsItsRun) {
  const std::string out = testing::RunCommand(
      AddEvalCommand, {"eval", "--method", "nearest,delaunay", "--dataset", "synthetic:800000:2",
                       "--samples", "50,200", "--seed", "11", "--panels", "0"});
  const YAML::Node c = EffectiveConfig(out, "eval");
  ASSERT_TRUE(c.IsMap());
  EXPECT_EQ(c["methods"].as<std::vector<std::string>>(),
            (std::vector<std::string>{"nearest", "delaunay"}));
  EXPECT_EQ(c["dataset"].as<std::string>(), "synthetic:800000:2");
  EXPECT_EQ(c["samples"].as<std::vector<int>>(), (std::vector<int>{50, 200}));
  EXPECT_EQ(c["seed"].as<int>(), 11);
  EXPECT_EQ(c["sampler"]["method"].as<std::string>(), "uniform");
}

TEST(EffectiveConfig, LidarPrintsItsRun) {
  const std::string dir = testing::MakeTempDir();
  const std::string out = testing::RunCommand(
      AddLidarCommand, {"lidar", testing::SharedData("kitti_three"), "-o", dir, "--backend",
                        "nearest", "--max-frames", "1", "--beams", "32"});
  const YAML::Node c = EffectiveConfig(out, "lidar");
  ASSERT_TRUE(c.IsMap());
  EXPECT_EQ(c["kitti_dir"].as<std::string>(), testing::SharedData("kitti_three"));
  EXPECT_EQ(c["keep_beams"].as<int>(), 32);
  EXPECT_EQ(c["backends"].as<std::vector<std::string>>(), (std::vector<std::string>{"nearest"}));
  EXPECT_EQ(c["max_frames"].as<int>(), 1);
}

TEST(EffectiveConfig, InfoPrintsItsRun) {
  const std::string path = testing::SharedData("box_sequence");
  const std::string out = testing::RunCommand(AddInfoCommand, {"info", path, "--samples", "3"});
  const YAML::Node c = EffectiveConfig(out, "info");
  ASSERT_TRUE(c.IsMap());
  EXPECT_EQ(c["path"].as<std::string>(), path);
  EXPECT_EQ(c["samples"].as<int>(), 3);
}

TEST(EffectiveConfig, EvalTrajPrintsItsRun) {
  const std::string dir = testing::MakeTempDir();
  Trajectory t;
  for (int i = 0; i < 5; ++i) {
    t.push_back(
        {0.1 * i, PoseFromTq(Eigen::Vector3d(0.1 * i, 0, 0), Eigen::Quaterniond::Identity())});
  }
  WriteTumTrajectory(dir + "/a.txt", t);
  const std::string out = testing::RunCommand(
      AddEvalTrajCommand, {"evaltraj", dir + "/a.txt", dir + "/a.txt", "--delta", "2"});
  const YAML::Node c = EffectiveConfig(out, "evaltraj");
  ASSERT_TRUE(c.IsMap());
  EXPECT_EQ(c["groundtruth"].as<std::string>(), dir + "/a.txt");
  EXPECT_EQ(c["delta"].as<int>(), 2);
  EXPECT_EQ(c["max_dt"].as<double>(), 0.02);
}

// --init-weights replaces the config's starting model, so that a run of one's
// own can seed a recipe (no config may name a file outside the repository):
// the training then fails on that file, not on the config's.
TEST(TrainCommand, InitWeightsFromTheCommandLineReplaceTheConfigs) {
  const std::string missing = testing::MakeTempDir() + "/no_such_model.s2dm";
  try {
    testing::RunCommand(
        AddTrainCommand,
        {"train", "--config", testing::SourceDir() + "/configs/train_shipped.yaml",
         "--init-weights", missing, "-o", testing::MakeTempDir(), "--max-iterations", "1"});
    ADD_FAILURE() << "training started from a model file that does not exist";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace s2d::app
