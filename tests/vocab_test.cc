// tools/vocab (posebench vocab): moved out of recognizer/ so that recognizer/ does not depend on
// tools/.
#include "pipelines/recognize/vocab.h"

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
#include "pipelines/recognize/vocab.h"
#include "recognizer/features/keypoints.h"
#include "recognizer/model_files/binary_io.h"
#include "tests/support/test_support.h"

namespace posebench::recognizer {
namespace {

using ::posebench::testing::TempDir;

using ::posebench::testing::Contains;
using ::posebench::testing::InputErrorOf;

// A small random texture image (coarse noise, upsampled) that SIFT finds keypoints in.
void WriteTextureImage(std::mt19937_64& rng, const std::filesystem::path& path) {
  cv::Mat coarse(24, 32, CV_8UC3);
  for (int i = 0; i < 24 * 32 * 3; ++i) coarse.data[i] = static_cast<std::uint8_t>(rng() & 0xff);
  cv::Mat image;
  cv::resize(coarse, image, cv::Size(320, 240), 0, 0, cv::INTER_CUBIC);
  std::filesystem::create_directories(path.parent_path());
  ASSERT_TRUE(cv::imwrite(path.string(), image));
}

TEST(RunVocabTest, WritesADeterministicVocabulary) {
  std::mt19937_64 rng = testing::TestRng(5);
  TempDir dir;
  WriteTextureImage(rng, dir / "images" / "b" / "one.png");
  WriteTextureImage(rng, dir / "images" / "a.JPG");
  WriteTextureImage(rng, dir / "more" / "c.jpeg");
  testing::WriteFile(dir / "images" / "notes.txt", "not an image");
  pipelines::VocabOptions options;
  options.image_dirs = {dir / "images", dir / "more"};
  options.words = 12;
  options.max_descriptors = 300;
  options.seed = 5;
  options.out = dir / "out" / "words.vocab";
  EXPECT_EQ(pipelines::CollectImages(options.image_dirs).size(), 3u);
  std::ostringstream log;
  pipelines::RunVocab(options, &log);
  std::printf("%s", log.str().c_str());
  EXPECT_TRUE(Contains(log.str(), "3 images")) << log.str();
  const Vocabulary vocabulary = Vocabulary::Load(options.out);
  EXPECT_EQ(vocabulary.size(), 12);
  EXPECT_EQ(vocabulary.descriptor_size(), kSiftDescriptorSize);
  EXPECT_TRUE(Contains(vocabulary.provenance(), "300 of")) << vocabulary.provenance();

  const std::string first = testing::ReadFile(options.out);
  const std::string message = InputErrorOf([&] { pipelines::RunVocab(options, nullptr); });
  EXPECT_TRUE(Contains(message, "words.vocab") && Contains(message, "--overwrite")) << message;
  options.overwrite = true;
  pipelines::RunVocab(options, nullptr);
  EXPECT_EQ(testing::ReadFile(options.out), first) << "same input and seed, different file";
  options.seed = 6;
  pipelines::RunVocab(options, nullptr);
  EXPECT_NE(testing::ReadFile(options.out), first);
}

TEST(RunVocabTest, BadInputIsAnInputError) {
  std::mt19937_64 rng = testing::TestRng(6);
  TempDir dir;
  std::filesystem::create_directories(dir / "empty");
  pipelines::VocabOptions options;
  options.out = dir / "v.vocab";
  options.image_dirs = {dir / "empty"};
  EXPECT_TRUE(Contains(InputErrorOf([&] { pipelines::RunVocab(options, nullptr); }), "empty"));
  options.image_dirs = {dir / "absent"};
  EXPECT_TRUE(Contains(InputErrorOf([&] { pipelines::RunVocab(options, nullptr); }), "absent"));
  options.image_dirs = {};
  EXPECT_TRUE(Contains(InputErrorOf([&] { pipelines::RunVocab(options, nullptr); }), "--images"));

  testing::WriteFile(dir / "broken" / "bad.png", "this is not a png");
  options.image_dirs = {dir / "broken"};
  EXPECT_TRUE(Contains(InputErrorOf([&] { pipelines::RunVocab(options, nullptr); }), "bad.png"));

  WriteTextureImage(rng, dir / "ok" / "x.png");
  options.image_dirs = {dir / "ok"};
  options.words = 1;
  EXPECT_TRUE(Contains(InputErrorOf([&] { pipelines::RunVocab(options, nullptr); }), "--words"));
  options.words = 100000;
  options.max_descriptors = 100000;
  EXPECT_TRUE(Contains(InputErrorOf([&] { pipelines::RunVocab(options, nullptr); }), "--words"));
  options.words = 10;
  options.max_descriptors = 5;
  EXPECT_TRUE(
      Contains(InputErrorOf([&] { pipelines::RunVocab(options, nullptr); }), "--max-descriptors"));
  EXPECT_FALSE(std::filesystem::exists(options.out)) << "a failed run left a file";
}

}  // namespace
}  // namespace posebench::recognizer
