#pragma once
// Seed 003's sampling and grouping (sec. 3.1): farthest point sampling of keypoints, the sphere
// of radius r around each, n points per sphere (FPS above n, repeated random sampling below),
// and the per-sphere normalized point features of sec. 3.2.

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "recognizer/features/organized_cloud.h"

namespace posebench::recognizer {

// The features of one point: x y z (minus the keypoint, over r: the unit ball), r g b (0..1), the
// unit normal, all in the camera frame.
inline constexpr int kLiuPointFeatures = 9;

// Farthest point sampling: `count` indices of `points` (all of them when fewer), starting at
// `start`; each next one the point farthest from those chosen, ties to the lowest index.
std::vector<int> FarthestPointSample(std::span<const Eigen::Vector3f> points, int count,
                                     int start = 0);

// `count` distinct indices of [0, size) drawn uniformly (all when fewer), in drawn order: the
// paper's random sampling (RS) baseline.
std::vector<int> RandomSample(int size, int count, std::uint64_t seed);

// The keypoint candidates of a view: valid pixels (and, when `keep` is given, pixels with
// keep != 0, CV_8U) on a grid of every `stride_px`-th row and column, row-major.
std::vector<int> KeypointCandidates(const OrganizedCloud& cloud, const cv::Mat& keep,
                                    int stride_px);

// The valid pixels (and keep != 0 when given) whose points lie within radius_m of the point at
// pixel `center`, row-major; every `stride_px`-th row and column of the image window the ball
// projects into (stride 1: exactly the ball's points of the view).
std::vector<int> GroupSphere(const OrganizedCloud& cloud, const CameraIntrinsics& intrinsics,
                             const cv::Mat& keep, int center, float radius_m, int stride_px);

// The sphere's features, count x kLiuPointFeatures floats appended to `out`; returns count.
// More than n points: n by FPS (starting at the keypoint). Fewer: with `fill`, every point once,
// then the rest drawn with replacement (repeated RS, seeded), so count = n; without it the points
// as they are (the encoder's descriptor is the same: it is a function of the point set).
int AppendSphereFeatures(const OrganizedCloud& cloud, const cv::Mat& color_bgr,
                         std::span<const int> pixels, int center, float radius_m, int n, bool fill,
                         std::uint64_t seed, std::vector<float>* out);

// Rotates features (count x kLiuPointFeatures): positions and normals turn, colors stay.
void RotateSphereFeatures(std::span<float> features, const Eigen::Matrix3f& rotation);

// Rotates features (count x kLiuPointFeatures) by angle_rad about the camera's optical axis: what
// the view of a camera turned about its axis gives; positions and normals turn, colors stay.
void RotateAboutOpticalAxis(std::span<float> features, double angle_rad);

}  // namespace posebench::recognizer
