#include "core/bop/stage_timing.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

using ::posebench::testing::TempDir;
using ::posebench::testing::WriteFile;

std::string ReadError(const std::filesystem::path& path) {
  try {
    ReadStageTiming(path);
  } catch (const InputError& error) {
    return error.what();
  }
  return "(no InputError)";
}

constexpr char kEntry[] =
    "{\"scene_id\": 0, \"im_id\": 1, \"features_s\": 0.5, \"integration_s\": 0.01, "
    "\"recognition_s\": 0.2, \"correlation_cpu_s\": 0.3, \"modes_cpu_s\": 0.1";

std::string FileWith(const std::string& entries) {
  return "{\"format\": \"posebench stage timing 1\", \"images\": [" + entries + "]}";
}

TEST(StageTimingTest, PathSitsBesideTheResults) {
  EXPECT_EQ(StageTimingPathFor("/a/b/results.csv"), "/a/b/results_stages.json");
  EXPECT_EQ(StageTimingPathFor("run.txt"), "run_stages.json");
}

TEST(StageTimingTest, RoundTripAndMeans) {
  TempDir dir;
  std::vector<ImageStageTiming> written = {{0, 0, 0.25, 0.001, 0, 0, 0, 0},
                                           {0, 1, 0.75, 0.003, 0.5, 0.6, 0.2, 0.1},
                                           {2, 5, 0.5, 0.002, 1.5, 2.0, 0.4, 0.3}};
  const auto path = dir / "r_stages.json";
  WriteStageTiming(path, written);
  const std::vector<ImageStageTiming> read = ReadStageTiming(path);
  ASSERT_EQ(read.size(), written.size());
  for (std::size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].scene_id, written[i].scene_id);
    EXPECT_EQ(read[i].im_id, written[i].im_id);
    EXPECT_NEAR(read[i].features_s, written[i].features_s, 1e-6);
    EXPECT_NEAR(read[i].modes_cpu_s, written[i].modes_cpu_s, 1e-6);
    EXPECT_NEAR(read[i].verification_cpu_s, written[i].verification_cpu_s, 1e-6);
  }
  const StageTimingSummary s = SummarizeStageTiming(read);
  EXPECT_EQ(s.images, 3);
  EXPECT_EQ(s.recognitions, 2);  // the first image had no recognition after it
  EXPECT_NEAR(s.mean_features_s, 0.5, 1e-6);
  EXPECT_NEAR(s.mean_integration_s, 0.002, 1e-6);
  EXPECT_NEAR(s.mean_recognition_s, 1.0, 1e-6);
  EXPECT_NEAR(s.mean_correlation_cpu_s, 1.3, 1e-6);
  EXPECT_NEAR(s.mean_modes_cpu_s, 0.3, 1e-6);
  EXPECT_NEAR(s.mean_verification_cpu_s, 0.2, 1e-6);
  // The same figures give the same bytes.
  WriteStageTiming(dir / "again.json", written);
  EXPECT_EQ(::posebench::testing::ReadFile(path),
            ::posebench::testing::ReadFile(dir / "again.json"));
}

TEST(StageTimingTest, BadFilesNameTheKey) {
  TempDir dir;
  const auto path = dir / "bad.json";
  WriteFile(path, FileWith(std::string(kEntry) + "}"));
  EXPECT_EQ(ReadStageTiming(path).size(), 1u);  // verification_cpu_s is optional
  EXPECT_EQ(ReadStageTiming(path)[0].verification_cpu_s, 0);
  WriteFile(path, FileWith(std::string(kEntry) + ", \"verification_cpu_s\": -1}"));
  EXPECT_NE(ReadError(path).find("images[0].verification_cpu_s: must be >= 0"), std::string::npos)
      << ReadError(path);

  WriteFile(path, FileWith(std::string(kEntry) + ", \"extra_s\": 1}"));
  EXPECT_NE(ReadError(path).find("images[0].extra_s: unknown key"), std::string::npos)
      << ReadError(path);
  WriteFile(path, FileWith("{\"scene_id\": 0, \"im_id\": 1}"));
  EXPECT_NE(ReadError(path).find("images[0]: missing key 'features_s'"), std::string::npos)
      << ReadError(path);
  std::string negative = kEntry;
  negative.replace(negative.find("0.5"), 3, "-0.5");
  WriteFile(path, FileWith(negative + "}"));
  EXPECT_NE(ReadError(path).find("images[0].features_s: must be >= 0"), std::string::npos)
      << ReadError(path);
  WriteFile(path, FileWith(std::string(kEntry) + "}, " + kEntry + "}"));
  EXPECT_NE(ReadError(path).find("listed twice"), std::string::npos) << ReadError(path);
  WriteFile(path, "{\"format\": \"other 2\", \"images\": []}");
  EXPECT_NE(ReadError(path).find("bad.json: format: unknown format"), std::string::npos)
      << ReadError(path);
  WriteFile(path, "{\"format\": ");
  EXPECT_NE(ReadError(path).find("bad.json"), std::string::npos) << ReadError(path);
}

}  // namespace
}  // namespace posebench
