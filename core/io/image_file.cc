#include "core/io/image_file.h"

#include <zlib.h>

#include <cstdint>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace posebench {
namespace {

constexpr std::string_view kPngSignature = "\x89PNG\r\n\x1a\n";

std::uint32_t BigEndian32(std::string_view bytes, size_t offset) {
  const auto byte = [&](size_t i) { return std::uint32_t(std::uint8_t(bytes[offset + i])); };
  return byte(0) << 24 | byte(1) << 16 | byte(2) << 8 | byte(3);
}

}  // namespace

void CheckPngStructure(std::string_view bytes, const std::filesystem::path& source) {
  if (!bytes.starts_with(kPngSignature)) return;
  size_t offset = kPngSignature.size();
  bool first = true;
  for (;;) {
    if (bytes.size() - offset < 12)
      throw InputError(source, "PNG ends early (no IEND chunk): the file is truncated");
    const std::uint32_t length = BigEndian32(bytes, offset);
    const std::string_view type = bytes.substr(offset + 4, 4);
    if (length > bytes.size() - offset - 12)
      throw InputError(source, "PNG chunk '" + std::string(type) + "' at byte " +
                                   std::to_string(offset) + " runs past the end of the file");
    if (first && type != "IHDR") throw InputError(source, "PNG does not start with IHDR");
    first = false;
    // The CRC covers the type and the data.
    const std::uint32_t crc =
        crc32(crc32(0, nullptr, 0), reinterpret_cast<const Bytef*>(bytes.data() + offset + 4),
              static_cast<uInt>(length + 4));
    if (crc != BigEndian32(bytes, offset + 8 + length))
      throw InputError(source, "PNG chunk '" + std::string(type) + "' at byte " +
                                   std::to_string(offset) + " is corrupt (CRC mismatch)");
    offset += 12 + size_t(length);
    if (type == "IEND") return;
  }
}

cv::Mat DecodeImage(std::string_view bytes, int flags, const std::filesystem::path& source) {
  if (bytes.empty()) throw InputError(source, "image file is empty");
  CheckPngStructure(bytes, source);
  const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  cv::Mat image;
  try {
    image = cv::imdecode(buffer, flags);
  } catch (const cv::Exception&) {
    image.release();
  }
  if (image.empty()) throw InputError(source, "not a readable image");
  return image;
}

cv::Mat ReadImage(const std::filesystem::path& path, int flags) {
  return DecodeImage(ReadFileContents(path), flags, path);
}

}  // namespace posebench
