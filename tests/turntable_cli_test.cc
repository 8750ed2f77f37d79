// `posebench turntable` and `posebench render` as users meet them: exit codes, one-line errors,
// nothing written on bad input, and a small dataset written end to end.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

#include "tests/support/test_support.h"

namespace posebench {
namespace {

namespace fs = std::filesystem;
using testing::TempDir;

using testing::CommandResult;
using testing::RunPosebench;

std::string Box() {
  return testing::ShellQuoted(testing::SourceDir() / "meshes" / "obj_01_box.glb");
}

// A small, fast turntable command writing to out.
std::string SmallTurntable(const fs::path& out) {
  std::ostringstream text;
  text << "turntable --mesh " << Box() << " --out " << testing::ShellQuoted(out)
       << " --width 160 --height 120 --fx 131.25 --fy 131.25 --frames-per-rev 2 --elevations 45";
  return text.str();
}

void ExpectUsageError(const std::string& arguments, const std::string& needle) {
  const CommandResult r = RunPosebench(arguments);
  EXPECT_EQ(r.exit_code, 2) << arguments << "\nstderr: " << r.err;
  ASSERT_FALSE(r.err.empty()) << arguments;
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "not one line: " << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "stderr: " << r.err;
}

TEST(TurntableCliTest, WritesADatasetQuietlyWhenNotATerminal) {
  TempDir dir;
  const CommandResult r = RunPosebench(SmallTurntable(dir / "out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");  // no progress bar into a file
  EXPECT_NE(r.out.find("wrote 2 frames"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frames/s"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir / "out" / "train" / "000001" / "rgb" / "000001.png"));
  EXPECT_TRUE(fs::exists(dir / "out" / "models" / "obj_000001.ply"));
  // A second run into the same folder needs --overwrite or --resume.
  ExpectUsageError(SmallTurntable(dir / "out"), "not empty");
  EXPECT_EQ(RunPosebench(SmallTurntable(dir / "out") + " --resume").exit_code, 0);
  ExpectUsageError(SmallTurntable(dir / "out") + " --resume --seed 3", "--seed 0 (now 3)");
}

TEST(TurntableCliTest, BadInputExitsWithTwoAndWritesNothing) {
  TempDir dir;
  const fs::path out = dir / "out";
  const std::string bare = "turntable --mesh " + Box() + " --out " + testing::ShellQuoted(out);
  ExpectUsageError(SmallTurntable(out) + " --sensor kinect_v9", "--sensor");
  ExpectUsageError(SmallTurntable(out) + " --fx 0", "--fx");
  ExpectUsageError(SmallTurntable(out) + " --fy -1", "--fy");
  // Positive but so small that the rays are infinite: aborted in Embree once (issue 25).
  ExpectUsageError(bare + " --fx 1e-320", "--fx: the image edge lies");
  ExpectUsageError(bare + " --fy 1e-300", "--fy: the image edge lies");
  ExpectUsageError(SmallTurntable(out) + " --width 0", "--width");
  ExpectUsageError(SmallTurntable(out) + " --height 5000", "--height");
  // Named before the principal point derived from it (was "--cx: ...", issue 25's fuzz test).
  ExpectUsageError(bare + " --width 2147483647", "--width: must be in 1..4096");
  ExpectUsageError(SmallTurntable(out) + " --distance 0.03", "inside");
  ExpectUsageError(SmallTurntable(out) + " --elevations 30,90", "--elevations");
  ExpectUsageError(SmallTurntable(out) + " --elevations 0", "--elevations");
  ExpectUsageError(SmallTurntable(out) + " --frames-per-rev 0", "--frames-per-rev");
  ExpectUsageError(SmallTurntable(out) + " --background forest", "--background");
  ExpectUsageError(SmallTurntable(out) + " --placements upright,flat", "--placements");
  EXPECT_FALSE(fs::exists(out));
  testing::WriteFile(dir / "file", "x");
  ExpectUsageError(SmallTurntable(dir / "file" / "sub"), "not a folder");
  ExpectUsageError(
      "render --mesh " + Box() + " --cam-from-object '0 0 1' --out " + testing::ShellQuoted(out),
      "--cam-from-object");
  ExpectUsageError("render --mesh " + Box() + " --cam-from-object '0 0 0.7 0 0 0' --fx 1e-320 " +
                       "--out " + testing::ShellQuoted(out),
                   "--fx: the image edge lies");
  EXPECT_FALSE(fs::exists(out));
}

// Positions beyond float's reach aborted in Embree (an assertion on the rays); each is refused
// with exit 2 and a line naming the file or flag.
TEST(TurntableCliTest, FarAwayPositionsAreBadInput) {
  TempDir dir;
  const fs::path mesh = dir / "far.obj";
  testing::WriteFile(mesh, "v 0 1e19 0\nv 0 0.1 0\nv 0.1 0 0\nv 0.1 0.1 0.1\nf 1 2 3\nf 2 3 4\n");
  const std::string out = " --out " + testing::ShellQuoted(dir / "out");
  ExpectUsageError("turntable --mesh " + testing::ShellQuoted(mesh) + out +
                       " --frames-per-rev 2 --width 160 --height 120 --fx 131.25 --fy 131.25",
                   "far.obj: vertex 0 lies 1e+19 m from the origin");
  ExpectUsageError(SmallTurntable(dir / "out") + " --distance 1e19",
                   "--distance: 1e+19 m is beyond the plausible 100000 m");
  ExpectUsageError(SmallTurntable(dir / "out") + " --pose-noise-trans-m 1e300",
                   "--pose-noise-trans-m");
  const std::string render = "render --mesh " + Box() + out + " --cam-from-object ";
  ExpectUsageError(render + "'1e308 0 0.5 120 0 0'",
                   "--cam-from-object: its translation lies 1e+308 m from the origin");
  ExpectUsageError(render + "'0 0 -2e5 0 0 0'", "--cam-from-object: its translation lies 200000 m");
  // Angles whose rotation vector overflows: a NaN rotation.
  ExpectUsageError(render + "'0 0 0.5 1e308 1e308 1e308'",
                   "--cam-from-object: its rotation is not finite");
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(TurntableCliTest, RenderWritesOneFrame) {
  TempDir dir;
  const CommandResult r = RunPosebench(
      "render --mesh " + Box() + " --cam-from-object '0 0 0.7 0 0 0' --width 160 " +
      "--height 120 --fx 131.25 --fy 131.25 --out " + testing::ShellQuoted(dir / "out"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir / "out" / "test" / "000001" / "scene_gt.json"));
  EXPECT_TRUE(fs::exists(dir / "out" / "test" / "000001" / "mask" / "000000_000000.png"));
}

}  // namespace
}  // namespace posebench
