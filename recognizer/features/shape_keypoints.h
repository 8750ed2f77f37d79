#pragma once
// Keypoints from shape (issue 20 item 3): 6-DoF keypoints found in the depth alone, so that weakly
// textured faces and small objects vote too. PCL's ISS detector (Zhong 2009) picks points whose
// neighbourhood spreads unequally in three directions; SHOT's local reference frame (Tombari 2010)
// gives each a repeatable frame; the word is the local surface's shape index and curvedness
// (Koenderink & van Doorn 1992) at two radii, quantized on fixed bins: a vocabulary of shape that
// needs no training data. The votes go into the same mixtures as the SIFT keypoints' (as words
// after the vocabulary's and the global features'). See recognizer/README.md, "Shape keypoints".

#include <vector>

#include <opencv2/core.hpp>

#include "core/rgbd_frame.h"
#include "recognizer/features/keypoints.h"

namespace posebench::recognizer {

struct ShapeKeypointOptions {
  double voxel_m = 0.004;  // the cloud is voxel-sampled at this step (every 2nd pixel first)
  double salient_radius_m = 0.016;  // ISS: the neighbourhood whose scatter is analysed
  double non_max_radius_m =
      0.012;  // ISS: one keypoint per this radius (largest smallest eigenvalue)
  double gamma21 = 0.975, gamma32 = 0.975;  // ISS: eigenvalue ratios below these (not symmetric)
  int min_neighbors = 8;                    // ISS: neighbours within the salient radius
  double frame_radius_m = 0.025;            // SHOT's frame and the fine shape (quadric fit)
  double coarse_radius_m = 0.04;            // the coarse shape index
  // Flat places have no shape word: curvedness (RMS of the principal curvatures) below this.
  double min_curvedness_per_m = 8;    // radius of curvature 12.5 cm
  double max_curvedness_per_m = 160;  // top of the curvedness bins (radius 6 mm)
  int shape_bins = 8;                 // fine shape index in [-1, 1]
  int curvedness_bins = 4;            // log-spaced between the two limits
  int coarse_shape_bins = 4;          // coarse shape index in [-1, 1]
  double min_depth_m = 0.3, max_depth_m = 4.5;
  // Depth edges: no keypoint whose window of this width (pixels, odd) holds one (the SIFT
  // keypoints' step rule, KeypointOptions::max_depth_step_m, on a narrower window: the shape is
  // measured in 3-D, not in the window).
  int edge_window_px = 7;
  // Scenes (no mask): the support plane (features/support_plane.h) and the points within this of
  // it are removed first.
  double plane_distance_m = 0.01;
  // The vote's covariance (body perturbation in the keypoint frame): position, the tilt of the
  // frame's normal, and the turn about it (SHOT's x axis is the least repeatable).
  double sigma_position_m = 0.002;
  double sigma_tilt_deg = 6;
  double sigma_turn_deg = 10;
  int Words() const { return shape_bins * curvedness_bins * coarse_shape_bins; }
  void Check() const;  // throws InputError naming the field
};

struct ShapeKeypoint {
  int word = 0;  // in [0, options.Words())
  Keypoint6D keypoint;
};

// The shape keypoints of a frame (camera frame), inside mask when given (CV_8U, nonzero = object,
// frame-sized; the whole frame otherwise), in a deterministic order (the voxel grid's). Keypoints
// on depth edges (EstimateLocalSurface with `edges`'s step) and on flat places are dropped.
std::vector<ShapeKeypoint> ExtractShapeKeypoints(const RgbdFrame& frame,
                                                 const ShapeKeypointOptions& options,
                                                 const KeypointOptions& edges,
                                                 const cv::Mat& mask = {});

// The word of a local shape: principal curvatures (1/m, k1 >= k2, signed: positive where the
// surface bends toward the camera, as inside a bowl) at the frame radius, and the shape index at
// the coarse radius. -1 when flat.
int ShapeWord(double k1_per_m, double k2_per_m, double coarse_shape_index,
              const ShapeKeypointOptions& options);
// Koenderink's shape index in [-1, 1] of principal curvatures k1 >= k2.
double ShapeIndex(double k1_per_m, double k2_per_m);

}  // namespace posebench::recognizer
