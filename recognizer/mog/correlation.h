#pragma once
// Cross-correlation of two pose mixtures (seed 000 section 2.2, algorithms.md C1 and C3): the
// mixture of object poses world_from_object at which an object model's keypoint mixture lines up
// with a scene's keypoint mixture of the same visual word.

#include <vector>

#include "recognizer/mog/mixture.h"

namespace posebench::recognizer {

struct CorrelationOptions {
  double min_relative_peak = 1e-3;  // [0, 1): drop hypotheses whose peak weight*density-at-mean is
                                    // below this fraction of the largest
  int max_hypotheses = 20000;       // >= 1: keep at most this many (highest peaks), per Prune call
  void Check() const;               // throws InputError naming the bad field
};

// Appends to *hypotheses the cross-correlation of an object model's mixture (object_from_keypoint)
// and a scene's mixture of the same word (world_from_keypoint): for every pair (m, s), in the order
// m-major then s, a component with mean X = mu_s * mu_m^-1 (world_from_object), weight w_m * w_s
// and covariance
//   kMopg:  S_s + Ad(X) S_m Ad(X)^T      (C3, left perturbations)
//   kMog6d: S_s + S_m                   (C1: the Euclidean closed form)
// Both mixtures must be of the same kind (CheckError otherwise).
void CrossCorrelate(const PoseMixture& model, const PoseMixture& scene,
                    std::vector<PoseGaussian>* hypotheses);

// The peak value weight * N(mean; mean, covariance) = weight / sqrt((2 pi)^6 |covariance|).
double PeakValue(const PoseGaussian& gaussian);

// Drops negligible components (options) so the cost stays bounded. The survivors are sorted by
// decreasing peak, ties by their previous position, so the result is deterministic.
void PruneHypotheses(MixtureKind kind, const CorrelationOptions& options,
                     std::vector<PoseGaussian>* hypotheses);

}  // namespace posebench::recognizer
