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

// The hypothesis of one (model, scene) pair, weight w_m * w_s (see CrossCorrelate).
PoseGaussian PairHypothesis(MixtureKind kind, const PoseGaussian& m,
                            const Pose& keypoint_from_object, const PoseGaussian& s) {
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
  return h;
}

double LogDet6(const Matrix6d& covariance) {
  const Eigen::LLT<Matrix6d> llt(covariance);
  POSEBENCH_CHECK(llt.info() == Eigen::Success) << "covariance is not positive definite";
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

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
    for (const PoseGaussian& s : scene.components())
      hypotheses->push_back(PairHypothesis(kind, m, keypoint_from_object, s));
  }
}

double PeakValue(const PoseGaussian& gaussian) {
  return gaussian.weight * std::exp(-0.5 * (6 * kLog2Pi + LogDet6(gaussian.covariance)));
}

namespace {

// PruneHypotheses with the peaks already known; `peaks` is kept parallel to `hypotheses`.
void PruneWithPeaks(const CorrelationOptions& options, std::vector<PoseGaussian>* hypotheses,
                    std::vector<double>* peaks) {
  const int n = static_cast<int>(hypotheses->size());
  if (n == 0) return;
  const std::vector<double>& p = *peaks;
  const double max_peak = *std::max_element(p.begin(), p.end());
  const double threshold = options.min_relative_peak * max_peak;
  std::vector<int> order;
  order.reserve(n);
  for (int i = 0; i < n; ++i) {
    if (p[i] >= threshold) order.push_back(i);
  }
  // Index as the tie-break makes the order total, hence independent of the sort algorithm.
  auto higher = [&p](int a, int b) { return p[a] > p[b] || (p[a] == p[b] && a < b); };
  if (static_cast<int>(order.size()) > options.max_hypotheses) {
    std::nth_element(order.begin(), order.begin() + options.max_hypotheses, order.end(), higher);
    order.resize(options.max_hypotheses);
  }
  std::sort(order.begin(), order.end(), higher);
  std::vector<PoseGaussian> kept;
  std::vector<double> kept_peaks;
  kept.reserve(order.size());
  kept_peaks.reserve(order.size());
  for (int i : order) {
    kept.push_back((*hypotheses)[i]);
    kept_peaks.push_back(p[i]);
  }
  *hypotheses = std::move(kept);
  *peaks = std::move(kept_peaks);
}

double RootDet6(const Matrix6d& covariance) { return std::exp(LogDet6(covariance) / 6.0); }

}  // namespace

void PruneHypotheses(MixtureKind /*kind: the peak value is the same in both charts*/,
                     const CorrelationOptions& options, std::vector<PoseGaussian>* hypotheses) {
  POSEBENCH_CHECK(hypotheses != nullptr) << "no output vector";
  options.Check();
  std::vector<double> peaks(hypotheses->size());
  for (std::size_t i = 0; i < hypotheses->size(); ++i) peaks[i] = PeakValue((*hypotheses)[i]);
  PruneWithPeaks(options, hypotheses, &peaks);
}

HypothesisCollector::HypothesisCollector(MixtureKind kind, const CorrelationOptions& options)
    : kind_(kind), options_(options) {
  options_.Check();
}

void HypothesisCollector::Add(const PoseMixture& model, const PoseMixture& scene,
                              double weight_scale) {
  POSEBENCH_CHECK(model.kind() == kind_ && scene.kind() == kind_)
      << "cross-correlation of mixtures of another kind than the collector's";
  const auto& ms = model.components();
  const auto& ss = scene.components();
  pairs_ += (long long)ms.size() * (long long)ss.size();
  model_root_det_.resize(ms.size());
  scene_root_det_.resize(ss.size());
  for (std::size_t i = 0; i < ms.size(); ++i) model_root_det_[i] = RootDet6(ms[i].covariance);
  for (std::size_t j = 0; j < ss.size(); ++j) scene_root_det_[j] = RootDet6(ss[j].covariance);
  const double inv_norm = std::exp(-3.0 * kLog2Pi);  // (2 pi)^-3
  // Rounding in the bound and in PeakValue is far below this margin.
  constexpr double kMargin = 1.0 + 1e-6;
  for (std::size_t i = 0; i < ms.size(); ++i) {
    const PoseGaussian& m = ms[i];
    const Pose keypoint_from_object = m.mean.Inverse();
    for (std::size_t j = 0; j < ss.size(); ++j) {
      const PoseGaussian& s = ss[j];
      const double weight = m.weight * s.weight * weight_scale;
      const double root = model_root_det_[i] + scene_root_det_[j];
      if (weight * inv_norm / (root * root * root) * kMargin < cutoff_) continue;
      ++evaluated_;
      PoseGaussian h = PairHypothesis(kind_, m, keypoint_from_object, s);
      h.weight *= weight_scale;  // the same product as `weight`, in CrossCorrelate's order
      const double peak = PeakValue(h);
      hypotheses_.push_back(h);
      peaks_.push_back(peak);
      if (peak > max_peak_) {
        max_peak_ = peak;
        cutoff_ = std::max(cutoff_, options_.min_relative_peak * max_peak_);
      }
      if (int(hypotheses_.size()) >= 2 * options_.max_hypotheses) Compact();
    }
  }
}

void HypothesisCollector::Compact() {
  PruneWithPeaks(options_, &hypotheses_, &peaks_);
  // Sorted by decreasing peak: with max_hypotheses kept, none below the last can be kept later.
  if (int(peaks_.size()) == options_.max_hypotheses) cutoff_ = std::max(cutoff_, peaks_.back());
}

std::vector<PoseGaussian> HypothesisCollector::Take() {
  PruneWithPeaks(options_, &hypotheses_, &peaks_);
  peaks_.clear();
  return std::move(hypotheses_);
}

}  // namespace posebench::recognizer
