#include "recognizer/features/organized_cloud.h"

#include <cmath>
#include <limits>

#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include "core/error.h"
#include "core/rgbd_frame.h"

namespace posebench::recognizer {

OrganizedCloud ComputeOrganizedCloud(const cv::Mat& depth, const CameraIntrinsics& intrinsics,
                                     double min_depth_m, double max_depth_m) {
  POSEBENCH_CHECK(depth.type() == CV_32F);
  pcl::PointCloud<pcl::PointXYZ>::Ptr organized(new pcl::PointCloud<pcl::PointXYZ>);
  organized->width = std::uint32_t(depth.cols);
  organized->height = std::uint32_t(depth.rows);
  organized->is_dense = false;
  organized->points.resize(std::size_t(depth.cols) * std::size_t(depth.rows));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const float z = depth.at<float>(v, u);
      pcl::PointXYZ& p =
          organized->points[std::size_t(v) * std::size_t(depth.cols) + std::size_t(u)];
      if (!HasDepth(z) || z < min_depth_m || z > max_depth_m) {
        p.x = p.y = p.z = nan;
        continue;
      }
      const Eigen::Vector3d x = intrinsics.Unproject({double(u), double(v)}, z);
      p.x = float(x.x());
      p.y = float(x.y());
      p.z = float(x.z());
    }
  pcl::PointCloud<pcl::Normal> normals;
  pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> estimation;
  estimation.setNormalEstimationMethod(estimation.AVERAGE_3D_GRADIENT);
  estimation.setMaxDepthChangeFactor(0.02f);
  estimation.setNormalSmoothingSize(10.0f);
  estimation.setInputCloud(organized);
  estimation.compute(normals);

  OrganizedCloud out;
  out.width = depth.cols;
  out.height = depth.rows;
  const std::size_t count = organized->points.size();
  out.points.resize(count);
  out.normals.assign(count, Eigen::Vector3f::Constant(nan));
  out.valid.assign(count, 0);
  for (std::size_t i = 0; i < count; ++i) {
    const pcl::PointXYZ& p = organized->points[i];
    const pcl::Normal& n = normals.points[i];
    out.points[i] = Eigen::Vector3f(p.x, p.y, p.z);
    if (!std::isfinite(p.z) || !std::isfinite(n.normal_x) || !std::isfinite(n.normal_y) ||
        !std::isfinite(n.normal_z))
      continue;
    Eigen::Vector3f normal(n.normal_x, n.normal_y, n.normal_z);
    if (normal.dot(out.points[i]) > 0) normal = -normal;  // toward the camera
    out.normals[i] = normal;
    out.valid[i] = 1;
  }
  return out;
}

}  // namespace posebench::recognizer
