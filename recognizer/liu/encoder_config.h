#pragma once
// The stacked point feature encoder of seed 003 (Liu et al., sec. 3.2, Fig. 4-5): its layer list,
// shared by the Eigen forward pass (encoder.cc, recognition) and the LibTorch trainer
// (encoder_train_torch.cc, a separately loaded module). Plain C++17, no project headers, so the
// torch module compiles on its own.
//
// Layers, each a shared per-point linear map (1-D convolution, k = 1):
//   E1 input_features -> w1, ReLU; its max over the sphere's points is stacked onto every point
//   E2 2 w1 -> w2, E3 2 w2 -> w3 (the same); C (center) 2 w3 -> d, ReLU; max-pool = the descriptor
//   D1 2 d -> w3, D2 2 w3 -> w2, D3 2 w2 -> w1 (ReLU, max stacked), OUT 2 w1 -> input_features.
// A layer fed a stacked input [p_i; s] keeps one weight matrix W = [W_p W_s] (out x 2 in, torch's
// Linear layout); it is evaluated as W_p p_i + W_s s + b, the same function with half the work.

#include <cstdint>
#include <string>
#include <vector>

namespace posebench::recognizer {

struct LiuEncoderConfig {
  int input_features = 9;  // x y z r g b nx ny nz
  int widths[3] = {16, 32, 64};
  int descriptor = 64;
};

// The named configurations (recognizer/README.md, "Liu", says why these widths).
inline bool LiuEncoderConfigNamed(const std::string& name, LiuEncoderConfig* config) {
  if (name == "tiny") {
    *config = LiuEncoderConfig{9, {8, 16, 16}, 16};
  } else if (name == "default") {
    *config = LiuEncoderConfig{9, {16, 32, 64}, 64};
  } else if (name == "large") {
    *config = LiuEncoderConfig{9, {32, 64, 128}, 64};
  } else {
    return false;
  }
  return true;
}

struct LiuLayerShape {
  int rows = 0;  // outputs
  int cols = 0;  // inputs (2 x the previous width when stacked)
  bool stacked_input = false;
  bool relu_and_pool = true;  // false only for the output layer
};

// The 8 layers in order: E1 E2 E3 C D1 D2 D3 OUT. The encoder is the first 4.
inline constexpr int kLiuEncoderLayers = 4;
inline std::vector<LiuLayerShape> LiuLayerShapes(const LiuEncoderConfig& c) {
  const int w1 = c.widths[0], w2 = c.widths[1], w3 = c.widths[2], d = c.descriptor;
  return {
      {w1, c.input_features, false, true},
      {w2, 2 * w1, true, true},
      {w3, 2 * w2, true, true},
      {d, 2 * w3, true, true},
      {w3, 2 * d, true, true},
      {w2, 2 * w3, true, true},
      {w1, 2 * w2, true, true},
      {c.input_features, 2 * w1, true, false},
  };
}

// Weights of all layers in one array: per layer W (rows x cols, row-major), then b (rows).
inline std::int64_t LiuWeightCount(const LiuEncoderConfig& c) {
  std::int64_t count = 0;
  for (const LiuLayerShape& s : LiuLayerShapes(c)) {
    count += static_cast<std::int64_t>(s.rows) * s.cols + s.rows;
  }
  return count;
}

}  // namespace posebench::recognizer

// The C interface of the torch module (libposebench_liu_torch.so), loaded with dlopen by
// encoder_train.cc only when `train --method liu` runs: linking libtorch into posebench would cost
// every process 0.52 s of start-up (measured, recognizer/README.md "Liu").
extern "C" {
inline constexpr std::uint32_t kLiuTrainAbiVersion = 1;

struct PosebenchLiuTrainRequest {
  std::uint32_t abi_version;
  // The network.
  std::int32_t input_features, width1, width2, width3, descriptor;
  // spheres: sphere_count x points_per_sphere x input_features floats, normalized features.
  const float* spheres;
  std::int64_t sphere_count;
  std::int32_t points_per_sphere;
  // order: epochs x sphere_count indices, each epoch's shuffle (the caller draws it: the module
  // has no randomness of its own).
  const std::int64_t* order;
  std::int32_t epochs, batch;
  float learning_rate;
  // In: the initial weights (LiuWeightCount floats, layout above). Out: the trained weights.
  float* weights;
  std::int64_t weight_count;
  // Out: the loss over all spheres before training, the mean batch loss of each epoch, then the
  // loss over all spheres after the last step: epochs + 2 floats.
  float* losses;
  // Out: a one-line reason when the call returns nonzero.
  char* error;
  std::int32_t error_size;
};

typedef int (*PosebenchLiuTrainFunction)(PosebenchLiuTrainRequest* request);
}
