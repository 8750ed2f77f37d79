#pragma once
// Trains the stacked point feature encoder (seed 003, sec. 3.3: unsupervised, MSE of the
// reconstructed sphere features) with LibTorch. Torch lives in a module of its own
// (libposebench_liu_torch.so, encoder_train_torch.cc), loaded here on first use, so only training
// pays its start-up.

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "recognizer/liu/encoder.h"

namespace posebench::recognizer {

struct LiuEncoderTrainOptions {
  int epochs = 10;
  int batch = 4;  // the paper's b
  float learning_rate = 1e-3f;
  std::uint64_t seed = 0;  // the initial weights and every epoch's order
};

struct LiuEncoderTrainResult {
  LiuEncoder encoder;
  std::vector<float> epoch_loss;  // mean batch loss of each epoch
  float initial_loss = 0.0f;      // over all spheres, before training
  float final_loss = 0.0f;        // over all spheres, after the last step
};

// spheres: count x points_per_sphere x config.input_features floats, normalized features. The
// same seed and spheres give the same weight bytes (one torch thread, no torch RNG).
LiuEncoderTrainResult TrainLiuEncoder(const LiuEncoderConfig& config,
                                      std::span<const float> spheres, int points_per_sphere,
                                      const LiuEncoderTrainOptions& options);

// Where the torch module is: $POSEBENCH_LIU_TORCH_MODULE, else the build's own.
std::filesystem::path LiuTorchModulePath();

}  // namespace posebench::recognizer
