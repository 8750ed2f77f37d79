#pragma once
// Shared by the mixture, correlation and modes tests: covariances and Gaussian samples.
#include <random>
#include <string>

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include "core/error.h"
#include "core/pose.h"
#include "core/random.h"

namespace posebench::recognizer::test_util {

// Covariance of a keypoint-frame (body) perturbation: sigma_t per axis (m), sigma_r (rad).
inline Matrix6d KeypointCovariance(double sigma_t_m, double sigma_r_rad) {
  Vector6d d;
  d << Eigen::Vector3d::Constant(sigma_t_m * sigma_t_m),
      Eigen::Vector3d::Constant(sigma_r_rad * sigma_r_rad);
  return d.asDiagonal();
}

// A random SPD matrix with eigenvalues in the given per-block ranges (correlated entries).
inline Matrix6d RandomCovariance(std::mt19937_64& rng, double sigma_t_m, double sigma_r_rad) {
  Matrix6d a;
  for (int i = 0; i < 36; ++i) a(i / 6, i % 6) = StandardNormal(rng);
  Vector6d scale;
  scale << Eigen::Vector3d::Constant(sigma_t_m), Eigen::Vector3d::Constant(sigma_r_rad);
  const Matrix6d s = scale.asDiagonal();
  return s * (0.3 * a * a.transpose() / 6 + 0.7 * Matrix6d::Identity()) * s;
}

// A draw of N(0, covariance).
inline Vector6d SampleNormal(std::mt19937_64& rng, const Matrix6d& covariance) {
  Vector6d z;
  for (int i = 0; i < 6; ++i) z[i] = StandardNormal(rng);
  return Eigen::LLT<Matrix6d>(covariance).matrixL() * z;
}

// Expects Options{} changed by mutate to fail Check() with an InputError that names field.
template <typename Options, typename Mutate>
void ExpectCheckRejects(Mutate mutate, const char* field) {
  Options o;
  mutate(o);
  try {
    o.Check();
    ADD_FAILURE() << field << " accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

}  // namespace posebench::recognizer::test_util
