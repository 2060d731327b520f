// `s2d vo -o`: its files (trajectory, keyframes, landmarks, and the sequence's
// poses where it has them) are one unit (RunOutputs), replacing an earlier
// run's and removing a killed run's leftovers.
#include <sys/wait.h>
#include <unistd.h>

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "commands.h"
#include "run_command.h"
#include "s2d/core/file_util.h"
#include "s2d/core/pose.h"
#include "testing/testing.h"

namespace s2d::app {
namespace {

TEST(VoCommand, OutputsReplaceTheEarlierRunAsOneUnit) {
  const std::string dir = testing::MakeTempDir() + "/vo";
  MakeDirectories(dir);
  // An earlier run's manifest naming a file this run does not write, and a
  // temporary file and staging folder of a writer that no longer runs.
  AtomicWriteText(dir + "/manifest.txt", "# earlier\ntrajectory.txt\nold_extra.ply\n");
  AtomicWriteText(dir + "/old_extra.ply", "stale");
  AtomicWriteText(dir + "/trajectory.txt", "stale");
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  AtomicWriteText(dir + "/landmarks.tmp" + std::to_string(child) + "_0.ply", "");
  MakeDirectories(dir + "/.manifest.tmp" + std::to_string(child) + "_1");
  const std::string out = testing::RunCommand(
      AddVoCommand, {"vo", testing::SharedData("box_sequence"), "--max-frames", "20", "-o", dir});
  EXPECT_NE(out.find("wrote " + dir), std::string::npos) << out;
  // box_sequence has poses: groundtruth.txt, for s2d evaltraj.
  EXPECT_EQ(ListDirectory(dir),
            (std::vector<std::string>{"groundtruth.txt", "keyframes.txt", "landmarks.ply",
                                      "manifest.txt", "trajectory.txt"}));
  EXPECT_EQ(ReadTumTrajectory(dir + "/groundtruth.txt").size(), 20u);
  EXPECT_NE(ReadTextFile(dir + "/trajectory.txt"), "stale");
  EXPECT_NE(ReadTextFile(dir + "/manifest.txt")
                .find("\ngroundtruth.txt\nkeyframes.txt\nlandmarks.ply\ntrajectory.txt\n"),
            std::string::npos);
}

}  // namespace
}  // namespace s2d::app
