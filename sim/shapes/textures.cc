#include "sim/shapes/textures.h"

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "core/error.h"
#include "core/random.h"

namespace posebench::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

}  // namespace

cv::Mat MakeCheckerTexture(int size_px, int cells, const cv::Vec3b& color_a,
                           const cv::Vec3b& color_b) {
  POSEBENCH_CHECK(size_px >= 1 && cells >= 1 && size_px % cells == 0)
      << "size_px must be a positive multiple of cells";
  cv::Mat texture(size_px, size_px, CV_8UC3);
  const int cell_px = size_px / cells;
  for (int row = 0; row < size_px; ++row)
    for (int col = 0; col < size_px; ++col)
      texture.at<cv::Vec3b>(row, col) =
          ((row / cell_px + col / cell_px) % 2 == 0) ? color_a : color_b;
  return texture;
}

cv::Mat MakeWoodTexture(int size_px) {
  cv::Mat image(size_px, size_px, CV_8UC3);
  for (int row = 0; row < size_px; ++row) {
    for (int col = 0; col < size_px; ++col) {
      const double u = static_cast<double>(col) / size_px, v = static_cast<double>(row) / size_px;
      const double bend =
          0.04 * std::sin(2 * kPi * (2 * u + 0.3)) + 0.02 * std::sin(2 * kPi * 7 * u);
      const double ring = 0.5 + 0.5 * std::sin(2 * kPi * 9 * (v + bend));
      const double grain = 0.5 + 0.5 * std::sin(2 * kPi * (61 * v + 3 * std::sin(2 * kPi * 5 * u)));
      const double shade = 0.75 + 0.17 * ring + 0.08 * grain;
      image.at<cv::Vec3b>(row, col) = cv::Vec3b(static_cast<uchar>(std::lround(95 * shade)),
                                                static_cast<uchar>(std::lround(150 * shade)),
                                                static_cast<uchar>(std::lround(205 * shade)));
    }
  }
  return image;
}

cv::Mat MakeTableTexture(std::uint64_t seed, cv::Vec3b base_bgr, int size_px) {
  std::mt19937_64 rng(seed);
  cv::Mat texture(size_px, size_px, CV_8UC3);
  const double phase = Uniform01(rng) * 6.28;
  for (int y = 0; y < texture.rows; ++y) {
    auto* row = texture.ptr<cv::Vec3b>(y);
    for (int x = 0; x < texture.cols; ++x) {
      const double grain = 0.85 + 0.15 * std::sin(0.09 * y + 0.8 * std::sin(0.013 * x + phase));
      const double speck = 0.9 + 0.1 * Uniform01(rng);
      for (int c = 0; c < 3; ++c)
        row[x][c] = cv::saturate_cast<std::uint8_t>(base_bgr[c] * grain * speck);
    }
  }
  for (int i = 0; i < 40; ++i) {
    const cv::Point center(int(Uniform01(rng) * size_px), int(Uniform01(rng) * size_px));
    const int radius = 4 + int(Uniform01(rng) * 18);
    const cv::Scalar color(Uniform01(rng) * 255, Uniform01(rng) * 255, Uniform01(rng) * 255);
    cv::circle(texture, center, radius, color, Uniform01(rng) < 0.5 ? -1 : 2, cv::LINE_8);
  }
  return texture;
}

}  // namespace posebench::sim
