#pragma once
// The stacked point feature encoder of seed 003 for recognition: the Eigen forward pass of the
// layers of encoder_config.h, its initial weights and its file. Training (LibTorch) is
// encoder_train.h; recognition never loads torch.

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "recognizer/liu/encoder_config.h"
#include "recognizer/model_files/binary_io.h"

namespace posebench::recognizer {

struct LiuEncoder {
  LiuEncoderConfig config;
  std::vector<float> weights;  // LiuWeightCount(config) floats, the layout of encoder_config.h
};

// Widths positive, the weight count right: throws CheckError otherwise.
void CheckLiuEncoder(const LiuEncoder& encoder);

// The initial weights, as torch's Linear draws them (weights and biases uniform in
// +-1/sqrt(fan_in)) but from our own seeded generator: the same network on any torch version.
LiuEncoder InitialLiuEncoder(const LiuEncoderConfig& config, std::uint64_t seed);

// The encoder's layers as Eigen matrices, for many forward passes.
class LiuNetwork {
 public:
  explicit LiuNetwork(const LiuEncoder& encoder);
  const LiuEncoderConfig& config() const { return config_; }

  // The descriptor of one sphere: `points` holds count x input_features floats (row-major). A
  // function of the point set: order and duplicates do not change it (max-pools).
  void Describe(std::span<const float> points, int count, std::span<float> descriptor) const;
  // The whole autoencoder's output for one sphere (count x input_features), for the tests and the
  // training report.
  void Reconstruct(std::span<const float> points, int count, std::span<float> output) const;

 private:
  struct Layer {
    Eigen::MatrixXf points_t;  // W_p^T: cols_points x rows
    Eigen::MatrixXf pooled_t;  // W_s^T: cols_pooled x rows (empty for the first layer)
    Eigen::RowVectorXf bias;
    bool relu_and_pool = true;
  };
  // Runs layers [0, layer_count); returns the last layer's point outputs (and its pool).
  void Forward(std::span<const float> points, int count, int layer_count, Eigen::MatrixXf* out,
               Eigen::RowVectorXf* pooled) const;

  LiuEncoderConfig config_;
  std::vector<Layer> layers_;
};

// Mean squared reconstruction error over spheres (count x points_per_sphere x input_features).
double LiuReconstructionMse(const LiuNetwork& network, std::span<const float> spheres,
                            int points_per_sphere);

// The encoder in a file's payload (model_files/binary_io.h; the models folder's
// liu_encoder.pbliu, liu.h): the widths (5 i32), the weight count (u64), the weights (f32). Read
// checks the widths, the count and that every weight is finite, and throws InputError(the
// reader's path, "corrupt: ...").
void WriteLiuEncoder(const LiuEncoder& encoder, BinaryWriter& out);
LiuEncoder ReadLiuEncoder(BinaryReader& in);

}  // namespace posebench::recognizer
