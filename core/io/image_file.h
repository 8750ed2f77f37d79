#pragma once
// Reading an image file through OpenCV, with the errors the rest of the project expects.

#include <filesystem>

#include <opencv2/core.hpp>

namespace posebench {

// The image at path, decoded with cv::imdecode flags (cv::IMREAD_COLOR, IMREAD_ANYDEPTH, ...).
// Throws InputError naming the file when it cannot be read or decoded.
cv::Mat ReadImage(const std::filesystem::path& path, int flags);

}  // namespace posebench
