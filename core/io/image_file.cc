#include "core/io/image_file.h"

#include <png.h>
#include <zlib.h>

#include <csetjmp>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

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

// libpng's callbacks for the decode check: errors are kept (not printed) and jump back; warnings
// about the image data are errors too (OpenCV would print them and decode a damaged image); other
// warnings (a color profile libpng dislikes) are harmless.
struct PngCheck {
  std::string_view bytes;
  size_t offset = 0;
  std::string error;
};

void OnPngError(png_structp png, png_const_charp message) {
  static_cast<PngCheck*>(png_get_error_ptr(png))->error = message;
  png_longjmp(png, 1);
}

void OnPngWarning(png_structp png, png_const_charp message) {
  if (std::strstr(message, "IDAT") || std::strstr(message, "CRC")) png_error(png, message);
}

void OnPngRead(png_structp png, png_bytep out, size_t count) {
  auto* check = static_cast<PngCheck*>(png_get_io_ptr(png));
  if (count > check->bytes.size() - check->offset) png_error(png, "the file ends early");
  std::memcpy(out, check->bytes.data() + check->offset, count);
  check->offset += count;
}

// The largest side of an image we decode: far beyond any texture or frame, and a bound on the
// memory a lying IHDR can ask for.
constexpr png_uint_32 kMaxPngSidePx = 16384;

// The cv::Mat type OpenCV's decoder gives for this PNG and these flags when libpng's rows are
// that Mat's rows unchanged (after png_set_bgr / png_set_swap, as OpenCV sets them), -1 for the
// other cases (palettes, transparency chunks, conversions between gray and color, 16 to 8 bits).
int DirectMatType(int color_type, int bit_depth, bool has_trns, int flags) {
  if (has_trns) return -1;
  const bool unchanged = flags == cv::IMREAD_UNCHANGED;
  const bool any_depth = unchanged || flags == cv::IMREAD_ANYDEPTH;
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth == 8 &&
      (any_depth || flags == cv::IMREAD_GRAYSCALE))
    return CV_8UC1;
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth == 16 && any_depth) return CV_16UC1;
  if (color_type == PNG_COLOR_TYPE_RGB && bit_depth == 8 &&
      (unchanged || flags == cv::IMREAD_COLOR))
    return CV_8UC3;
  if (color_type == PNG_COLOR_TYPE_RGB_ALPHA && bit_depth == 8 && unchanged) return CV_8UC4;
  return -1;
}

// Decodes a PNG with libpng itself and quiet handlers, so that a damaged stream is found here and
// not by OpenCV's decoder, which lets libpng print to stderr. The common cases (BOP's 8-bit color
// and gray, 16-bit depth) are decoded straight into `image`, as OpenCV would; the others are only
// checked, row by row into one buffer, and left empty for OpenCV (a second decode). Returns
// libpng's message, empty when the image decodes.
std::string DecodePngQuietly(std::string_view bytes, int flags, cv::Mat& image) {
  PngCheck check{bytes, 0, {}};
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, &check, OnPngError, OnPngWarning);
  if (!png) return "cannot start the PNG decoder";
  png_infop info = png_create_info_struct(png);
  std::vector<png_byte> row;  // before setjmp: nothing with a destructor is skipped by longjmp
  if (info && setjmp(png_jmpbuf(png)) == 0) {
    png_set_user_limits(png, kMaxPngSidePx, kMaxPngSidePx);
    png_set_read_fn(png, &check, OnPngRead);
    png_read_info(png, info);
    const png_uint_32 width = png_get_image_width(png, info);
    const png_uint_32 height = png_get_image_height(png, info);
    const int type = DirectMatType(png_get_color_type(png, info), png_get_bit_depth(png, info),
                                   png_get_valid(png, info, PNG_INFO_tRNS) != 0, flags);
    if (type == CV_8UC3 || type == CV_8UC4) png_set_bgr(png);
    if (type == CV_16UC1) png_set_swap(png);  // PNG is big-endian; the host is little-endian
    const int passes = png_set_interlace_handling(png);
    png_read_update_info(png, info);
    if (type >= 0) {
      image.create(int(height), int(width), type);
      // Each pass of an interlaced image fills its pixels into the same rows.
      for (int pass = 0; pass < passes; ++pass)
        for (png_uint_32 y = 0; y < height; ++y) png_read_row(png, image.ptr(int(y)), nullptr);
    } else {
      row.resize(png_get_rowbytes(png, info));
      for (int pass = 0; pass < passes; ++pass)
        for (png_uint_32 y = 0; y < height; ++y) png_read_row(png, row.data(), nullptr);
    }
    png_read_end(png, nullptr);
  } else if (check.error.empty()) {
    check.error = "cannot start the PNG decoder";
  }
  png_destroy_read_struct(&png, info ? &info : nullptr, nullptr);
  if (!check.error.empty()) image.release();
  return check.error;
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
  if (bytes.starts_with(kPngSignature)) {
    cv::Mat decoded;
    const std::string error = DecodePngQuietly(bytes, flags, decoded);
    if (!error.empty()) throw InputError(source, "PNG cannot be decoded: " + error);
    if (!decoded.empty()) return decoded;
  }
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
