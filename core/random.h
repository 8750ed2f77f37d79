#pragma once
// Random numbers that are the same on every platform and standard library: seeds derived with
// SplitMix64's finalizer, draws made from std::mt19937_64's raw output by our own functions (the
// std:: distributions differ between standard library implementations). Every random choice of
// the project goes through these, seeded from (global seed, scene index, frame index, purpose).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include <Eigen/Geometry>

namespace posebench {

// SplitMix64's finalizer: a bijection of 64-bit words with full avalanche.
constexpr std::uint64_t SplitMix64Finalizer(std::uint64_t x) {
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// One SplitMix64 step from state x: the golden-ratio increment, then the finalizer.
constexpr std::uint64_t Mix64(std::uint64_t x) {
  return SplitMix64Finalizer(x + 0x9e3779b97f4a7c15ULL);
}

// An independent seed for (seed, a, b): neighbouring inputs give unrelated outputs.
constexpr std::uint64_t DeriveSeed(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0) {
  return Mix64(Mix64(Mix64(seed) ^ a) ^ b);
}

// Uniform in [0, 1) from the top 53 bits of one draw.
inline double Uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Uniform in [low, high).
inline double UniformIn(std::mt19937_64& rng, double low, double high) {
  return low + (high - low) * Uniform01(rng);
}

// Uniform integer in [low, high], low <= high: one draw modulo the range's size (the bias is
// below 2^-40 for ranges of up to 2^24 values).
inline int UniformInt(std::mt19937_64& rng, int low, int high) {
  return low + static_cast<int>(rng() % static_cast<std::uint64_t>(high - low + 1));
}

// True with probability p (one draw).
inline bool Chance(std::mt19937_64& rng, double p) { return Uniform01(rng) < p; }

// A uniformly chosen element of a non-empty vector (one draw).
template <typename T>
const T& Pick(std::mt19937_64& rng, const std::vector<T>& items) {
  return items[static_cast<std::size_t>(UniformInt(rng, 0, static_cast<int>(items.size()) - 1))];
}

// Standard normal (Box-Muller, one of the pair).
inline double StandardNormal(std::mt19937_64& rng) {
  const double u1 = 1.0 - Uniform01(rng);  // (0, 1], so the log is finite
  const double u2 = Uniform01(rng);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// Uniformly random rotation (Shoemake's subgroup algorithm), three draws.
inline Eigen::Quaterniond RandomRotation(std::mt19937_64& rng) {
  const double u1 = Uniform01(rng), u2 = Uniform01(rng), u3 = Uniform01(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  constexpr double kTwoPi = 2 * std::numbers::pi;
  return Eigen::Quaterniond(b * std::cos(kTwoPi * u3), a * std::sin(kTwoPi * u2),
                            a * std::cos(kTwoPi * u2), b * std::sin(kTwoPi * u3));
}

}  // namespace posebench
