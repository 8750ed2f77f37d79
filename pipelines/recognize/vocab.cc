#include "pipelines/recognize/vocab.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <queue>
#include <string>
#include <utility>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/io/image_file.h"
#include "core/progress.h"
#include "core/random.h"
#include "recognizer/features/keypoints.h"
#include "recognizer/vocabulary/vocabulary.h"

namespace posebench::pipelines {
namespace {

bool IsImage(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return (extension == ".png" || extension == ".jpg" || extension == ".jpeg") &&
         !IsAtomicTemporary(path);
}

// Keeps the `capacity` descriptors with the smallest random keys. A key depends only on (seed,
// image index, descriptor row), so the subset is a uniform sample that does not depend on the
// order of processing, and memory stays at capacity rows however many images there are.
class DescriptorSample {
 public:
  DescriptorSample(int capacity, std::uint64_t seed)
      : seed_(seed), rows_(capacity, recognizer::kSiftDescriptorSize, CV_32F) {}

  void Add(int image_index, const cv::Mat& descriptors) {
    for (int r = 0; r < descriptors.rows; ++r) {
      const std::uint64_t key =
          DeriveSeed(seed_, static_cast<std::uint64_t>(image_index), static_cast<std::uint64_t>(r));
      int slot;
      if (static_cast<int>(heap_.size()) < rows_.rows) {
        slot = static_cast<int>(heap_.size());
      } else if (key < heap_.top().first) {
        slot = heap_.top().second;
        heap_.pop();
      } else {
        continue;
      }
      descriptors.row(r).copyTo(rows_.row(slot));
      heap_.emplace(key, slot);
    }
  }

  // The kept rows, ordered by key.
  cv::Mat Take() {
    std::vector<std::pair<std::uint64_t, int>> kept;
    while (!heap_.empty()) {
      kept.push_back(heap_.top());
      heap_.pop();
    }
    std::sort(kept.begin(), kept.end());
    cv::Mat out(static_cast<int>(kept.size()), rows_.cols, CV_32F);
    for (std::size_t i = 0; i < kept.size(); ++i) {
      rows_.row(kept[i].second).copyTo(out.row(static_cast<int>(i)));
    }
    return out;
  }

 private:
  std::uint64_t seed_;
  cv::Mat rows_;
  std::priority_queue<std::pair<std::uint64_t, int>> heap_;  // max-heap of (key, slot)
};

}  // namespace

void VocabOptions::Check() const {
  if (image_dirs.empty()) throw InputError("--images", "give at least one folder of images");
  if (words < 2) throw InputError("--words", "must be >= 2, got " + std::to_string(words));
  if (max_descriptors < words) {
    throw InputError("--max-descriptors", "must be >= --words (" + std::to_string(words) +
                                              "), got " + std::to_string(max_descriptors));
  }
  if (out.empty()) throw InputError("--out", "give the vocabulary file to write");
  if (std::filesystem::exists(out) && !overwrite) {
    throw InputError(out, "exists (pass --overwrite to replace it)");
  }
}

std::vector<std::filesystem::path> CollectImages(const std::vector<std::filesystem::path>& dirs) {
  std::vector<std::filesystem::path> images;
  for (const std::filesystem::path& dir : dirs) {
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) throw InputError(dir, "not a folder");
    std::filesystem::recursive_directory_iterator it(
        dir, std::filesystem::directory_options::follow_directory_symlink, ec);
    if (ec) throw InputError(dir, "cannot list: " + ec.message());
    for (; it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
      if (ec) throw InputError(dir, "cannot list: " + ec.message());
      if (it->is_regular_file(ec) && IsImage(it->path())) images.push_back(it->path());
    }
  }
  std::sort(images.begin(), images.end());
  images.erase(std::unique(images.begin(), images.end()), images.end());
  if (images.empty()) {
    throw InputError(
        dirs.front(),
        "no .png or .jpg images" + std::string(dirs.size() > 1 ? " in any --images folder" : ""));
  }
  return images;
}

void RunVocab(const VocabOptions& options, std::ostream* log) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::filesystem::path> images = CollectImages(options.image_dirs);
  const recognizer::KeypointOptions keypoint_options;
  DescriptorSample sample(options.max_descriptors, options.seed);
  std::int64_t total_descriptors = 0;
  {
    ProgressBar progress(static_cast<std::int64_t>(images.size()), "images", /*quiet=*/false);
    for (std::size_t i = 0; i < images.size(); ++i) {
      const cv::Mat color = ReadImage(images[i], cv::IMREAD_COLOR);
      const cv::Mat descriptors = recognizer::ExtractSiftDescriptors(color, keypoint_options);
      total_descriptors += descriptors.rows;
      sample.Add(static_cast<int>(i), descriptors);
      progress.Update(static_cast<std::int64_t>(i + 1));
    }
  }
  const cv::Mat descriptors = sample.Take();
  if (descriptors.rows < options.words) {
    throw InputError("--words", std::to_string(options.words) + " words but only " +
                                    std::to_string(descriptors.rows) + " SIFT descriptors in " +
                                    std::to_string(images.size()) + " images");
  }
  std::string provenance = "posebench vocab: " + std::to_string(descriptors.rows) + " of " +
                           std::to_string(total_descriptors) + " SIFT descriptors from " +
                           std::to_string(images.size()) + " images under";
  // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on " " + std::string temporaries.
  for (const std::filesystem::path& dir : options.image_dirs) {
    provenance += ' ';
    provenance += dir.string();
  }
  provenance += "; seed " + std::to_string(options.seed);
  const recognizer::Vocabulary vocabulary = recognizer::Vocabulary::Build(
      descriptors, options.words, options.seed, std::move(provenance));
  vocabulary.Save(options.out);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (log != nullptr) {
    *log << "vocab: " << images.size() << " images, " << total_descriptors << " descriptors ("
         << descriptors.rows << " clustered), " << vocabulary.size() << " words, " << seconds
         << " s -> " << options.out.string() << "\n";
  }
}

}  // namespace posebench::pipelines
