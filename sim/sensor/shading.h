#pragma once
// Surface color for the ray caster: base-color texture lookup and Lambertian shading. Colors
// are multiplied in the textures' own (sRGB) 8-bit space, as simple renderers do.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/texture.h"

namespace posebench::sim {

// The texture lookup is core's (core/texture.h): the recognizer samples model colors with it too.
using ::posebench::FloorSmall;
using ::posebench::SampleBilinearRepeat;

// The mipmap chain of a CV_8UC3 texture: level 0 is the texture itself (shared, not copied), each
// next level half the size (rounded up) by area averaging (OpenCV's INTER_AREA, a box filter),
// down to 1 x 1.
inline std::vector<cv::Mat> MipChain(const cv::Mat& texture_bgr) {
  std::vector<cv::Mat> levels{texture_bgr};
  while (levels.back().cols > 1 || levels.back().rows > 1) {
    const cv::Mat& last = levels.back();
    cv::Mat next;
    cv::resize(last, next,
               cv::Size(std::max(1, (last.cols + 1) / 2), std::max(1, (last.rows + 1) / 2)), 0, 0,
               cv::INTER_AREA);
    levels.push_back(next);
  }
  return levels;
}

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

}  // namespace posebench::sim
