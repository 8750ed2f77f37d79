#pragma once
// Base-color texture lookup (glTF UV, repeat wrap), shared by the renderer (sim/sensor/shading.h)
// and the recognizer's surface colors (recognizer/verify/surface.h).

#include <cmath>
#include <cstdint>

#include <opencv2/core.hpp>

#include "core/mesh.h"

namespace posebench {

// floor for |x| < 2^31, without the library call that baseline x86-64 makes of std::floor.
inline float FloorSmall(float x) {
  if (!(std::abs(x) < 2147483520.0f)) return std::floor(x);
  const float truncated = static_cast<float>(static_cast<int>(x));
  return truncated > x ? truncated - 1.0f : truncated;
}

// Bilinear lookup in a CV_8UC3 texture at glTF UV (u, v) with repeat wrap; returns BGR in
// [0, 1]. Texel (col, row) covers u in [col, col + 1) / width (core/mesh.h), so its center is at
// u = (col + 0.5) / width and the lookup interpolates between texel centers.
inline cv::Vec3f SampleBilinearRepeat(const cv::Mat& texture_bgr, float u, float v) {
  const int width = texture_bgr.cols, height = texture_bgr.rows;
  // Wrap into [0, 1) first, so the integer parts below stay small.
  u -= FloorSmall(u);
  v -= FloorSmall(v);
  const float x = u * width - 0.5f, y = v * height - 0.5f;
  const float x_floor = FloorSmall(x), y_floor = FloorSmall(y);
  const float ax = x - x_floor, ay = y - y_floor;
  int x0 = static_cast<int>(x_floor), y0 = static_cast<int>(y_floor);
  int x1 = x0 + 1, y1 = y0 + 1;
  if (x0 < 0) x0 += width;
  if (y0 < 0) y0 += height;
  if (x1 >= width) x1 -= width;
  if (y1 >= height) y1 -= height;
  const cv::Vec3b* row0 = texture_bgr.ptr<cv::Vec3b>(y0);
  const cv::Vec3b* row1 = texture_bgr.ptr<cv::Vec3b>(y1);
  cv::Vec3f result;
  for (int c = 0; c < 3; ++c) {
    const float top = (1 - ax) * row0[x0][c] + ax * row0[x1][c];
    const float bottom = (1 - ax) * row1[x0][c] + ax * row1[x1][c];
    result[c] = ((1 - ay) * top + ay * bottom) * (1.0f / 255);
  }
  return result;
}

// The base color (BGR in [0, 1]) of a mesh at barycentric (w, u, v) of a triangle, as the
// renderer shades it: the material's factor times its texture, or times the vertex colors.
cv::Vec3f BaseColorBgr(const Mesh& mesh, std::size_t triangle, float w, float u, float v);

}  // namespace posebench
