#pragma once
// Base-color texture lookup (glTF UV, repeat wrap), shared by the renderer (sim/sensor/shading.h)
// and the recognizer's surface colors (recognizer/verify/surface.h).

#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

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

// The mipmap chain of a CV_8UC3 texture: level 0 is the texture itself (shared, not copied), each
// next level half the size (rounded up) by area averaging (OpenCV's INTER_AREA, a box filter),
// down to 1 x 1.
std::vector<cv::Mat> MipChain(const cv::Mat& texture_bgr);

// Trilinear lookup (bilinear in the two levels around `level`, blended; repeat wrap) at glTF UV;
// BGR in [0, 1]. Level <= 0 is the plain bilinear lookup of the texture (magnification).
inline cv::Vec3f SampleTrilinearRepeat(const std::vector<cv::Mat>& mips, float u, float v,
                                       float level) {
  const int last = static_cast<int>(mips.size()) - 1;
  if (!(level > 0) || last == 0) return SampleBilinearRepeat(mips[0], u, v);
  if (level >= static_cast<float>(last)) return SampleBilinearRepeat(mips[last], u, v);
  const int fine = static_cast<int>(level);
  const float t = level - static_cast<float>(fine);
  const cv::Vec3f a = SampleBilinearRepeat(mips[fine], u, v);
  if (t == 0) return a;
  return a * (1 - t) + SampleBilinearRepeat(mips[fine + 1], u, v) * t;
}

// log2 of the texels of a triangle's base-color texture per meter of its surface: the square root
// of its texel area over its metric area. Nullopt without a texture, UVs or area. The mip level
// of a footprint of f meters on it is this plus log2(f).
std::optional<double> Log2TexelsPerMeter(const Mesh& mesh, std::size_t triangle);

// BaseColorBgr averaged over a footprint of the surface (a width in meters, as a camera pixel
// sees it): the textures' mipmaps at the footprint's level. Holds the mesh's mip chains.
class BaseColorSampler {
 public:
  explicit BaseColorSampler(const Mesh& mesh);  // the mesh outlives the sampler
  cv::Vec3f At(std::size_t triangle, float w, float u, float v, double footprint_m) const;

 private:
  const Mesh* mesh_;
  std::vector<std::vector<cv::Mat>> mips_;  // per material; empty when untextured
};

}  // namespace posebench
