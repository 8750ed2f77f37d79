#pragma once
// Modes of a pose mixture (algorithms.md B): Carreira-Perpinan's fixed-point iteration started
// from the strongest components, on the chart of the mixture's kind (the SE(3) left-convention
// variant for kMopg, the exact Euclidean one for kMog6d), with a Hessian test and deduplication.

#include <span>
#include <vector>

#include "recognizer/mog/mixture.h"

namespace posebench::recognizer {

struct ModeOptions {
  int max_starts = 32;  // >= 1: starts, one per cluster: components (those above 0.01 * max weight,
                        // as GMmodes; lighter ones still count in the density) binned by mean
                        // translation in cells of neighbourhood_m / 2; the cells of largest
                        // summed peak (weight * density at mean) start at their highest peak
  int max_iterations = 100;       // >= 1: fixed-point iterations per start
  double tolerance = 1e-6;        // > 0: stop when the step norm in chart coordinates is below
  double neighbourhood_m = 0.05;  // m, > 0: only components whose mean translation is within this
                                  // of the current point contribute (grid hash), so the cost does
                                  // not grow with N^2
  double merge_translation_m = 0.01;  // m, >= 0: two modes closer than this AND ...
  double merge_rotation_deg = 10;     // deg, >= 0: ... than this are one (keep higher density)
  void Check() const;                 // throws InputError naming the bad field
};

struct Mode {
  Pose pose;           // world_from_object
  double density = 0;  // sum_m w_m N_m(pose) over the neighbourhood: the score of seed
                       // 000 (f_CC at the peak)
  Matrix6d covariance = Matrix6d::Zero();  // -p H^-1 (H negative definite here): local error bar
  int iterations = 0;
  bool converged = false;  // false: stopped at max_iterations (still a local maximum)
};

// What the mode search reads of a mixture. It asks for a covariance only when a climb first
// reaches that component, so a source may build covariances on demand: of a correlation's
// hypotheses the climbs reach about one in ten in clutter (PrunedHypotheses, correlation.h).
class ModeSource {
 public:
  virtual ~ModeSource() = default;
  virtual int size() const = 0;
  virtual double weight(int i) const = 0;  // > 0
  virtual const Pose& mean(int i) const = 0;
  // log(w / sqrt((2 pi)^6 |S|)): the log of the component's peak value.
  virtual double log_peak(int i) const = 0;
  // The largest eigenvalue of the rotation block of S, rad^2 (for a cheap reject).
  virtual double max_rotation_variance(int i) const = 0;
  virtual Matrix6d covariance(int i) const = 0;  // positive definite
};

// The largest eigenvalue of a symmetric positive semidefinite 3x3 matrix, in closed form (the
// trigonometric solution of the characteristic cubic; Smith 1961), rounded up by 1e-12 relative
// so that bounds built on it stay conservative.
double MaxEigenvalueSymmetric3(const Eigen::Matrix3d& a);

// The starts of FindModes, best first, at most max_starts: the components that are not negligible
// by weight binned in 6-D cells (translation cells of neighbourhood_m / 2, rotation cells of 20
// deg), the cells ranked by summed peak, each giving its component of highest peak (indexes).
std::vector<int> RankedStarts(MixtureKind kind, const ModeSource& mixture,
                              const ModeOptions& options, int max_starts);

// Modes of sum_m w_m N(.; mu_m, S_m) sorted by decreasing density; saddles/minima (Hessian not
// negative definite) rejected; duplicates merged. Deterministic and single-threaded.
std::vector<Mode> FindModes(MixtureKind kind, const ModeSource& mixture,
                            const ModeOptions& options);
// The same for components held in full (weights > 0 and covariances positive definite are
// checked: CheckError).
std::vector<Mode> FindModes(MixtureKind kind, std::span<const PoseGaussian> mixture,
                            const ModeOptions& options);

}  // namespace posebench::recognizer
