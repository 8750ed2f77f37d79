#include "core/bop/stage_timing.h"

#include <cstdio>
#include <set>
#include <string>
#include <utility>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/json_field.h"

namespace posebench {
namespace {

constexpr const char* kFormat = "posebench stage timing 1";

// The figures of an image, in file order, with their members.
constexpr std::pair<const char*, double ImageStageTiming::*> kFigures[] = {
    {"features_s", &ImageStageTiming::features_s},
    {"integration_s", &ImageStageTiming::integration_s},
    {"recognition_s", &ImageStageTiming::recognition_s},
    {"correlation_cpu_s", &ImageStageTiming::correlation_cpu_s},
    {"modes_cpu_s", &ImageStageTiming::modes_cpu_s},
    {"verification_cpu_s", &ImageStageTiming::verification_cpu_s},
};
constexpr const char* kOptionalFigure = "verification_cpu_s";

std::string FormatSeconds(double seconds) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.6f", seconds);
  return buffer;
}

}  // namespace

std::filesystem::path StageTimingPathFor(const std::filesystem::path& results_csv) {
  std::filesystem::path path = results_csv;
  return path.replace_filename(results_csv.stem().string() + "_stages.json");
}

void WriteStageTiming(const std::filesystem::path& path, std::span<const ImageStageTiming> images) {
  // Written by hand, one image per line, so the bytes do not depend on nlohmann's float output.
  std::string text = std::string("{\"format\": \"") + kFormat + "\",\n \"images\": [";
  for (std::size_t i = 0; i < images.size(); ++i) {
    const ImageStageTiming& image = images[i];
    text += i == 0 ? "\n  " : ",\n  ";
    text += "{\"scene_id\": " + std::to_string(image.scene_id) +
            ", \"im_id\": " + std::to_string(image.im_id);
    for (const auto& [key, member] : kFigures) {
      text += ", \"";
      text += key;
      text += "\": " + FormatSeconds(image.*member);
    }
    text += "}";
  }
  text += "]}\n";
  WriteFileAtomically(path, text);
}

std::vector<ImageStageTiming> ReadStageTiming(const std::filesystem::path& path) {
  const nlohmann::json json = ParseJsonFile(path);
  const JsonField root(json, path, "");
  root.CheckKeys({"format", "images"});
  const JsonField format = root.Get("format");
  if (format.String() != kFormat)
    format.Fail(std::string("unknown format '") + format.String() + "' (expected '" + kFormat +
                "')");
  const JsonField list = root.Get("images");
  std::vector<ImageStageTiming> images;
  std::set<std::pair<int, int>> seen;
  for (std::size_t i = 0; i < list.ArraySize(); ++i) {
    const JsonField entry = list.At(i);
    entry.CheckKeys({"scene_id", "im_id", "features_s", "integration_s", "recognition_s",
                     "correlation_cpu_s", "modes_cpu_s", "verification_cpu_s"});
    ImageStageTiming image;
    image.scene_id = entry.Get("scene_id").Int();
    image.im_id = entry.Get("im_id").Int();
    if (image.scene_id < 0) entry.Get("scene_id").Fail("must be >= 0");
    if (image.im_id < 0) entry.Get("im_id").Fail("must be >= 0");
    for (const auto& [key, member] : kFigures) {
      if (std::string_view(key) == kOptionalFigure && !entry.Has(key)) continue;
      const JsonField field = entry.Get(key);
      image.*member = field.Number();
      if (image.*member < 0) field.Fail("must be >= 0 seconds");
    }
    if (!seen.insert({image.scene_id, image.im_id}).second)
      entry.Fail("image " + std::to_string(image.im_id) + " of scene " +
                 std::to_string(image.scene_id) + " is listed twice");
    images.push_back(image);
  }
  return images;
}

StageTimingSummary SummarizeStageTiming(std::span<const ImageStageTiming> images) {
  StageTimingSummary s;
  for (const ImageStageTiming& image : images) {
    ++s.images;
    s.mean_features_s += image.features_s;
    s.mean_integration_s += image.integration_s;
    if (image.recognition_s > 0) {
      ++s.recognitions;
      s.mean_recognition_s += image.recognition_s;
      s.mean_correlation_cpu_s += image.correlation_cpu_s;
      s.mean_modes_cpu_s += image.modes_cpu_s;
      s.mean_verification_cpu_s += image.verification_cpu_s;
    }
  }
  if (s.images > 0) {
    s.mean_features_s /= s.images;
    s.mean_integration_s /= s.images;
  }
  if (s.recognitions > 0) {
    s.mean_recognition_s /= s.recognitions;
    s.mean_correlation_cpu_s /= s.recognitions;
    s.mean_modes_cpu_s /= s.recognitions;
    s.mean_verification_cpu_s /= s.recognitions;
  }
  return s;
}

}  // namespace posebench
