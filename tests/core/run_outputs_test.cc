// RunOutputs: a run's files land in their folder as one unit. A stale file of
// an earlier run is never left beside new outputs, a failed run changes
// nothing, and a kill at any moment leaves files of one run only, whose
// leftovers the next run removes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <thread>

#include "s2d/core/error.h"
#include "s2d/core/file_util.h"
#include "testing/testing.h"

namespace fs = std::filesystem;

namespace s2d {
namespace {

using testing::MakeTempDir;

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

// Every entry of `dir` except the ones in `ignore`, recursively, as relative paths.
std::set<std::string> Entries(const std::string& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    names.insert(fs::relative(e.path(), dir).string());
  return names;
}

TEST(RunOutputs, AStaleFileOfAnEarlierRunIsNotLeftBesideNewOutputs) {
  const std::string dir = MakeTempDir();
  fs::create_directories(dir + "/synthetic_sequence");
  WriteBytes(dir + "/synthetic_sequence/rgb.txt", "not an output");
  WriteBytes(dir + "/notes.txt", "the user's");
  {
    RunOutputs first(dir, {"map.ply", "mesh.ply", "report.md", "keyframes/"});
    AtomicWriteText(first.Path("map.ply"), "run 1");
    AtomicWriteText(first.Path("mesh.ply"), "run 1");
    AtomicWriteText(first.Path("keyframes/000010_rgb.jpg"), "run 1");
    EXPECT_FALSE(fs::exists(dir + "/map.ply"));  // nothing in place before Commit
    first.Commit();
  }
  EXPECT_EQ(ReadTextFile(dir + "/mesh.ply"), "run 1");
  // The second run has no mesh and other keyframes; it does not even name
  // mesh.ply as its own: the first run's manifest does.
  RunOutputs second(dir, {"map.ply", "report.md"});
  AtomicWriteText(second.Path("map.ply"), "run 2");
  AtomicWriteText(second.Path("report.md"), "run 2");
  EXPECT_EQ(second.Commit(), (std::vector<std::string>{"map.ply", "report.md"}));
  EXPECT_EQ(Entries(dir), (std::set<std::string>{"manifest.txt", "map.ply", "notes.txt", "report.md",
                                                 "synthetic_sequence", "synthetic_sequence/rgb.txt"}));
  EXPECT_EQ(ReadTextFile(dir + "/map.ply"), "run 2");
  const std::string manifest = ReadTextFile(dir + "/manifest.txt");
  EXPECT_NE(manifest.find("\nmap.ply\nreport.md\n"), std::string::npos) << manifest;
}

TEST(RunOutputs, OwnedNamesOfARunWithoutManifestAreReplaced) {
  // Files of a run from before manifests (or without one): the owned names go.
  const std::string dir = MakeTempDir();
  fs::create_directories(dir + "/keyframes");
  for (const char* name : {"/map.ply", "/mesh.ply", "/keyframes/000005_dense.png", "/keep.txt"})
    WriteBytes(dir + name, "old");
  RunOutputs run(dir, {"map.ply", "mesh.ply", "keyframes/"}, "");
  AtomicWriteText(run.Path("map.ply"), "new");
  run.Commit();
  EXPECT_EQ(Entries(dir), (std::set<std::string>{"keep.txt", "map.ply"}));
  EXPECT_EQ(ReadTextFile(dir + "/map.ply"), "new");
}

TEST(RunOutputs, ARunThatFailsBeforeCommitChangesNothing) {
  const std::string dir = MakeTempDir();
  {
    RunOutputs first(dir, {"map.ply"});
    AtomicWriteText(first.Path("map.ply"), "good");
    first.Commit();
  }
  try {
    RunOutputs failing(dir, {"map.ply"});
    AtomicWriteText(failing.Path("map.ply"), "half");
    throw Error("the map is empty");
  } catch (const Error&) {
  }
  EXPECT_EQ(Entries(dir), (std::set<std::string>{"manifest.txt", "map.ply"}));
  EXPECT_EQ(ReadTextFile(dir + "/map.ply"), "good");
}

TEST(RunOutputs, ManifestNamesOutsideTheFolderAreIgnored) {
  const std::string root = MakeTempDir();
  const std::string dir = root + "/out";
  fs::create_directories(dir);
  WriteBytes(root + "/precious.txt", "keep");
  WriteBytes(dir + "/manifest.txt", "# edited\n../precious.txt\n" + root + "/precious.txt\n");
  RunOutputs run(dir, {"map.ply"});
  AtomicWriteText(run.Path("map.ply"), "x");
  run.Commit();
  EXPECT_EQ(ReadTextFile(root + "/precious.txt"), "keep");
  EXPECT_THROW(run.Path("../escape.txt"), Error);
}

TEST(RunOutputs, AnUnwritableFolderFailsBeforeAnyWork) {
  const std::string dir = MakeTempDir();
  WriteBytes(dir + "/file", "x");
  try {
    RunOutputs run(dir + "/file/out", {"map.ply"});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/file/out"), std::string::npos) << e.what();
  }
}

TEST(RunOutputs, LeftoversOfAKilledRunAreRemovedByTheNextRun) {
  const std::string dir = MakeTempDir();
  fs::create_directories(dir + "/keyframes");
  const pid_t child = fork();
  if (child == 0) {
    // Killed mid-run: staged outputs and an AtomicWrite temporary, no Commit,
    // no destructor.
    RunOutputs run(dir, {"map.ply", "keyframes/"});
    AtomicWriteText(run.Path("map.ply"), "staged");
    WriteBytes(dir + "/map.tmp" + std::to_string(getpid()) + "_0.ply", "");
    WriteBytes(dir + "/keyframes/000000_rgb.tmp" + std::to_string(getpid()) + "_1.jpg", "");
    _exit(0);
  }
  ASSERT_GT(child, 0);
  waitpid(child, nullptr, 0);
  ASSERT_EQ(Entries(dir).size(), 5u);  // staging folder + its map.ply, two temporaries, keyframes/
  RunOutputs next(dir, {"map.ply", "keyframes/"});
  EXPECT_EQ(Entries(dir), (std::set<std::string>{"keyframes", fs::path(next.staging_dir()).filename().string()}));
}

// The tag of every output file in `dir` (the files hold their run's number).
std::set<std::string> RunTags(const std::string& dir) {
  std::set<std::string> tags;
  for (const char* name : {"trajectory.txt", "map.ply", "mesh.ply", "report.md"})
    if (fs::exists(dir + "/" + name)) tags.insert(ReadTextFile(dir + "/" + name));
  return tags;
}

// One run of four files (three on odd runs: no mesh) in a child process.
pid_t StartRun(const std::string& dir, int run) {
  const pid_t child = fork();
  if (child == 0) {
    const std::string tag = "run " + std::to_string(run);
    RunOutputs out(dir, {"trajectory.txt", "map.ply", "mesh.ply", "report.md"});
    for (const char* name : {"trajectory.txt", "map.ply", "report.md"})
      AtomicWriteText(out.Path(name), tag);
    if (run % 2 == 0) AtomicWriteText(out.Path("mesh.ply"), tag);
    out.Commit();
    _exit(0);
  }
  return child;
}

TEST(RunOutputs, AKillAtAnyMomentLeavesTheFilesOfOneRunOnly) {
  // Runs are killed after a random delay up to 1.5x a whole run's time; after
  // each kill every output present comes from one run, and a manifest means
  // that run is complete.
  const std::string dir = MakeTempDir();
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t first = StartRun(dir, 0);
  ASSERT_GT(first, 0);
  waitpid(first, nullptr, 0);
  const double run_us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> delay_us(0, 1.5 * run_us);
  int complete = 0, killed_without_manifest = 0, killed_with_manifest = 0;
  for (int run = 1; run < 60; ++run) {
    const pid_t child = StartRun(dir, run);
    ASSERT_GT(child, 0);
    std::this_thread::sleep_for(std::chrono::microseconds(static_cast<int>(delay_us(rng))));
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    const bool has_manifest = fs::exists(dir + "/manifest.txt");
    if (WIFEXITED(status))
      ++complete;
    else
      ++(has_manifest ? killed_with_manifest : killed_without_manifest);
    ASSERT_LE(RunTags(dir).size(), 1u) << "files of two runs side by side after run " << run;
    if (has_manifest) {
      std::istringstream lines(ReadTextFile(dir + "/manifest.txt"));
      for (std::string line; std::getline(lines, line);)
        if (!line.empty() && line[0] != '#') EXPECT_TRUE(fs::exists(dir + "/" + line)) << line;
    }
  }
  std::printf("run %.0f us; %d complete, %d killed before Commit, %d killed in Commit\n", run_us,
              complete, killed_with_manifest, killed_without_manifest);
  RunOutputs last(dir, {"trajectory.txt", "map.ply", "mesh.ply", "report.md"});
  last.Commit();
  EXPECT_EQ(Entries(dir), (std::set<std::string>{"manifest.txt"}));  // no leftover of a killed run
}

}  // namespace
}  // namespace s2d
