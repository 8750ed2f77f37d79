#pragma once
// Pose errors with bop_toolkit's definitions (bop_toolkit_lib/pose_error.py, misc.py,
// visibility.py). Units: lengths in meters, angles in degrees where the name says so, image
// distances in pixels. Every pose is cam_from_model (BOP's cam_R_m2c, cam_t_m2c).
//
// What is measured, for points x of the model (vertices of models/obj_*.ply):
//   re    angle of R_est R_gt^-1                                        RotationErrorDeg
//   te    |t_est - t_gt|                                                TranslationErrorM
//   ADD   mean_x |est x - gt x|                                         Add
//   ADI   mean_x min_y |gt x - est y|  (ADD-S)                           AddS
//   MSSD  min_S max_x |est x - gt S x|     S in SymmetryTransformations  Mssd
//   MSPD  min_S max_x |proj(est x) - proj(gt S x)|                       Mspd
//   VSD   from depth maps rendered at both poses and the test depth     Vsd, VsdNormalized
// Normalisation (by the diameter, or MSPD by 640 / image width) is the caller's, as in
// eval_calc_scores.py; see matching.h.
// For finite poses every length error is finite, however far off the estimate (no overflow of
// squares); MSPD is +inf where a model point lies in the camera's plane (Z = 0), where
// bop_toolkit's is NaN or inf: above every threshold either way.

#include <span>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/bop/bop_dataset.h"
#include "core/camera.h"
#include "core/mesh.h"
#include "core/pose.h"

namespace posebench::eval {

// BOP 2019's continuous-symmetry discretisation (eval_bop19_pose.py, max_sym_disc_step): the
// largest fraction of the diameter that a vertex travels between two discretised rotations.
inline constexpr double kBopMaxSymDiscStep = 0.01;
// VSD's visibility tolerance for every BOP dataset but ITODD (eval_bop19_pose.py vsd_deltas).
inline constexpr double kBopVsdDeltaM = 0.015;

// The model's vertices as double points (meters, model frame), the point set BOP evaluates on.
std::vector<Eigen::Vector3d> ModelPointsM(const Mesh& mesh_in_model);

// re: geodesic angle between the rotations, degrees in [0, 180].
double RotationErrorDeg(const Pose& est, const Pose& gt);
// te: distance between the translations, meters.
double TranslationErrorM(const Pose& est, const Pose& gt);

// ADD: mean distance between each model point at the estimated and at the true pose, meters.
double Add(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> model_points_m);
// ADD-S (bop_toolkit's adi): mean over the points at the true pose of the distance to the closest
// point at the estimated pose, meters. A k-d tree makes it O(n log n).
double AddS(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> model_points_m);

// The symmetry transformations of a model (model_from_model), as misc.get_symmetry_transformations:
// the identity and the discrete symmetries, each composed with every discretised rotation of the
// continuous symmetries (when there are any). A continuous symmetry (axis a through point o) is
// cut into n = ceil(pi / max_sym_disc_step) rotations R_i about a by i * 2 pi / n, i = 0..n-1,
// with t_i = o - R_i o. n does not depend on the diameter: a vertex at the largest possible
// distance from the axis, diameter / 2, moves (diameter / 2) (2 pi / n) <= max_sym_disc_step *
// diameter per step, so 315 rotations for the default 0.01. Several continuous symmetries add
// their rotations to one list (they are not multiplied together), as bop_toolkit does.
std::vector<Pose> SymmetryTransformations(const BopModelInfo& info,
                                          double max_sym_disc_step = kBopMaxSymDiscStep);

// MSSD: meters. syms: SymmetryTransformations (must contain at least the identity).
double Mssd(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> pts,
            std::span<const Pose> syms);
// MSPD: pixels in the image of K, not scaled (BOP scales by 640 / width before thresholding).
double Mspd(const Pose& est, const Pose& gt, std::span<const Eigen::Vector3d> pts,
            std::span<const Pose> syms, const CameraIntrinsics& K);

// VSD with cost 'step' and visib_mode 'bop19' (pose_error.vsd, visibility.py):
//  - est_depth_m / gt_depth_m: the model rendered alone at the estimated / true pose, CV_32F, Z in
//    meters, 0 where the model is not; scene_depth_m: the test image's depth (0 = no return).
//    All three are K.width_px x K.height_px. Depths become distances from the camera center.
//  - visible at the true pose: gt > 0 and (gt - scene <= delta or scene has no depth); at the
//    estimated pose: est > 0 and (est - scene <= delta or no depth, or the true pose is visible).
//  - per tau: (number of pixels of the intersection where |d_gt - d_est| >= tau, plus those of
//    the union outside the intersection) / pixels of the union; 1 when the union is empty.
// Taus are in meters here (vsd_normalized_by_diameter false).
std::vector<double> Vsd(const cv::Mat& est_depth_m, const cv::Mat& gt_depth_m,
                        const cv::Mat& scene_depth_m, const CameraIntrinsics& K, double delta_m,
                        std::span<const double> taus_m);
// The BOP 2019 form (vsd_normalized_by_diameter true): the distance differences are divided by
// the diameter, so the taus are fractions of it (BOP: 0.05, 0.10, ..., 0.50).
std::vector<double> VsdNormalized(const cv::Mat& est_depth_m, const cv::Mat& gt_depth_m,
                                  const cv::Mat& scene_depth_m, const CameraIntrinsics& K,
                                  double delta_m, double diameter_m,
                                  std::span<const double> taus_fraction);

// BOP 2019's VSD taus and its correctness thresholds (eval_bop19_pose.py: np.arange(0.05, 0.51,
// 0.05), i.e. 0.05..0.50 in steps of 0.05; MSPD np.arange(5, 51, 5) px).
std::vector<double> BopVsdTaus();           // fractions of the diameter
std::vector<double> BopVsdThresholds();     // VSD values
std::vector<double> BopMssdThresholds();    // fractions of the diameter
std::vector<double> BopMspdThresholdsPx();  // pixels at 640 px image width

}  // namespace posebench::eval
