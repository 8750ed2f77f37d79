#pragma once
// From pose hypotheses to detections, the same for every method that proposes hypotheses (the MoG
// recognizer's modes, the point-pair-feature votes): a cheap prescreen keeps the best distinct
// hypotheses of each object, each kept one is refined by ICP and scored against the depth
// (VerifyHypothesis), tried turned about the object's principal axes, and the detections are
// selected by fit, one per instance, overlapping ones competing for the same image cells.
// See recognizer/README.md, "Verification".

#include <cstddef>
#include <span>
#include <vector>

#include "core/pose.h"
#include "recognizer/verify/surface.h"
#include "recognizer/verify/verification.h"

namespace posebench::recognizer {

// The cheap first score of many hypotheses: no ICP, 50 points per view, tolerances loose enough
// for an unrefined hypothesis (2.5 cm, 60 deg).
VerificationOptions PrescreenOptions();

// What the selection needs to know of an object.
struct VerifiedObject {
  int obj_id = 0;
  const SurfaceSample* surface = nullptr;  // not owned; outlives the call
  SurfaceAxes axes;                        // PrincipalAxes(*surface)
  double extent_m = 0;                     // largest side of the object's bounding box
};

struct SelectionOptions {
  VerificationOptions verification;
  VerificationOptions prescreen = PrescreenOptions();
  // After its refinement, a hypothesis is also tried turned about each principal axis of the
  // object in steps of 360 / axis_turns deg (prescreen score, over every view), and the best turn
  // refined and kept when its fit is higher: geometry cannot tell the rotation of a can or a box
  // about its axes, the color can. 0 = off.
  int axis_turns = 12;
  double min_fit = 0.5;  // detections need at least this fit, after the competition
  // Detections of one object closer than this fraction of its extent to a better one are the same
  // instance.
  double same_instance_fraction = 0.5;
  int max_detections_per_object = 10;
  int threads = 0;  // 0 = one per core; never changes the output
  void Check() const;
};

// The `prescreen_views` of `views` spread evenly (all when fewer).
std::vector<DepthView> SpreadViews(std::span<const DepthView> views, int prescreen_views);

// Indexes of the best `keep` hypotheses (poses of one object) by prescreen score on `views`, best
// first (ties: the given order), skipping near-duplicates of a kept one (a tenth of the extent and
// 20 deg: they would refine to the same pose) and scores of 0. With max_per_place > 0, at most
// that many are kept within place_fraction of the extent of each other (one place, one instance):
// the slots then spread over the scene instead of going to variants of one wrong place.
std::vector<std::size_t> PrescreenBest(const VerifiedObject& object,
                                       std::span<const Pose> world_from_model,
                                       std::span<const DepthView> views,
                                       const VerificationOptions& prescreen, int keep,
                                       int max_per_place = 0, double place_fraction = 0.5);

struct Hypothesis {
  int object = 0;  // index into the objects
  Pose world_from_model;
};
struct SelectedDetection {
  std::size_t hypothesis = 0;  // index into the hypotheses
  double score = 0;            // the fit less the share of cells better detections explain
  Verification verification;   // its world_from_model is the refined pose
};

// Refines and scores every hypothesis on `views`, then keeps, best fit first, those whose fit
// reaches min_fit and is not the same instance as a better one of the same object (at most
// max_detections_per_object each); a detection's score loses the share of its inlier cells that a
// better kept detection already explains. Best first; deterministic on any thread count.
// `cpu_seconds`, when given, receives the summed time of the refinements.
std::vector<SelectedDetection> VerifyAndSelect(std::span<const VerifiedObject> objects,
                                               std::span<const Hypothesis> hypotheses,
                                               std::span<const DepthView> views,
                                               const SelectionOptions& options,
                                               double* cpu_seconds = nullptr);

}  // namespace posebench::recognizer
