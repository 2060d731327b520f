// Scripts that drive the built `s2d` command (scripts/*.py), run as a user would.
#include <gtest/gtest.h>

#include <string>

#include "s2d/core/file_util.h"
#include "testing/testing.h"

namespace s2d {
namespace {

// Two RANSAC seeds on box_sequence: one row per min_confidence, each with the
// median and range over the seeds and both seeds' own numbers, which are
// those of the seed's own report; summary.md holds the same table.
TEST(EvalmapSeeds, TablesEveryRowOverTheSeeds) {
  const std::string out_dir = testing::MakeTempDir() + "/seeds";
  std::string out;
  const int status = testing::RunShell(
      "/usr/bin/python3 " + testing::SourceDir() + "/scripts/evalmap_seeds.py " +
          testing::SharedData("box_sequence") + " --seeds 0,1 --s2d " S2D_COMMAND " -o " + out_dir +
          " -- --backends delaunay --min-confidence 0,0.2",
      &out);
  ASSERT_EQ(status, 0) << out;
  EXPECT_NE(out.find("| vo | vo | 0 | delaunay | "), std::string::npos) << out;
  EXPECT_NE(out.find("| vo | vo | 0.2 | delaunay | "), std::string::npos) << out;
  EXPECT_NE(out.find("VO ATE (Sim(3), RMSE, m) over the seeds:"), std::string::npos) << out;
  EXPECT_NE(ReadTextFile(out_dir + "/summary.md").find("| vo | vo | 0.2 | delaunay | "),
            std::string::npos);
  // Seed 1's own report row carries the median the table lists for it.
  const std::string report = ReadTextFile(out_dir + "/seed1/report.md");
  const size_t row = report.find("| vo | vo | 0 | delaunay | ");
  ASSERT_NE(row, std::string::npos) << report;
  const std::string seed1_median = report.substr(report.find("| 0.0", row) + 2, 6);
  const size_t table_row = out.find("| vo | vo | 0 | delaunay | ");
  const std::string table_line = out.substr(table_row, out.find('\n', table_row) - table_row);
  EXPECT_NE(table_line.find("/ " + seed1_median + " ("), std::string::npos)
      << table_line << " vs seed 1's " << seed1_median;
}

TEST(EvalmapSeeds, BadSeedsAndAFailingRunAreErrors) {
  const std::string script =
      "/usr/bin/python3 " + testing::SourceDir() + "/scripts/evalmap_seeds.py ";
  std::string out;
  EXPECT_NE(testing::RunShell(script + "x --seeds 0,a", &out), 0);
  EXPECT_NE(out.find("--seeds 0,a: not a comma-separated list of integers"), std::string::npos)
      << out;
  const std::string out_dir = testing::MakeTempDir() + "/fails";
  EXPECT_NE(
      testing::RunShell(
          script + "/nonexistent/sequence --seeds 3 --s2d " S2D_COMMAND " -o " + out_dir, &out),
      0);
  EXPECT_NE(out.find("seed 3: s2d evalmap failed"), std::string::npos) << out;
  EXPECT_NE(out.find(out_dir + "/seed3.log"), std::string::npos) << out;
}

}  // namespace
}  // namespace s2d
