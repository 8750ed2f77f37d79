#include "recognizer/vocabulary/vocabulary.h"

#include <chrono>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/random.h"
#include "recognizer/features/keypoints.h"
#include "recognizer/model_files/binary_io.h"
#include "tests/support/test_support.h"

namespace posebench::recognizer {
namespace {

using ::posebench::testing::TempDir;

using ::posebench::testing::Contains;
using ::posebench::testing::InputErrorOf;

// `clusters` random centres in `dims` dimensions (coordinates in [0, 1)), `per_cluster` points
// each, with uniform noise of +-noise per coordinate.
cv::Mat ClusteredData(std::mt19937_64& rng, int clusters, int per_cluster, int dims, double noise,
                      cv::Mat* centres) {
  *centres = cv::Mat(clusters, dims, CV_32F);
  for (int i = 0; i < clusters * dims; ++i)
    centres->ptr<float>(0)[i] = static_cast<float>(Uniform01(rng));
  cv::Mat data(clusters * per_cluster, dims, CV_32F);
  for (int r = 0; r < data.rows; ++r) {
    for (int d = 0; d < dims; ++d) {
      data.at<float>(r, d) =
          centres->at<float>(r % clusters, d) + static_cast<float>(UniformIn(rng, -noise, noise));
    }
  }
  return data;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && a.isContinuous() && b.isContinuous() &&
         std::memcmp(a.data, b.data, a.total() * a.elemSize()) == 0;
}

TEST(VocabularyTest, BuildRecoversClusterCentres) {
  std::mt19937_64 rng = testing::TestRng(1);
  cv::Mat centres;
  const cv::Mat data = ClusteredData(rng, 6, 150, 32, 0.02, &centres);
  const Vocabulary vocabulary = Vocabulary::Build(data, 6, 7, "synthetic");
  ASSERT_EQ(vocabulary.size(), 6);
  EXPECT_EQ(vocabulary.descriptor_size(), 32);
  EXPECT_EQ(vocabulary.provenance(), "synthetic");
  for (int c = 0; c < centres.rows; ++c) {
    double nearest = 1e9;
    for (int w = 0; w < vocabulary.size(); ++w) {
      nearest = std::min(nearest, cv::norm(centres.row(c), vocabulary.words().row(w)));
    }
    EXPECT_LT(nearest, 0.02) << "centre " << c;  // the mean of 150 points with +-0.02 noise
  }
}

TEST(VocabularyTest, SameSeedSameWordsOnAnyThreadCount) {
  std::mt19937_64 rng = testing::TestRng(2);
  cv::Mat centres;
  const cv::Mat data = ClusteredData(rng, 20, 100, 128, 0.3, &centres);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const Vocabulary a = Vocabulary::Build(data, 20, 42, "");
  cv::setNumThreads(2);
  const Vocabulary b = Vocabulary::Build(data, 20, 42, "");
  cv::setNumThreads(threads);
  EXPECT_TRUE(Identical(a.words(), b.words()));
  const Vocabulary c = Vocabulary::Build(data, 20, 43, "");
  EXPECT_FALSE(Identical(a.words(), c.words())) << "the seed is ignored";
}

TEST(VocabularyTest, AssignHonoursTheTwentyPercentRule) {
  cv::Mat words = (cv::Mat_<float>(3, 2) << 0, 0, 9, 0, 0, 100);
  const Vocabulary vocabulary(words, "hand-made");
  auto assign = [&](float x, float y) {
    const float d[2] = {x, y};
    return vocabulary.Assign(std::span<const float>(d, 2));
  };
  EXPECT_EQ(assign(1, 0), 0);                 // d1 = 1, d2 = 8
  EXPECT_EQ(assign(4, 0), 0);                 // d1 = 4, d2 = 5: exactly 20 % closer, accepted
  EXPECT_EQ(assign(4.05f, 0), std::nullopt);  // d1 = 4.05 > 0.8 * d2 = 3.96
  EXPECT_EQ(assign(5, 0), 1);                 // d1 = 4, d2 = 5 the other way round
  EXPECT_EQ(assign(4.5f, 0), std::nullopt);   // equidistant
  EXPECT_EQ(assign(0, 60), 2);                // d1 = 40 (word 2), d2 = 60 (word 0): ratio 0.67
  const cv::Mat many = (cv::Mat_<float>(3, 2) << 1, 0, 4.5, 0, 9, 1);
  EXPECT_EQ(vocabulary.AssignAll(many), (std::vector<int>{0, -1, 1}));
  // A looser ratio accepts what 0.8 rejects.
  const float d[2] = {4.05f, 0};
  EXPECT_EQ(vocabulary.Assign(std::span<const float>(d, 2), 0.9), 0);
}

TEST(VocabularyTest, WrongDescriptorSizeIsAnInputError) {
  const Vocabulary vocabulary((cv::Mat_<float>(2, 3) << 0, 0, 0, 1, 1, 1), "");
  const float d[4] = {0, 0, 0, 0};
  const std::string message =
      InputErrorOf([&] { vocabulary.Assign(std::span<const float>(d, 4)); });
  EXPECT_TRUE(Contains(message, "4") && Contains(message, "3")) << message;
  EXPECT_TRUE(Contains(InputErrorOf([&] { vocabulary.AssignAll(cv::Mat(5, 2, CV_32F)); }), "2"));
}

TEST(VocabularyTest, SaveLoadRoundTrip) {
  std::mt19937_64 rng = testing::TestRng(3);
  cv::Mat centres;
  const Vocabulary vocabulary =
      Vocabulary::Build(ClusteredData(rng, 8, 40, 128, 0.1, &centres), 8, 1, "round trip");
  TempDir dir;
  vocabulary.Save(dir / "sub" / "words.vocab");
  const Vocabulary loaded = Vocabulary::Load(dir / "sub" / "words.vocab");
  EXPECT_TRUE(Identical(vocabulary.words(), loaded.words()));
  EXPECT_EQ(loaded.provenance(), "round trip");
  // Saving again writes the same bytes (no timestamps).
  vocabulary.Save(dir / "again.vocab");
  EXPECT_EQ(testing::ReadFile(dir / "sub" / "words.vocab"), testing::ReadFile(dir / "again.vocab"));
}

TEST(VocabularyTest, DamagedFilesAreClearInputErrors) {
  const Vocabulary vocabulary((cv::Mat_<float>(2, 4) << 0, 1, 2, 3, 4, 5, 6, 7), "damaged");
  TempDir dir;
  const std::filesystem::path good = dir / "good.vocab";
  vocabulary.Save(good);
  const std::string bytes = testing::ReadFile(good);
  auto load_bytes = [&](const std::string& name, const std::string& contents) {
    testing::WriteFile(dir / name, contents);
    return InputErrorOf([&] { Vocabulary::Load(dir / name); });
  };
  std::string message = load_bytes("truncated.vocab", bytes.substr(0, bytes.size() - 5));
  EXPECT_TRUE(Contains(message, "truncated.vocab") && Contains(message, "truncated")) << message;
  message = load_bytes("header.vocab", bytes.substr(0, 12));
  EXPECT_TRUE(Contains(message, "header.vocab")) << message;
  std::string flipped = bytes;
  flipped[bytes.size() - 12] ^= 0x10;  // inside the payload's float data
  message = load_bytes("flipped.vocab", flipped);
  EXPECT_TRUE(Contains(message, "flipped.vocab") && Contains(message, "corrupt")) << message;
  message = load_bytes("garbage.vocab", "hello, not a vocabulary at all");
  EXPECT_TRUE(Contains(message, "not a posebench vocabulary file")) << message;
  message = InputErrorOf([&] { Vocabulary::Load(dir / "missing.vocab"); });
  EXPECT_TRUE(Contains(message, "missing.vocab")) << message;

  // Another version, another kind: same payload in a container with other header fields.
  const std::string payload =
      ReadBinaryFile(good, Vocabulary::kFileKind, Vocabulary::kFormatVersion);
  WriteBinaryFile(dir / "v2.vocab", Vocabulary::kFileKind, 2, payload);
  message = InputErrorOf([&] { Vocabulary::Load(dir / "v2.vocab"); });
  EXPECT_TRUE(Contains(message, "format version 2, this build reads 1")) << message;
  WriteBinaryFile(dir / "model.bin", "model", 1, payload);
  message = InputErrorOf([&] { Vocabulary::Load(dir / "model.bin"); });
  EXPECT_TRUE(Contains(message, "not a posebench vocabulary file") && Contains(message, "model"))
      << message;
  // A consistent container whose payload is not a vocabulary.
  WriteBinaryFile(dir / "short.vocab", Vocabulary::kFileKind, 1, "abc");
  message = InputErrorOf([&] { Vocabulary::Load(dir / "short.vocab"); });
  EXPECT_TRUE(Contains(message, "short.vocab")) << message;
}

TEST(BinaryIoTest, LayoutIsLittleEndianWithFnv1a) {
  EXPECT_EQ(Fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ULL);
  BinaryWriter writer;
  writer.U32(0x01020304);
  writer.F64(1.5);
  writer.String("xy");
  EXPECT_EQ(writer.bytes().substr(0, 4), std::string("\x04\x03\x02\x01", 4));
  TempDir dir;
  WriteBinaryFile(dir / "f.bin", "test", 7, writer.bytes());
  const std::string file = testing::ReadFile(dir / "f.bin");
  EXPECT_EQ(file.substr(0, 10), std::string("posebench\0", 10));
  EXPECT_EQ(file.substr(10, 8), std::string("\x04\0\0\0test", 8));
  EXPECT_EQ(file.substr(18, 4), std::string("\x07\0\0\0", 4));
  const std::string payload = ReadBinaryFile(dir / "f.bin", "test", 7);
  BinaryReader reader(payload, dir / "f.bin");
  EXPECT_EQ(reader.U32(), 0x01020304u);
  EXPECT_EQ(reader.F64(), 1.5);
  EXPECT_EQ(reader.String(), "xy");
  EXPECT_NO_THROW(reader.ExpectEnd());
  EXPECT_TRUE(Contains(InputErrorOf([&] { reader.U32(); }), "truncated"));
}

TEST(VocabularyTest, PrintsAssignmentSpeed) {
  std::mt19937_64 rng = testing::TestRng(4);
  cv::Mat centres;
  const cv::Mat data = ClusteredData(rng, 200, 5, 128, 0.2, &centres);
  const Vocabulary vocabulary(centres, "speed");
  const auto start = std::chrono::steady_clock::now();
  const std::vector<int> words = vocabulary.AssignAll(data);
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count() /
      data.rows;
  int assigned = 0;
  for (int w : words) assigned += w >= 0;
  std::printf("AssignAll: %.2f us per 128-D descriptor against 200 words (%d of %d unambiguous)\n",
              us, assigned, data.rows);
  EXPECT_GT(assigned, 0);
}

}  // namespace
}  // namespace posebench::recognizer
