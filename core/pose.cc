#include "core/pose.h"

#include <cmath>

#include "core/error.h"
#include "core/random.h"
#include "core/util.h"

namespace posebench {
namespace {

// Below this angle the closed forms are replaced by their Taylor series (they are 0/0 at 0).
constexpr double kSmallAngle = 1e-3;  // series error there is ~1e-15

// V(phi) = I + (1 - cos th)/th^2 K + (th - sin th)/th^3 K^2, the left Jacobian of SO(3).
Eigen::Matrix3d LeftJacobianSo3(const Eigen::Vector3d& phi) {
  const double theta = phi.norm();
  const Eigen::Matrix3d k = Hat(phi);
  double a, b;
  if (theta < kSmallAngle) {
    a = 0.5 - theta * theta / 24.0;
    b = 1.0 / 6.0 - theta * theta / 120.0;
  } else {
    const double sin_half = std::sin(0.5 * theta);
    a = 2.0 * sin_half * sin_half / (theta * theta);  // 1 - cos th = 2 sin^2(th/2), no cancellation
    b = (theta - std::sin(theta)) / (theta * theta * theta);
  }
  return Eigen::Matrix3d::Identity() + a * k + b * k * k;
}

}  // namespace

Eigen::Matrix3d Hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Eigen::Quaterniond So3Exp(const Eigen::Vector3d& rotation_vector) {
  const double theta = rotation_vector.norm();
  const double half = 0.5 * theta;
  // sin(th/2)/th, with its series near 0.
  const double s = theta < kSmallAngle ? 0.5 - theta * theta / 48.0 : std::sin(half) / theta;
  Eigen::Quaterniond q(std::cos(half), s * rotation_vector.x(), s * rotation_vector.y(),
                       s * rotation_vector.z());
  return q.normalized();
}

Eigen::Vector3d So3Log(const Eigen::Quaterniond& rotation) {
  Eigen::Quaterniond q = rotation.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // same rotation, angle in [0, pi]
  const Eigen::Vector3d v = q.vec();
  const double sin_half = v.norm();
  if (sin_half < 1e-10) return 2.0 * v / q.w();  // th ~ 2|v|/w near the identity
  const double theta = 2.0 * std::atan2(sin_half, q.w());
  return theta / sin_half * v;
}

Pose::Pose(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
    : rotation_(rotation.normalized()), translation_(translation) {}

Pose::Pose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation)
    : translation_(translation) {
  const double orthogonality_error =
      (rotation.transpose() * rotation - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  POSEBENCH_CHECK(orthogonality_error < 1e-6 && rotation.determinant() > 0)
      << "not a rotation matrix (|R^T R - I| = " << orthogonality_error
      << ", det = " << rotation.determinant() << ")";
  rotation_ = Eigen::Quaterniond(rotation).normalized();
}

Pose Pose::FromMatrix(const Eigen::Matrix4d& matrix) {
  const Eigen::RowVector4d last_row = matrix.row(3);
  POSEBENCH_CHECK((last_row - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() < 1e-9)
      << "last row of a rigid transform must be [0 0 0 1]";
  return Pose(Eigen::Matrix3d(matrix.topLeftCorner<3, 3>()), matrix.topRightCorner<3, 1>());
}

Pose Pose::Exp(const Vector6d& xi) {
  const Eigen::Vector3d rho = xi.head<3>();
  const Eigen::Vector3d phi = xi.tail<3>();
  return Pose(So3Exp(phi), LeftJacobianSo3(phi) * rho);
}

// rho = V(phi)^-1 t with V^-1 = I - K/2 + c K^2, K = [phi]x,
// c = (1/th^2)(1 - (th/2) cot(th/2)); cot(th/2) = w / |v| comes from the quaternion itself, and
// the products are cross products (the mode search takes hundreds of thousands of these).
Vector6d Pose::Log() const {
  Eigen::Quaterniond q = rotation_.normalized();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // same rotation, angle in [0, pi]
  const Eigen::Vector3d v = q.vec();
  const double sin_half = v.norm();
  Eigen::Vector3d phi;
  double c;
  if (sin_half < 1e-10) {
    phi = 2.0 * v / q.w();  // as So3Log
    c = 1.0 / 12.0 + phi.squaredNorm() / 720.0;
  } else {
    const double theta = 2.0 * std::atan2(sin_half, q.w());
    phi = theta / sin_half * v;
    c = theta < kSmallAngle ? 1.0 / 12.0 + theta * theta / 720.0
                            : (1.0 - 0.5 * theta * q.w() / sin_half) / (theta * theta);
  }
  const Eigen::Vector3d k_t = phi.cross(translation_);
  Vector6d xi;
  xi.head<3>() = translation_ - 0.5 * k_t + c * phi.cross(k_t);
  xi.tail<3>() = phi;
  return xi;
}

Matrix6d Pose::Adjoint() const {
  const Eigen::Matrix3d r = RotationMatrix();
  Matrix6d ad = Matrix6d::Zero();
  ad.topLeftCorner<3, 3>() = r;
  ad.topRightCorner<3, 3>() = Hat(translation_) * r;
  ad.bottomRightCorner<3, 3>() = r;
  return ad;
}

Pose Pose::Inverse() const {
  const Eigen::Quaterniond inverse_rotation = rotation_.conjugate();
  return Pose(inverse_rotation, -(inverse_rotation * translation_));
}

Pose Pose::operator*(const Pose& other) const {
  return Pose(rotation_ * other.rotation_, rotation_ * other.translation_ + translation_);
}

Eigen::Vector3d Pose::operator*(const Eigen::Vector3d& point) const {
  return rotation_ * point + translation_;
}

Eigen::Matrix4d Pose::ToMatrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = RotationMatrix();
  m.topRightCorner<3, 1>() = translation_;
  return m;
}

Eigen::Matrix<double, 3, 4> Pose::ToMatrix3x4() const { return ToMatrix().topRows<3>(); }

Pose Pose::Random(std::mt19937_64& rng, double max_translation_m) {
  const Eigen::Quaterniond q = RandomRotation(rng);
  Eigen::Vector3d t;
  for (int i = 0; i < 3; ++i) t[i] = UniformIn(rng, -max_translation_m, max_translation_m);
  return Pose(q, t);
}

Pose Pose::Interpolate(const Pose& a, const Pose& b, double t) {
  return Pose(a.rotation_.slerp(t, b.rotation_), (1.0 - t) * a.translation_ + t * b.translation_);
}

double Pose::RotationAngleTo(const Pose& other) const {
  return So3Log(rotation_.conjugate() * other.rotation_).norm();
}

double Pose::TranslationDistanceTo(const Pose& other) const {
  return (translation_ - other.translation_).norm();
}

std::string ImplausiblePositionReason(const Eigen::Vector3d& position_m) {
  if (!position_m.allFinite()) return "is not finite";
  // The stable norm: the plain one overflows to infinity beyond 1e154.
  const double distance_m = position_m.stableNorm();
  if (distance_m <= kMaxPlausibleDistanceM) return "";
  return "lies " + FormatNumber(distance_m) + " m from the origin, beyond the plausible " +
         FormatNumber(kMaxPlausibleDistanceM) + " m";
}

std::string ImplausiblePoseReason(const Pose& pose) {
  if (!pose.rotation().coeffs().allFinite()) return "its rotation is not finite";
  const std::string reason = ImplausiblePositionReason(pose.translation());
  return reason.empty() ? "" : "its translation " + reason;
}

}  // namespace posebench
