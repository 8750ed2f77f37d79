// The LibTorch trainer of the stacked point feature encoder (encoder_config.h), built as a module
// of its own (libposebench_liu_torch.so) and loaded by encoder_train.cc. The only file that
// includes torch. Deterministic: one intra-op and one inter-op thread (ATen's reductions split by
// thread count, pytorch#88718), no torch RNG (the caller gives the weights and every epoch's
// order), Adam from torch::optim.

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <mutex>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "recognizer/liu/encoder_config.h"

namespace {

using posebench::recognizer::LiuEncoderConfig;
using posebench::recognizer::LiuLayerShape;
using posebench::recognizer::LiuLayerShapes;

struct Layer {
  torch::Tensor weight;  // rows x cols
  torch::Tensor bias;    // rows
  LiuLayerShape shape;
};

// x: batch x n x cols (the stacked input as [points; pooled]) -> batch x n x rows.
// A stacked layer gets the point half and the pooled half apart: W_p p + W_s s + b.
struct Stacked {
  torch::Tensor points;  // batch x n x c
  torch::Tensor pooled;  // batch x c (undefined for the first layer)
};

Stacked Apply(const Layer& layer, const Stacked& in, torch::Tensor* out_points) {
  torch::Tensor y;
  if (layer.shape.stacked_input) {
    const int64_t c = layer.shape.cols / 2;
    const torch::Tensor w_points = layer.weight.narrow(1, 0, c);
    const torch::Tensor w_pooled = layer.weight.narrow(1, c, c);
    y = torch::matmul(in.points, w_points.t()) +
        (torch::matmul(in.pooled, w_pooled.t()) + layer.bias).unsqueeze(1);
  } else {
    y = torch::matmul(in.points, layer.weight.t()) + layer.bias;
  }
  if (!layer.shape.relu_and_pool) {
    *out_points = y;
    return {};
  }
  y = torch::relu(y);
  return {y, std::get<0>(y.max(1))};
}

torch::Tensor Reconstruct(const std::vector<Layer>& layers, const torch::Tensor& x) {
  Stacked s{x, torch::Tensor()};
  torch::Tensor out;
  for (const Layer& layer : layers) s = Apply(layer, s, &out);
  return out;
}

// The mean squared error over all spheres, in batches (one pass over every sphere at once would
// take gigabytes).
float MeanLoss(const std::vector<Layer>& layers, const torch::Tensor& spheres) {
  torch::NoGradGuard guard;
  const std::int64_t count = spheres.size(0);
  double sum = 0.0;
  for (std::int64_t start = 0; start < count; start += 256) {
    const std::int64_t n = std::min<std::int64_t>(256, count - start);
    const torch::Tensor x = spheres.narrow(0, start, n);
    sum += torch::mse_loss(Reconstruct(layers, x), x, at::Reduction::Sum).item<double>();
  }
  return static_cast<float>(sum / static_cast<double>(spheres.numel()));
}

void SetError(PosebenchLiuTrainRequest* r, const std::string& message) {
  if (r->error == nullptr || r->error_size <= 0) return;
  std::snprintf(r->error, static_cast<std::size_t>(r->error_size), "%s", message.c_str());
}

int Train(PosebenchLiuTrainRequest* r) {
  if (r->abi_version != kLiuTrainAbiVersion) {
    SetError(r, "liu torch module: ABI version " + std::to_string(r->abi_version) +
                    ", this module is " + std::to_string(kLiuTrainAbiVersion));
    return 1;
  }
  const LiuEncoderConfig config{
      r->input_features, {r->width1, r->width2, r->width3}, r->descriptor};
  if (posebench::recognizer::LiuWeightCount(config) != r->weight_count || r->sphere_count <= 0 ||
      r->points_per_sphere <= 0 || r->batch <= 0 || r->epochs < 0) {
    SetError(r, "liu torch module: inconsistent request");
    return 1;
  }
  static std::once_flag interop_once;
  std::call_once(interop_once, [] {
    try {
      at::set_num_interop_threads(1);
    } catch (const std::exception&) {
      // Already set by an earlier use in this process: it only stays one thread if it was one.
    }
  });
  // One intra-op thread while training, the caller's count again afterwards (also on a throw).
  struct ThreadsGuard {
    int previous = at::get_num_threads();
    ThreadsGuard() { at::set_num_threads(1); }
    ~ThreadsGuard() { at::set_num_threads(previous); }
  } threads_guard;

  // The weights as leaf tensors, copied in (the caller's buffer stays the caller's).
  std::vector<Layer> layers;
  std::vector<torch::Tensor> parameters;
  const float* w = r->weights;
  for (const LiuLayerShape& shape : LiuLayerShapes(config)) {
    Layer layer;
    layer.shape = shape;
    layer.weight =
        torch::from_blob(const_cast<float*>(w), {shape.rows, shape.cols}, torch::kFloat32)
            .clone()
            .set_requires_grad(true);
    w += static_cast<std::int64_t>(shape.rows) * shape.cols;
    layer.bias = torch::from_blob(const_cast<float*>(w), {shape.rows}, torch::kFloat32)
                     .clone()
                     .set_requires_grad(true);
    w += shape.rows;
    parameters.push_back(layer.weight);
    parameters.push_back(layer.bias);
    layers.push_back(layer);
  }
  const torch::Tensor spheres =
      torch::from_blob(const_cast<float*>(r->spheres),
                       {r->sphere_count, r->points_per_sphere, r->input_features}, torch::kFloat32);
  r->losses[0] = MeanLoss(layers, spheres);
  torch::optim::Adam optimizer(parameters, torch::optim::AdamOptions(r->learning_rate));
  for (int epoch = 0; epoch < r->epochs; ++epoch) {
    const std::int64_t* order = r->order + static_cast<std::int64_t>(epoch) * r->sphere_count;
    double loss_sum = 0.0;
    std::int64_t batches = 0;
    for (std::int64_t start = 0; start < r->sphere_count; start += r->batch) {
      const std::int64_t count = std::min<std::int64_t>(r->batch, r->sphere_count - start);
      const torch::Tensor index =
          torch::from_blob(const_cast<std::int64_t*>(order + start), {count}, torch::kInt64);
      const torch::Tensor x = spheres.index_select(0, index);
      optimizer.zero_grad();
      const torch::Tensor loss = torch::mse_loss(Reconstruct(layers, x), x);
      loss.backward();
      optimizer.step();
      loss_sum += loss.item<double>();
      ++batches;
    }
    r->losses[epoch + 1] = static_cast<float>(loss_sum / static_cast<double>(batches));
  }
  r->losses[r->epochs + 1] = MeanLoss(layers, spheres);
  float* out = r->weights;
  for (const Layer& layer : layers) {
    const torch::Tensor weight = layer.weight.detach().contiguous();
    const torch::Tensor bias = layer.bias.detach().contiguous();
    std::memcpy(out, weight.data_ptr<float>(),
                sizeof(float) * static_cast<std::size_t>(weight.numel()));
    out += weight.numel();
    std::memcpy(out, bias.data_ptr<float>(),
                sizeof(float) * static_cast<std::size_t>(bias.numel()));
    out += bias.numel();
  }
  return 0;
}

}  // namespace

extern "C" __attribute__((visibility("default"))) int posebench_liu_train(
    PosebenchLiuTrainRequest* request) {
  try {
    return Train(request);
  } catch (const std::exception& e) {
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    SetError(request, "liu torch module: " + what);
    return 1;
  }
}
