#include "core/io/image_file.h"

#include <string>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace posebench {

cv::Mat ReadImage(const std::filesystem::path& path, int flags) {
  const std::string bytes = ReadFileContents(path);
  const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data()));
  cv::Mat image = cv::imdecode(buffer, flags);
  if (image.empty()) throw InputError(path, "not a readable image");
  return image;
}

}  // namespace posebench
