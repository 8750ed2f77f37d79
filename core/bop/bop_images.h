#pragma once
// Internal to core/bop: the dataset's PNG images (rgb, depth in BOP's uint16 units, masks).

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace posebench::internal {

// The PNG file's bytes of an image, deterministic for a given image.
std::string EncodePng(const cv::Mat& image);

// Depth to BOP units; depths outside the uint16 range become 0 ("no return"), as a sensor
// beyond its range would report, rather than a wrong distance.
std::uint16_t DepthToUnits(float depth_m, double depth_scale_mm);
// A CV_32F depth map in meters as the CV_16U image of the depth PNG (DepthToUnits per pixel).
cv::Mat DepthToPng16(const cv::Mat& depth_m, double depth_scale_mm);

// Width and height from a PNG's IHDR chunk, without decoding it; nullopt when the file is missing
// or not a PNG.
std::optional<cv::Size> PngSize(const std::filesystem::path& path);

}  // namespace posebench::internal
