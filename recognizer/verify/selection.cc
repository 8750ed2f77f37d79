#include "recognizer/verify/selection.h"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <iterator>
#include <numbers>
#include <numeric>
#include <optional>
#include <string>

#include "core/error.h"
#include "core/parallel.h"

namespace posebench::recognizer {
namespace {
constexpr double kDuplicateRotationRad = 20 * std::numbers::pi / 180;
}  // namespace

VerificationOptions PrescreenOptions() {
  VerificationOptions o;
  o.icp_iterations = 0;
  o.max_points_per_view = 50;
  o.depth_tolerance_m = 0.025;
  o.max_normal_angle_deg = 60;
  o.min_predicted_points = 10;
  return o;
}

void SelectionOptions::Check() const {
  verification.Check();
  prescreen.Check();
  if (axis_turns < 0 || axis_turns > 360) throw InputError("axis_turns: must be in [0, 360]");
  if (!(min_fit > 0 && min_fit <= 1))
    throw InputError("--min-fit: must be in (0, 1], got " + std::to_string(min_fit));
  if (!(same_instance_fraction >= 0)) throw InputError("same_instance_fraction: must be >= 0");
  if (max_detections_per_object < 1) throw InputError("max_detections_per_object: must be >= 1");
  if (threads < 0) throw InputError("--threads: must be >= 0");
}

std::vector<DepthView> SpreadViews(std::span<const DepthView> views, int prescreen_views) {
  std::vector<DepthView> out;
  const std::size_t n = views.size();
  const std::size_t k = std::min(n, std::size_t(std::max(0, prescreen_views)));
  for (std::size_t i = 0; i < k; ++i) out.push_back(views[i * n / k]);
  return out;
}

std::vector<std::size_t> PrescreenBest(const VerifiedObject& object,
                                       std::span<const Pose> world_from_model,
                                       std::span<const DepthView> views,
                                       const VerificationOptions& prescreen, int keep,
                                       int max_per_place, double place_fraction) {
  std::vector<double> prescore(world_from_model.size());
  for (std::size_t h = 0; h < world_from_model.size(); ++h)
    prescore[h] = VerifyHypothesis(*object.surface, views, world_from_model[h], prescreen).score;
  std::vector<std::size_t> ranked(world_from_model.size());
  std::iota(ranked.begin(), ranked.end(), 0);
  std::stable_sort(ranked.begin(), ranked.end(),
                   [&](std::size_t a, std::size_t b) { return prescore[a] > prescore[b]; });
  std::vector<std::size_t> out;
  for (std::size_t h : ranked) {
    if (int(out.size()) >= keep || !(prescore[h] > 0)) break;
    const Pose& pose = world_from_model[h];
    if (std::any_of(out.begin(), out.end(), [&](std::size_t k) {
          return world_from_model[k].TranslationDistanceTo(pose) < 0.1 * object.extent_m &&
                 world_from_model[k].RotationAngleTo(pose) < kDuplicateRotationRad;
        }))
      continue;
    if (max_per_place > 0 && std::count_if(out.begin(), out.end(), [&](std::size_t k) {
                               return world_from_model[k].TranslationDistanceTo(pose) <
                                      place_fraction * object.extent_m;
                             }) >= max_per_place)
      continue;
    out.push_back(h);
  }
  return out;
}

std::vector<SelectedDetection> VerifyAndSelect(std::span<const VerifiedObject> objects,
                                               std::span<const Hypothesis> hypotheses,
                                               std::span<const DepthView> views,
                                               const SelectionOptions& options,
                                               double* cpu_seconds) {
  options.Check();
  std::vector<Verification> verified(hypotheses.size());
  std::vector<double> seconds(hypotheses.size(), 0);
  ParallelFor(int(hypotheses.size()), options.threads, [&](int i) {
    const auto start = std::chrono::steady_clock::now();
    const Hypothesis& h = hypotheses[std::size_t(i)];
    POSEBENCH_CHECK(h.object >= 0 && std::size_t(h.object) < objects.size());
    const VerifiedObject& object = objects[std::size_t(h.object)];
    const SurfaceSample& surface = *object.surface;
    Verification& v = verified[std::size_t(i)];
    v = VerifyHypothesis(surface, views, h.world_from_model, options.verification);
    if (options.axis_turns > 1 && v.score > 0) {
      const Pose refined = v.world_from_model;
      double best_prescore = VerifyHypothesis(surface, views, refined, options.prescreen).score;
      std::optional<Pose> best_turn;
      for (int axis = 0; axis < 3; ++axis)
        for (int k = 1; k < options.axis_turns; ++k) {
          const Pose turned = TurnAboutAxis(refined, object.axes, axis,
                                            2 * std::numbers::pi * k / options.axis_turns);
          const double prescore = VerifyHypothesis(surface, views, turned, options.prescreen).score;
          if (prescore > best_prescore) {
            best_prescore = prescore;
            best_turn = turned;
          }
        }
      if (best_turn) {
        Verification turned = VerifyHypothesis(surface, views, *best_turn, options.verification);
        if (turned.score > v.score) v = std::move(turned);
      }
    }
    seconds[std::size_t(i)] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  });
  if (cpu_seconds) *cpu_seconds = std::accumulate(seconds.begin(), seconds.end(), 0.0);

  // Best fit first (ties: the given order, so the result is deterministic).
  std::vector<std::size_t> ranked(hypotheses.size());
  std::iota(ranked.begin(), ranked.end(), 0);
  std::stable_sort(ranked.begin(), ranked.end(), [&](std::size_t a, std::size_t b) {
    return verified[a].score > verified[b].score;
  });
  std::vector<SelectedDetection> kept;
  std::vector<std::uint64_t> owned;  // image cells explained by the kept detections
  for (std::size_t i : ranked) {
    Verification& v = verified[i];
    if (v.score < options.min_fit) break;
    const int object = hypotheses[i].object;
    const double extent_m = objects[std::size_t(object)].extent_m;
    int same_object = 0;
    bool duplicate = false;
    for (const SelectedDetection& k : kept) {
      if (hypotheses[k.hypothesis].object != object) continue;
      ++same_object;
      if (k.verification.world_from_model.TranslationDistanceTo(v.world_from_model) <
          options.same_instance_fraction * extent_m)
        duplicate = true;
    }
    if (duplicate || same_object >= options.max_detections_per_object) continue;
    // Pixels a better detection already explains are not evidence for this one.
    const double score = v.score * (1.0 - OwnedShare(v.inlier_cells, owned));
    if (score < options.min_fit) continue;
    std::vector<std::uint64_t> merged;
    merged.reserve(owned.size() + v.inlier_cells.size());
    std::set_union(owned.begin(), owned.end(), v.inlier_cells.begin(), v.inlier_cells.end(),
                   std::back_inserter(merged));
    owned = std::move(merged);
    kept.push_back({i, score, std::move(v)});
  }
  std::stable_sort(
      kept.begin(), kept.end(),
      [](const SelectedDetection& a, const SelectedDetection& b) { return a.score > b.score; });
  return kept;
}

}  // namespace posebench::recognizer
