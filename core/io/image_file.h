#pragma once
// Reading an image file through OpenCV, with the errors the rest of the project expects: every
// failure is one InputError naming the file, and nothing reaches stderr on the way. (OpenCV's PNG
// decoder lets libpng print "libpng error: ..." itself before it fails, so a PNG's chunks and CRCs
// are checked first and then it is decoded by libpng with quiet error handlers: the common
// formats straight into the cv::Mat OpenCV would give, the others checked and then decoded by
// OpenCV.)

#include <cstddef>
#include <filesystem>
#include <string_view>

#include <opencv2/core.hpp>

namespace posebench {

// The image at path, decoded with cv::imdecode flags (cv::IMREAD_COLOR, IMREAD_ANYDEPTH, ...).
// Throws InputError naming the file when it cannot be read or decoded.
cv::Mat ReadImage(const std::filesystem::path& path, int flags);

// The same for encoded bytes already in memory (an embedded texture); `source` names them in
// errors (the file and what inside it).
cv::Mat DecodeImage(std::string_view bytes, int flags, const std::filesystem::path& source);

// Throws InputError naming source when PNG bytes are not whole: a chunk running past the end, a
// chunk whose CRC does not match, no IHDR first or no IEND. Bytes without the PNG signature
// pass (they are not PNG).
void CheckPngStructure(std::string_view bytes, const std::filesystem::path& source);

}  // namespace posebench
