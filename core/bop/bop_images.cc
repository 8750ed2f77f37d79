#include "core/bop/bop_images.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/bop/bop_dataset_internal.h"
#include "core/error.h"
#include "core/rgbd_frame.h"

namespace posebench::internal {

namespace fs = std::filesystem;

// OpenCV's default PNG settings (zlib level 1 with its RLE strategy and one fixed row filter),
// deterministic: 2 to 4 times faster than naming level 1 (which also resets the strategy and
// filters), at about the same size (measured on a 640x480 frame: color 10 vs 22 ms, depth 4 vs
// 9 ms, a mask 0.5 vs 2 ms).
std::string EncodePng(const cv::Mat& image) {
  std::vector<uchar> bytes;
  POSEBENCH_CHECK(cv::imencode(".png", image, bytes)) << "PNG encoding failed";
  return std::string(bytes.begin(), bytes.end());
}

std::uint16_t DepthToUnits(float depth_m, double depth_scale_mm) {
  if (!HasDepth(depth_m) || !std::isfinite(depth_m)) return 0;
  const double units = std::round(double(depth_m) * kMmPerM / depth_scale_mm);
  return units > 65535.0 ? 0 : static_cast<std::uint16_t>(units);
}

cv::Mat DepthToPng16(const cv::Mat& depth_m, double depth_scale_mm) {
  cv::Mat units(depth_m.size(), CV_16UC1);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* in = depth_m.ptr<float>(r);
    std::uint16_t* out = units.ptr<std::uint16_t>(r);
    for (int c = 0; c < depth_m.cols; ++c) out[c] = DepthToUnits(in[c], depth_scale_mm);
  }
  return units;
}

std::optional<cv::Size> PngSize(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[24];
  if (!in.read(reinterpret_cast<char*>(header), sizeof(header))) return std::nullopt;
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::memcmp(header, kSignature, 8) != 0 || std::memcmp(header + 12, "IHDR", 4) != 0)
    return std::nullopt;
  auto big_endian = [&](int offset) {
    return int(header[offset]) << 24 | int(header[offset + 1]) << 16 |
           int(header[offset + 2]) << 8 | int(header[offset + 3]);
  };
  return cv::Size(big_endian(16), big_endian(20));
}

}  // namespace posebench::internal
