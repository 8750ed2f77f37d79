#include "recognizer/mog/modes.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <numbers>
#include <sstream>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/random.h"

namespace posebench::recognizer {
namespace {

constexpr double kLog2Pi = 1.8378770664093453;  // log(2 pi)
// GMmodes drops components lighter than this fraction of the heaviest before starting.
constexpr double kMinStartWeightFraction = 0.01;
// Step halvings tried when a fixed-point step lowers the density (no convergence proof is known
// for heteroscedastic full covariances, algorithms.md B).
constexpr int kMaxStepHalvings = 8;

// What each evaluation needs per component. The cheap parts are computed for every component up
// front; the precisions only for those a climb reaches (most are never within reach of a start).
struct Prepared {
  double log_coefficient = 0;  // log(w / sqrt((2 pi)^6 |S|))
  Pose mean;
  Pose mean_inverse;             // kMopg: Log(x * mu^-1)
  Vector6d mean_vector;          // kMog6d only: v(mu)
  double max_rotation_var = -1;  // largest eigenvalue of the rotation block, rad^2; -1 = not yet
};

// A cheap reject before the 6-D residual: the Mahalanobis distance is at least the rotation
// block's, which is at least theta^2 / max eigenvalue of that block (theta = 2 acos|q_x . q_mu|).
// Components whose rotation residual alone puts them beyond kRejectMahalanobis2 contribute below
// exp(-kReject / 2): below this |q_x . q_mu| they are left out.
double MinAbsQuaternionDot(double max_rotation_var);

// The precisions of a component, computed when a climb first reaches it.
struct Precisions {
  Matrix6d precision;                  // S^-1
  Eigen::Matrix3d rotation_precision;  // (S_rr)^-1: the rotation residual's marginal
};

constexpr double kRejectMahalanobis2 = 50.0;  // exp(-25) ~ 1e-11 of the component's peak

double MinAbsQuaternionDot(double max_rotation_var) {
  const double max_angle = std::sqrt(kRejectMahalanobis2 * std::max(max_rotation_var, 0.0));
  return max_angle >= std::numbers::pi ? -1.0 : std::cos(0.5 * max_angle);
}

// A map from 64-bit cell keys to dense slots 0, 1, 2, ... in order of first insertion, by open
// addressing (std::unordered_map allocates a node per cell; these maps take thousands of cells
// per mode search).
class CellTable {
 public:
  explicit CellTable(std::size_t expected) {
    std::size_t capacity = 16;
    while (capacity < 2 * expected) capacity *= 2;
    keys_.assign(capacity, 0);
    slots_.assign(capacity, -1);
    mask_ = capacity - 1;
  }
  // The key's slot, a new one (size() before the call) if it was not there.
  int Insert(std::uint64_t key) {
    std::size_t at = Hash(key) & mask_;
    while (slots_[at] >= 0 && keys_[at] != key) at = (at + 1) & mask_;
    if (slots_[at] < 0) {
      if (2 * static_cast<std::size_t>(size_ + 1) > keys_.size()) Grow();
      at = Hash(key) & mask_;
      while (slots_[at] >= 0) at = (at + 1) & mask_;
      keys_[at] = key;
      slots_[at] = size_++;
    }
    return slots_[at];
  }
  int Find(std::uint64_t key) const {  // -1 if absent
    for (std::size_t at = Hash(key) & mask_;; at = (at + 1) & mask_) {
      if (slots_[at] < 0) return -1;
      if (keys_[at] == key) return slots_[at];
    }
  }
  int size() const { return size_; }

 private:
  static std::size_t Hash(std::uint64_t key) { return static_cast<std::size_t>(Mix64(key)); }
  void Grow() {
    std::vector<std::uint64_t> keys = std::move(keys_);
    std::vector<int> slots = std::move(slots_);
    keys_.assign(2 * keys.size(), 0);
    slots_.assign(2 * keys.size(), -1);
    mask_ = keys_.size() - 1;
    for (std::size_t k = 0; k < keys.size(); ++k) {
      if (slots[k] < 0) continue;
      std::size_t at = Hash(keys[k]) & mask_;
      while (slots_[at] >= 0) at = (at + 1) & mask_;
      keys_[at] = keys[k];
      slots_[at] = slots[k];
    }
  }
  std::vector<std::uint64_t> keys_;
  std::vector<int> slots_;  // -1 = empty
  std::size_t mask_ = 0;
  int size_ = 0;
};

// Components sorted by the grid cell of their mean translation, so that the components of a cell
// are contiguous (with their translations and rotations side by side for the first tests); a
// query visits the 27 cells around the point, so only nearby components are touched.
class TranslationGrid {
 public:
  TranslationGrid(const std::vector<Prepared>& components, double cell_m)
      : cell_m_(cell_m), cells_(components.size()) {
    // Counting sort by cell: a cell's components stay in index order (deterministic).
    const int n = static_cast<int>(components.size());
    std::vector<int> slot(n);
    std::vector<int> counts;
    for (int i = 0; i < n; ++i) {
      slot[i] = cells_.Insert(Key(Cell(components[i].mean.translation())));
      if (slot[i] == int(counts.size())) counts.push_back(0);
      ++counts[slot[i]];
    }
    begin_.assign(counts.size() + 1, 0);
    for (std::size_t c = 0; c < counts.size(); ++c) begin_[c + 1] = begin_[c] + counts[c];
    entries_.resize(n);
    std::vector<int> next(begin_.begin(), begin_.end() - 1);
    for (int i = 0; i < n; ++i) {
      const Prepared& p = components[i];
      entries_[next[slot[i]]++] = {p.mean.translation(), p.mean.rotation().coeffs(),
                                   std::numeric_limits<double>::quiet_NaN(), i};
    }
  }
  // Indices of components within radius_m of point and (kMopg, when rotation is given) not
  // beyond the rotation bound, cell by cell in a fixed order (determinism). min_abs_dot(i) gives
  // a component's bound (MinAbsQuaternionDot) the first time it is within the radius.
  template <typename MinAbsDot>
  void Query(const Eigen::Vector3d& point, const Eigen::Quaterniond* rotation, double radius_m,
             MinAbsDot&& min_abs_dot, std::vector<int>* out) {
    out->clear();
    const Eigen::Vector3i center = Cell(point);
    const double radius2 = radius_m * radius_m;
    const Eigen::Vector4d q = rotation ? rotation->coeffs() : Eigen::Vector4d::Zero();
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const int cell = cells_.Find(Key(center + Eigen::Vector3i(dx, dy, dz)));
          if (cell < 0) continue;
          for (int k = begin_[cell]; k < begin_[cell + 1]; ++k) {
            Entry& e = entries_[k];
            if ((e.translation - point).squaredNorm() > radius2) continue;
            if (rotation) {
              if (std::isnan(e.min_abs_quaternion_dot))
                e.min_abs_quaternion_dot = min_abs_dot(e.index);
              if (std::abs(q.dot(e.quaternion)) < e.min_abs_quaternion_dot) continue;
            }
            out->push_back(e.index);
          }
        }
      }
    }
  }

 private:
  struct Entry {
    Eigen::Vector3d translation;
    Eigen::Vector4d quaternion;     // coefficients (x, y, z, w)
    double min_abs_quaternion_dot;  // NaN until first needed
    int index;
  };
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / cell_m_).array().floor().cast<int>();
  }
  static std::uint64_t Key(const Eigen::Vector3i& c) {
    auto part = [](int v) { return static_cast<std::uint64_t>(v) & 0x1FFFFF; };  // 21 bits each
    return part(c.x()) | (part(c.y()) << 21) | (part(c.z()) << 42);
  }
  double cell_m_;
  std::vector<Entry> entries_;
  CellTable cells_;
  std::vector<int> begin_;  // a cell's entries are [begin_[slot], begin_[slot + 1])
};

struct Evaluation {
  double density = 0;
  Matrix6d weighted_precision = Matrix6d::Zero();  // sum q_m Lambda_m
  Vector6d weighted_residual = Vector6d::Zero();   // sum q_m Lambda_m e_m
  Matrix6d hessian = Matrix6d::Zero();             // sum q_m (Lambda e e^T Lambda - Lambda)
};

class ModeSearch {
 public:
  ModeSearch(MixtureKind kind, const ModeSource& mixture, const ModeOptions& options)
      : kind_(kind), options_(options), mixture_(mixture) {
    const int n = mixture.size();
    prepared_.reserve(n);
    precision_slot_.assign(n, -1);
    for (int i = 0; i < n; ++i) {
      Prepared p;
      p.log_coefficient = mixture.log_peak(i);
      p.mean = mixture.mean(i);
      p.mean_inverse = p.mean.Inverse();
      if (kind == MixtureKind::kMog6d) p.mean_vector = Mog6dVector(p.mean);
      prepared_.push_back(p);
    }
    grid_ = std::make_unique<TranslationGrid>(prepared_, options.neighbourhood_m);
  }

  const std::vector<Prepared>& prepared() const { return prepared_; }

  double MaxRotationVar(int i) {
    if (prepared_[i].max_rotation_var < 0)
      prepared_[i].max_rotation_var = mixture_.max_rotation_variance(i);
    return prepared_[i].max_rotation_var;
  }

  const Precisions& PrecisionsOf(int i) {
    if (precision_slot_[i] < 0) {
      // Slots in order of first use: only the components reached take memory (a deque keeps
      // the references handed out valid).
      precision_slot_[i] = static_cast<int>(precisions_.size());
      Precisions& p = precisions_.emplace_back();
      const Matrix6d covariance = mixture_.covariance(i);
      POSEBENCH_CHECK(InverseSpd6(covariance, &p.precision))
          << "covariance is not positive definite";
      p.rotation_precision = covariance.bottomRightCorner<3, 3>().inverse();
    }
    return precisions_[precision_slot_[i]];
  }

  // Density and the sums of the fixed point at x (hessian only when asked: it is the costly part).
  // Components beyond kRejectMahalanobis2 are left out, whichever test finds it: the marginal
  // Mahalanobis distance of the rotation residual (bounded below cheaply, before the logarithm)
  // is at most the full one.
  Evaluation Evaluate(const Pose& x, bool with_hessian) {
    Evaluation result;
    const bool mopg = kind_ == MixtureKind::kMopg;
    grid_->Query(
        x.translation(), mopg ? &x.rotation() : nullptr, options_.neighbourhood_m,
        [this](int i) { return MinAbsQuaternionDot(MaxRotationVar(i)); }, &neighbours_);
    const Vector6d x_vector = mopg ? Vector6d::Zero() : Mog6dVector(x);
    for (int i : neighbours_) {
      const Prepared& p = prepared_[i];
      if (!mopg && (x_vector.tail<3>() - p.mean_vector.tail<3>()).squaredNorm() >
                       kRejectMahalanobis2 * MaxRotationVar(i)) {
        continue;
      }
      const Precisions& precisions = PrecisionsOf(i);
      if (mopg) {
        // The rotation residual is phi = (theta / sin(theta / 2)) v with v the vector part of
        // q_x q_mu^-1 and theta in [0, pi], so |phi|_A^2 >= 4 |v|_A^2: a lower bound of the
        // rotation marginal without the angle's atan2.
        const Eigen::Vector3d v = (x.rotation() * p.mean_inverse.rotation()).vec();
        if (4 * v.dot(precisions.rotation_precision * v) > kRejectMahalanobis2) continue;
      }
      const Vector6d e = mopg ? (x * p.mean_inverse).Log() : Vector6d(x_vector - p.mean_vector);
      const Vector6d lambda_e = precisions.precision * e;
      const double mahalanobis2 = e.dot(lambda_e);
      if (mahalanobis2 > kRejectMahalanobis2) continue;
      const double q = std::exp(p.log_coefficient - 0.5 * mahalanobis2);
      if (q == 0) continue;
      result.density += q;
      result.weighted_precision += q * precisions.precision;
      result.weighted_residual += q * lambda_e;
      if (with_hessian)
        result.hessian += q * (lambda_e * lambda_e.transpose() - precisions.precision);
    }
    return result;
  }

  // One start: the fixed point x <- Retract(x, -(sum q Lambda)^-1 sum q Lambda e), i.e. the
  // Carreira-Perpinan update written in the chart at x.
  Mode Climb(const Pose& start) {
    Mode mode;
    Pose x = start;
    Evaluation eval = Evaluate(x, false);
    for (int iteration = 1; iteration <= options_.max_iterations; ++iteration) {
      mode.iterations = iteration;
      if (eval.density <= 0) break;  // nothing left in the neighbourhood
      const Eigen::LLT<Matrix6d> llt(eval.weighted_precision);
      if (llt.info() != Eigen::Success) break;
      Vector6d step = -llt.solve(eval.weighted_residual);
      Pose next = Retract(kind_, x, step);
      Evaluation next_eval = Evaluate(next, false);
      // Rounding makes equal densities compare either way next to the peak: allow 1e-12.
      auto descended = [&] { return next_eval.density < eval.density * (1 - 1e-12); };
      for (int halving = 0; halving < kMaxStepHalvings && descended(); ++halving) {
        step *= 0.5;
        next = Retract(kind_, x, step);
        next_eval = Evaluate(next, false);
      }
      if (descended()) {
        // No ascent left along the step: x is the local peak to within the shrunken step.
        mode.converged = step.norm() < options_.tolerance;
        break;
      }
      x = next;
      eval = next_eval;
      if (step.norm() < options_.tolerance) {
        mode.converged = true;
        break;
      }
    }
    const Evaluation final_eval = Evaluate(x, true);
    mode.pose = x;
    mode.density = final_eval.density;
    mode.covariance = final_eval.hessian;  // replaced by -p H^-1 once accepted
    return mode;
  }

 private:
  MixtureKind kind_;
  ModeOptions options_;
  const ModeSource& mixture_;
  std::vector<Prepared> prepared_;
  std::deque<Precisions> precisions_;
  std::vector<int> precision_slot_;  // per component: its index in precisions_, -1 = not yet
  std::unique_ptr<TranslationGrid> grid_;
  std::vector<int> neighbours_;  // scratch
};

bool Near(const Pose& a, const Pose& b, const ModeOptions& options) {
  const double max_angle_rad = options.merge_rotation_deg * std::numbers::pi / 180;
  return a.TranslationDistanceTo(b) < options.merge_translation_m &&
         a.RotationAngleTo(b) < max_angle_rad;
}

}  // namespace

void ModeOptions::Check() const {
  auto fail = [](const std::string& field, const std::string& rule, double value) {
    std::ostringstream s;
    s << "ModeOptions." << field << " must be " << rule << ", got " << value;
    throw InputError(s.str());
  };
  if (max_starts < 1) fail("max_starts", ">= 1", max_starts);
  if (max_iterations < 1) fail("max_iterations", ">= 1", max_iterations);
  if (!(tolerance > 0)) fail("tolerance", "> 0", tolerance);
  if (!(neighbourhood_m > 0 && std::isfinite(neighbourhood_m)))
    fail("neighbourhood_m", "finite and > 0", neighbourhood_m);
  if (!(merge_translation_m >= 0)) fail("merge_translation_m", ">= 0", merge_translation_m);
  if (!(merge_rotation_deg >= 0)) fail("merge_rotation_deg", ">= 0", merge_rotation_deg);
}

namespace {

// Components held in full.
class SpanSource : public ModeSource {
 public:
  explicit SpanSource(std::span<const PoseGaussian> mixture) : mixture_(mixture) {
    log_peak_.reserve(mixture.size());
    for (const PoseGaussian& g : mixture) {
      POSEBENCH_CHECK(g.weight > 0) << "mixture weight must be > 0, got " << g.weight;
      double log_det = 0;
      POSEBENCH_CHECK(LogDetSpd6(g.covariance, &log_det)) << "covariance is not positive definite";
      log_peak_.push_back(std::log(g.weight) - 0.5 * (6 * kLog2Pi + log_det));
    }
  }
  int size() const override { return static_cast<int>(mixture_.size()); }
  double weight(int i) const override { return mixture_[i].weight; }
  const Pose& mean(int i) const override { return mixture_[i].mean; }
  double log_peak(int i) const override { return log_peak_[i]; }
  double max_rotation_variance(int i) const override {
    return MaxEigenvalueSymmetric3(mixture_[i].covariance.bottomRightCorner<3, 3>());
  }
  Matrix6d covariance(int i) const override { return mixture_[i].covariance; }

 private:
  std::span<const PoseGaussian> mixture_;
  std::vector<double> log_peak_;
};

}  // namespace

double MaxEigenvalueSymmetric3(const Eigen::Matrix3d& a) {
  const double off = a(0, 1) * a(0, 1) + a(0, 2) * a(0, 2) + a(1, 2) * a(1, 2);
  const double q = a.trace() / 3;
  if (off <= 1e-300) return std::max({a(0, 0), a(1, 1), a(2, 2)});
  const double d0 = a(0, 0) - q, d1 = a(1, 1) - q, d2 = a(2, 2) - q;
  const double p = std::sqrt((d0 * d0 + d1 * d1 + d2 * d2 + 2 * off) / 6);
  const Eigen::Matrix3d b = (a - q * Eigen::Matrix3d::Identity()) / p;
  const double half_det = std::clamp(b.determinant() / 2, -1.0, 1.0);
  // The largest root; 1e-12 relative more covers the rounding of the formula, keeping the
  // bound conservative.
  return (q + 2 * p * std::cos(std::acos(half_det) / 3)) * (1 + 1e-12);
}

std::vector<Mode> FindModes(MixtureKind kind, std::span<const PoseGaussian> mixture,
                            const ModeOptions& options) {
  options.Check();
  return FindModes(kind, SpanSource(mixture), options);
}

std::vector<int> RankedStarts(MixtureKind kind, const ModeSource& mixture,
                              const ModeOptions& options, int max_starts) {
  if (mixture.size() == 0) return {};
  // Starts: one per cluster. The components that are not negligible by weight are binned by mean
  // translation on a grid of half the neighbourhood; the cells with the largest summed peaks give
  // a start each, at their highest peak. Starting from every centroid (GMmodes) would spend most
  // of the time climbing the same few peaks from hundreds of nearby starts.
  double max_weight = 0;
  for (int i = 0; i < mixture.size(); ++i) max_weight = std::max(max_weight, mixture.weight(i));
  const double cell_m = 0.5 * options.neighbourhood_m;
  struct Cell {
    double peak_sum = 0;
    int best = -1;
  };
  // Cells are 6-D: translation, and the rotation vector in bins of kStartRotationCellRad, so that
  // poses at one place with different rotations (symmetries, two objects) start separately.
  constexpr double kStartRotationCellRad = 20 * std::numbers::pi / 180;
  // The cell as one 64-bit key (translation cells clamped to 16 bits, 819 m at 2.5 cm; rotation
  // cells need 5).
  auto field = [](int v, int bits) {
    const int half = 1 << (bits - 1);
    return static_cast<std::uint64_t>(std::clamp(v, -half, half - 1) + half);
  };
  CellTable cell_slot(mixture.size());  // cell key -> index into ranked
  std::vector<Cell> ranked;
  for (int i = 0; i < mixture.size(); ++i) {
    if (mixture.weight(i) < kMinStartWeightFraction * max_weight) continue;
    const Eigen::Vector3i c = (mixture.mean(i).translation() / cell_m).array().floor().cast<int>();
    const Eigen::Vector3d rotation_vector =
        kind == MixtureKind::kMog6d ? Eigen::Vector3d(Mog6dVector(mixture.mean(i)).tail<3>())
                                    : So3Log(mixture.mean(i).rotation());
    const Eigen::Vector3i r = (rotation_vector / kStartRotationCellRad).array().floor().cast<int>();
    const std::uint64_t key = field(c.x(), 16) << 47 | field(c.y(), 16) << 31 |
                              field(c.z(), 16) << 15 | field(r.x(), 5) << 10 |
                              field(r.y(), 5) << 5 | field(r.z(), 5);
    const int slot = cell_slot.Insert(key);
    if (slot == int(ranked.size())) ranked.emplace_back();
    Cell& cell = ranked[slot];
    cell.peak_sum += std::exp(mixture.log_peak(i));
    if (cell.best < 0 || mixture.log_peak(i) > mixture.log_peak(cell.best))
      cell.best = i;  // ties keep the lower index (i increases)
  }
  // The best cells; best is unique per cell, so the order is total.
  const auto higher = [](const Cell& a, const Cell& b) {
    return a.peak_sum > b.peak_sum || (a.peak_sum == b.peak_sum && a.best < b.best);
  };
  const std::size_t kept = std::min(ranked.size(), std::size_t(std::max(0, max_starts)));
  std::partial_sort(ranked.begin(), ranked.begin() + kept, ranked.end(), higher);
  ranked.resize(kept);
  std::vector<int> starts;
  for (const Cell& cell : ranked) starts.push_back(cell.best);
  return starts;
}

std::vector<Mode> FindModes(MixtureKind kind, const ModeSource& mixture,
                            const ModeOptions& options) {
  options.Check();
  if (mixture.size() == 0) return {};
  ModeSearch search(kind, mixture, options);
  const std::vector<Prepared>& prepared = search.prepared();

  const std::vector<int> starts = RankedStarts(kind, mixture, options, options.max_starts);

  std::vector<Mode> modes;
  for (int start : starts) {
    // A start already as close to a found mode as duplicates are would climb to it (or to its
    // duplicate): skipping it keeps the cost from growing with the number of starts in one peak.
    if (std::any_of(modes.begin(), modes.end(), [&](const Mode& found) {
          return Near(found.pose, prepared[start].mean, options);
        }))
      continue;
    Mode mode = search.Climb(prepared[start].mean);
    if (!(mode.density > 0)) continue;
    // A maximum needs a negative definite Hessian; saddles and minima are rejected.
    const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(mode.covariance);
    if (eig.info() != Eigen::Success || !(eig.eigenvalues().maxCoeff() < 0)) continue;
    // A single Gaussian has H = -p S^-1, so -p H^-1 is the local Gaussian's covariance.
    mode.covariance = -mode.density * eig.eigenvectors() *
                      eig.eigenvalues().cwiseInverse().asDiagonal() *
                      eig.eigenvectors().transpose();
    // Deduplicate against every stored mode: of a group of near-duplicates only the densest stays.
    Mode best = mode;
    std::vector<Mode> kept;
    kept.reserve(modes.size() + 1);
    for (Mode& stored : modes) {
      if (Near(stored.pose, mode.pose, options)) {
        if (stored.density > best.density) best = stored;
      } else {
        kept.push_back(std::move(stored));
      }
    }
    kept.push_back(best);
    modes = std::move(kept);
  }
  std::stable_sort(modes.begin(), modes.end(),
                   [](const Mode& a, const Mode& b) { return a.density > b.density; });
  return modes;
}

}  // namespace posebench::recognizer
