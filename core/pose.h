#pragma once
// Pose: a rigid SE(3) transform, the one pose type of the project.
//
// Convention (as COLMAP's Rigid3d): a Pose named b_from_a maps points of frame a into frame b,
//   x_in_b = b_from_a * x_in_a = R * x_in_a + t,   and   c_from_a = c_from_b * b_from_a.
// Tangent vectors are 6-vectors ordered translation first, xi = [rho; phi] (Barfoot, Sophus),
// so Exp(xi) = [Exp_SO3(phi), V(phi) rho; 0 1] and Adjoint() = [R, [t]x R; 0, R].

#include <random>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace posebench {

// The farthest from the origin that a position may plausibly lie, meters: a camera center, an
// object's position, a mesh vertex (after its unit scale). Far beyond any scene measured in meters
// (a room, a warehouse, a model in millimeters read as meters), and far below where float
// arithmetic breaks: the ray caster (Embree) works in float and aborts on coordinates beyond
// about 1.8e18, and at 1e5 m a float still resolves 8 mm. The one bound every input is held to.
inline constexpr double kMaxPlausibleDistanceM = 1e5;

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

// [v]x, the cross-product matrix: Hat(a) * b = a.cross(b).
Eigen::Matrix3d Hat(const Eigen::Vector3d& v);
// Rotation vector (axis * angle, radians) to rotation and back; Log returns angles in [0, pi].
Eigen::Quaterniond So3Exp(const Eigen::Vector3d& rotation_vector);
Eigen::Vector3d So3Log(const Eigen::Quaterniond& rotation);

class Pose {
 public:
  Pose() : rotation_(Eigen::Quaterniond::Identity()), translation_(Eigen::Vector3d::Zero()) {}
  // The quaternion is normalized here, so a Pose always holds a proper rotation.
  Pose(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation);
  // Throws CheckError when rotation is not orthonormal with determinant +1 (tolerance 1e-6).
  Pose(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation);

  static Pose Identity() { return Pose(); }
  // From a 4x4 homogeneous matrix whose last row is [0 0 0 1].
  static Pose FromMatrix(const Eigen::Matrix4d& matrix);
  static Pose Exp(const Vector6d& xi);
  // Uniformly random rotation (Shoemake) and translation uniform in [-max, max]^3.
  static Pose Random(std::mt19937_64& rng, double max_translation_m);
  // Decoupled interpolation: slerp of the rotation, linear in the translation; t in [0, 1].
  static Pose Interpolate(const Pose& a, const Pose& b, double t);

  Vector6d Log() const;
  Matrix6d Adjoint() const;
  Pose Inverse() const;

  Pose operator*(const Pose& other) const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const;

  const Eigen::Quaterniond& rotation() const { return rotation_; }
  const Eigen::Vector3d& translation() const { return translation_; }
  Eigen::Matrix3d RotationMatrix() const { return rotation_.toRotationMatrix(); }
  Eigen::Matrix4d ToMatrix() const;
  Eigen::Matrix<double, 3, 4> ToMatrix3x4() const;

  // Geodesic angle of the relative rotation, radians in [0, pi], and translation distance.
  double RotationAngleTo(const Pose& other) const;
  double TranslationDistanceTo(const Pose& other) const;

 private:
  Eigen::Quaterniond rotation_;
  Eigen::Vector3d translation_;
};

// "" when `position_m` is finite and within kMaxPlausibleDistanceM of the origin, else why not
// ("lies 1e+19 m from the origin, beyond the plausible 100000 m"), for messages that name it.
std::string ImplausiblePositionReason(const Eigen::Vector3d& position_m);
// "" when the pose is finite and its translation a plausible position, else why not.
std::string ImplausiblePoseReason(const Pose& pose);
inline bool IsPlausiblePose(const Pose& pose) { return ImplausiblePoseReason(pose).empty(); }

}  // namespace posebench
