#include "core/bop/results_csv.h"

#include <string>

#include <gtest/gtest.h>

#include "core/error.h"
#include "tests/support/test_support.h"

namespace posebench {
namespace {

using ::posebench::testing::TempDir;
using ::posebench::testing::WriteFile;

constexpr char kHeader[] = "scene_id,im_id,obj_id,score,R,t,time\n";
constexpr char kGoodRow[] = "1,2,3,0.5,1 0 0 0 1 0 0 0 1,10 20 300,0.25\n";

TEST(ResultsCsvTest, RoundTripKeepsEveryField) {
  TempDir dir;
  std::mt19937_64 rng = ::posebench::testing::TestRng(1);
  std::vector<BopResult> written;
  for (int i = 0; i < 50; ++i) {
    BopResult r;
    r.scene_id = i % 3;
    r.im_id = 1000 + i;
    r.obj_id = 1 + i % 7;
    r.score = std::uniform_real_distribution<double>(-1, 1)(rng);
    r.cam_from_model = Pose::Random(rng, 2.0);
    r.time_s = i % 2 == 0 ? -1 : 0.123456789 * i;
    written.push_back(r);
  }
  const auto path = dir / "results.csv";
  WriteBopResults(path, written);
  const std::vector<BopResult> read = ReadBopResults(path);
  ASSERT_EQ(read.size(), written.size());
  for (size_t i = 0; i < read.size(); ++i) {
    EXPECT_EQ(read[i].scene_id, written[i].scene_id);
    EXPECT_EQ(read[i].im_id, written[i].im_id);
    EXPECT_EQ(read[i].obj_id, written[i].obj_id);
    EXPECT_NEAR(read[i].score, written[i].score, 1e-9 * std::abs(written[i].score) + 1e-15);
    EXPECT_NEAR(read[i].time_s, written[i].time_s, 1e-9 * std::abs(written[i].time_s));
    const Eigen::Matrix4d a = read[i].cam_from_model.ToMatrix();
    const Eigen::Matrix4d b = written[i].cam_from_model.ToMatrix();
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-9) << "row " << i;
  }
}

TEST(ResultsCsvTest, WritesTheBopFormat) {
  TempDir dir;
  BopResult r;
  r.scene_id = 48;
  r.im_id = 1;
  r.obj_id = 2;
  r.score = 0.75;
  r.cam_from_model = Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.01, -0.02, 0.5));
  r.time_s = 0.5;
  WriteBopResults(dir / "r.csv", std::vector<BopResult>{r});
  EXPECT_EQ(::posebench::testing::ReadFile(dir / "r.csv"),
            std::string(kHeader) + "48,1,2,0.75,1 0 0 0 1 0 0 0 1,10 -20 500,0.5\n");
}

TEST(ResultsCsvTest, HeaderIsOptionalAndTranslationIsInMillimeters) {
  TempDir dir;
  WriteFile(dir / "r.csv",
            std::string(kGoodRow) + "\r\n" + "4,5,6,1,0 -1 0 1 0 0 0 0 1,0 0 1,-1\r\n");
  const std::vector<BopResult> read = ReadBopResults(dir / "r.csv");
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read[0].scene_id, 1);
  EXPECT_EQ(read[0].im_id, 2);
  EXPECT_EQ(read[0].obj_id, 3);
  EXPECT_DOUBLE_EQ(read[0].score, 0.5);
  EXPECT_DOUBLE_EQ(read[0].time_s, 0.25);
  EXPECT_TRUE(read[0].cam_from_model.translation().isApprox(Eigen::Vector3d(0.01, 0.02, 0.3)));
  // R row-wise: the second row's R maps x to y.
  EXPECT_TRUE((read[1].cam_from_model.RotationMatrix() * Eigen::Vector3d::UnitX())
                  .isApprox(Eigen::Vector3d::UnitY()));
}

// Each malformed line is an InputError naming the file and the line.
struct MalformedCase {
  const char* name;
  const char* row;
  const char* reason_part;
};

class ResultsCsvMalformedTest : public ::testing::TestWithParam<MalformedCase> {};

TEST_P(ResultsCsvMalformedTest, IsAnInputErrorNamingFileAndLine) {
  TempDir dir;
  const auto path = dir / "bad.csv";
  // The bad row is line 3: header, one good row, the bad one.
  WriteFile(path, std::string(kHeader) + kGoodRow + GetParam().row + "\n");
  try {
    ReadBopResults(path);
    FAIL() << "no error for " << GetParam().name;
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path.string() + ":line 3"), std::string::npos) << message;
    EXPECT_NE(message.find(GetParam().reason_part), std::string::npos) << message;
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ResultsCsvMalformedTest,
    ::testing::Values(
        MalformedCase{"TooFewFields", "1,2,3,0.5,1 0 0 0 1 0 0 0 1,10 20 300", "7 comma-separated"},
        MalformedCase{"TooManyFields", "1,2,3,0.5,1 0 0 0 1 0 0 0 1,10 20 300,1,2", "got 8"},
        MalformedCase{"TextInScore", "1,2,3,high,1 0 0 0 1 0 0 0 1,10 20 300,1", "score"},
        MalformedCase{"TrailingText", "1,2,3,0.5x,1 0 0 0 1 0 0 0 1,10 20 300,1", "score"},
        MalformedCase{"TextInId", "1,two,3,0.5,1 0 0 0 1 0 0 0 1,10 20 300,1", "im_id"},
        MalformedCase{"FractionalId", "1,2,3.5,0.5,1 0 0 0 1 0 0 0 1,10 20 300,1", "obj_id"},
        MalformedCase{"NaNScore", "1,2,3,nan,1 0 0 0 1 0 0 0 1,10 20 300,1", "finite"},
        MalformedCase{"InfTranslation", "1,2,3,0.5,1 0 0 0 1 0 0 0 1,10 inf 300,1", "finite"},
        MalformedCase{"EightRotationNumbers", "1,2,3,0.5,1 0 0 0 1 0 0 0,10 20 300,1", "9"},
        MalformedCase{"NotOrthonormal", "1,2,3,0.5,1 0.1 0 0 1 0 0 0 1,10 20 300,1",
                      "not a rotation"},
        MalformedCase{"Reflection", "1,2,3,0.5,-1 0 0 0 1 0 0 0 1,10 20 300,1", "det"},
        MalformedCase{"NegativeSceneId", "-1,2,3,0.5,1 0 0 0 1 0 0 0 1,10 20 300,1", "negative"},
        MalformedCase{"NegativeObjId", "1,2,-3,0.5,1 0 0 0 1 0 0 0 1,10 20 300,1", "negative"}),
    [](const ::testing::TestParamInfo<MalformedCase>& info) { return info.param.name; });

TEST(ResultsCsvTest, RoundedRotationIsProjectedOntoARotation) {
  TempDir dir;
  // cos/sin of 30 degrees rounded to 4 digits: within 1e-3 of a rotation.
  WriteFile(dir / "r.csv", "1,2,3,0.5,0.866 -0.5 0 0.5 0.866 0 0 0 1,0 0 0,1\n");
  const std::vector<BopResult> read = ReadBopResults(dir / "r.csv");
  ASSERT_EQ(read.size(), 1u);
  EXPECT_NEAR(read[0].cam_from_model.RotationAngleTo(Pose::Identity()) * 180 / M_PI, 30.0, 0.01);
}

TEST(ResultsCsvTest, AverageTimePerImage) {
  std::vector<BopResult> rows(3);
  rows[0].im_id = 1;
  rows[0].time_s = 0.2;
  rows[1].im_id = 1;
  rows[1].time_s = 0.2;
  rows[2].im_id = 2;
  rows[2].time_s = 0.4;
  EXPECT_NEAR(AverageTimePerImageS(rows, "r.csv"), 0.3, 1e-12);  // per image, not per row
  rows[1].time_s = 0.25;
  EXPECT_THROW(AverageTimePerImageS(rows, "r.csv"), InputError);
  rows[1].time_s = -1;
  EXPECT_EQ(AverageTimePerImageS(rows, "r.csv"), -1);
}

TEST(ResultsCsvTest, MissingFileIsAnInputError) {
  EXPECT_THROW(ReadBopResults("/nonexistent/results.csv"), InputError);
}

}  // namespace
}  // namespace posebench
