#include "core/io/pcd.h"

#include <cstdint>
#include <cstring>
#include <limits>
#include <sstream>

#include <Eigen/Core>

namespace posebench {

std::string EncodePcd(const RgbdFrame& frame, const cv::Mat& normals_in_cam) {
  const cv::Mat& depth = frame.depth_m;
  const cv::Mat& color = frame.color_bgr;
  const CameraIntrinsics& k = frame.intrinsics;
  std::string data;
  int count = 0;
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.at<float>(v, u);
      if (!HasDepth(z)) continue;
      const Eigen::Vector3d p = k.Unproject(Eigen::Vector2d(u, v), z);
      const cv::Vec3b bgr = color.at<cv::Vec3b>(v, u);
      constexpr float kUnknown = std::numeric_limits<float>::quiet_NaN();
      cv::Vec3f n =
          normals_in_cam.empty() ? cv::Vec3f(0, 0, 0) : normals_in_cam.at<cv::Vec3f>(v, u);
      if (n == cv::Vec3f(0, 0, 0)) n = cv::Vec3f(kUnknown, kUnknown, kUnknown);
      const std::uint32_t rgb =
          (std::uint32_t(bgr[2]) << 16) | (std::uint32_t(bgr[1]) << 8) | bgr[0];
      float values[7] = {float(p.x()), float(p.y()), float(p.z()), 0.0f, n[0], n[1], n[2]};
      std::memcpy(&values[3], &rgb, 4);
      data.append(reinterpret_cast<const char*>(values), sizeof(values));
      ++count;
    }
  }
  std::ostringstream header;
  header << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
         << "FIELDS x y z rgb normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4 4\n"
         << "TYPE F F F F F F F\nCOUNT 1 1 1 1 1 1 1\nWIDTH " << count << "\nHEIGHT 1\n"
         << "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << count << "\nDATA binary\n";
  std::string file = header.str();
  file.append(data);
  return file;
}

}  // namespace posebench
