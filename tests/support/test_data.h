#pragma once
// Synthetic inputs shared by tests: random images and a textured box mesh.

#include <random>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/mesh.h"

namespace posebench::testing {

// An image of the given size and OpenCV type with uniformly random values (0..255).
cv::Mat RandomImage(std::mt19937_64& rng, int rows, int cols, int type);

// The largest absolute difference between two images of the same size and type.
double MaxAbsDifference(const cv::Mat& a, const cv::Mat& b);

// An axis-aligned box from min_m to max_m with 4 vertices per face (so UVs can differ per face),
// counter-clockwise from outside, each face mapping the whole texture.
Mesh MakeTexturedBox(const Eigen::Vector3f& min_m, const Eigen::Vector3f& max_m,
                     const cv::Mat& texture_bgr);

}  // namespace posebench::testing
