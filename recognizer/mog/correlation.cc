#include "recognizer/mog/correlation.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <string>

#include <Eigen/Cholesky>

#include "core/error.h"

namespace posebench::recognizer {
namespace {
constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)
}  // namespace

void CorrelationOptions::Check() const {
  if (!(min_relative_peak >= 0 && min_relative_peak < 1)) {
    std::ostringstream s;
    s << "CorrelationOptions.min_relative_peak must be in [0, 1), got " << min_relative_peak;
    throw InputError(s.str());
  }
  if (max_hypotheses < 1) {
    throw InputError("CorrelationOptions.max_hypotheses must be >= 1, got " +
                     std::to_string(max_hypotheses));
  }
}

void CrossCorrelate(const PoseMixture& model, const PoseMixture& scene,
                    std::vector<PoseGaussian>* hypotheses) {
  POSEBENCH_CHECK(hypotheses != nullptr) << "no output vector";
  POSEBENCH_CHECK(model.kind() == scene.kind())
      << "cross-correlation of a " << MixtureKindName(model.kind()) << " model with a "
      << MixtureKindName(scene.kind()) << " scene";
  const MixtureKind kind = model.kind();
  hypotheses->reserve(hypotheses->size() + model.components().size() * scene.components().size());
  for (const PoseGaussian& m : model.components()) {
    const Pose keypoint_from_object = m.mean.Inverse();
    for (const PoseGaussian& s : scene.components()) {
      PoseGaussian h;
      h.weight = m.weight * s.weight;
      h.mean = s.mean * keypoint_from_object;
      if (kind == MixtureKind::kMopg) {
        // Exp(e_s) mu_s mu_m^-1 Exp(-e_m) = Exp(e_s - Ad(X) e_m) X to first order.
        const Matrix6d ad = h.mean.Adjoint();
        h.covariance = s.covariance + ad * m.covariance * ad.transpose();
        h.covariance = 0.5 * (h.covariance + h.covariance.transpose());
      } else {
        h.covariance = s.covariance + m.covariance;
      }
      hypotheses->push_back(h);
    }
  }
}

double PeakValue(const PoseGaussian& gaussian) {
  const Eigen::LLT<Matrix6d> llt(gaussian.covariance);
  POSEBENCH_CHECK(llt.info() == Eigen::Success) << "covariance is not positive definite";
  const double log_det = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  return gaussian.weight * std::exp(-0.5 * (6 * kLog2Pi + log_det));
}

void PruneHypotheses(MixtureKind /*kind: the peak value is the same in both charts*/,
                     const CorrelationOptions& options, std::vector<PoseGaussian>* hypotheses) {
  POSEBENCH_CHECK(hypotheses != nullptr) << "no output vector";
  options.Check();
  const int n = static_cast<int>(hypotheses->size());
  if (n == 0) return;
  std::vector<double> peaks(n);
  double max_peak = 0;
  for (int i = 0; i < n; ++i) {
    peaks[i] = PeakValue((*hypotheses)[i]);
    max_peak = std::max(max_peak, peaks[i]);
  }
  const double threshold = options.min_relative_peak * max_peak;
  std::vector<int> order;
  order.reserve(n);
  for (int i = 0; i < n; ++i) {
    if (peaks[i] >= threshold) order.push_back(i);
  }
  // Index as the tie-break makes the order total, hence independent of the sort algorithm.
  auto higher = [&peaks](int a, int b) { return peaks[a] > peaks[b] || (peaks[a] == peaks[b] && a < b); };
  if (static_cast<int>(order.size()) > options.max_hypotheses) {
    std::nth_element(order.begin(), order.begin() + options.max_hypotheses, order.end(), higher);
    order.resize(options.max_hypotheses);
  }
  std::sort(order.begin(), order.end(), higher);
  std::vector<PoseGaussian> kept;
  kept.reserve(order.size());
  for (int i : order) kept.push_back((*hypotheses)[i]);
  *hypotheses = std::move(kept);
}

}  // namespace posebench::recognizer
