#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "commands.h"
#include "run_command.h"
#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

void RunCli(const std::vector<std::string>& args) { testing::RunCommand(AddLidarCommand, args); }

// Real KITTI frames: a 16-beam input densified by Delaunay interpolation must
// predict the 48 held-out beams well (a wrong projection, beam split or metric
// would push RMSE far up and delta1 far down).
TEST(LidarCommand, DelaunayPredictsHeldOutBeamsOnKitti) {
  const std::string out = testing::MakeTempDir();
  RunCli({"lidar", testing::SharedData("kitti_three"), "-o", out, "--backend", "delaunay",
          "--max-frames", "2"});
  std::istringstream csv(ReadTextFile(out + "/lidar_metrics.csv"));
  std::string header, row;
  std::getline(csv, header);
  std::getline(csv, row);
  ASSERT_EQ(row.rfind("delaunay,", 0), 0u) << row;
  std::vector<double> v;
  std::stringstream fields(row.substr(row.find(',') + 1));
  for (std::string f; std::getline(fields, f, ',');) v.push_back(std::stod(f));
  ASSERT_GE(v.size(), 4u);
  const double rmse = v[0], rel = v[2], delta1 = v[3];
  EXPECT_GT(rmse, 0.1);  // held-out beams are never the input: a perfect score means a leak
  EXPECT_LT(rmse, 5.0);
  EXPECT_LT(rel, 0.1);
  EXPECT_GT(delta1, 0.9);
  EXPECT_TRUE(FileExists(out + "/000000_panel.png"));
}

TEST(LidarCommand, MissingFolderNamesIt) {
  try {
    RunCli({"lidar", "/nonexistent/kitti", "-o", testing::MakeTempDir()});
    FAIL() << "no exception";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/kitti"), std::string::npos) << e.what();
  }
}

TEST(LidarCommand, RejectsBeamCountThatDoesNotDivide64) {
  EXPECT_THROW(RunCli({"lidar", testing::SharedData("kitti_three"), "--beams", "10"}), Error);
}

}  // namespace
}  // namespace s2d::app
