#include "recognizer/liu/encoder.h"

#include <cmath>
#include <random>
#include <string>

#include "core/error.h"
#include "core/random.h"
#include "recognizer/model_files/binary_io.h"

namespace posebench::recognizer {
namespace {

bool ConfigValid(const LiuEncoderConfig& c) {
  const auto ok = [](int v) { return v > 0 && v <= 4096; };
  return ok(c.input_features) && ok(c.widths[0]) && ok(c.widths[1]) && ok(c.widths[2]) &&
         ok(c.descriptor);
}

}  // namespace

void CheckLiuEncoder(const LiuEncoder& encoder) {
  POSEBENCH_CHECK(ConfigValid(encoder.config)) << "liu encoder widths must be in 1..4096";
  POSEBENCH_CHECK(static_cast<std::int64_t>(encoder.weights.size()) ==
                  LiuWeightCount(encoder.config))
      << "liu encoder has " << encoder.weights.size() << " weights, its config needs "
      << LiuWeightCount(encoder.config);
}

LiuEncoder InitialLiuEncoder(const LiuEncoderConfig& config, std::uint64_t seed) {
  LiuEncoder encoder{config, {}};
  POSEBENCH_CHECK(ConfigValid(config)) << "liu encoder widths must be in 1..4096";
  encoder.weights.reserve(static_cast<std::size_t>(LiuWeightCount(config)));
  int layer_index = 0;
  for (const LiuLayerShape& shape : LiuLayerShapes(config)) {
    std::mt19937_64 rng(
        DeriveSeed(seed, 0x11a0e4c0deULL, static_cast<std::uint64_t>(layer_index++)));
    const double bound = 1.0 / std::sqrt(static_cast<double>(shape.cols));
    const int count = shape.rows * shape.cols + shape.rows;
    for (int i = 0; i < count; ++i) {
      encoder.weights.push_back(static_cast<float>(UniformIn(rng, -bound, bound)));
    }
  }
  return encoder;
}

LiuNetwork::LiuNetwork(const LiuEncoder& encoder) : config_(encoder.config) {
  CheckLiuEncoder(encoder);
  const float* w = encoder.weights.data();
  for (const LiuLayerShape& shape : LiuLayerShapes(config_)) {
    using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const Eigen::Map<const RowMajor> weight(w, shape.rows, shape.cols);
    Layer layer;
    if (shape.stacked_input) {
      const int half = shape.cols / 2;
      layer.points_t = weight.leftCols(half).transpose();
      layer.pooled_t = weight.rightCols(half).transpose();
    } else {
      layer.points_t = weight.transpose();
    }
    w += static_cast<std::ptrdiff_t>(shape.rows) * shape.cols;
    layer.bias = Eigen::Map<const Eigen::RowVectorXf>(w, shape.rows);
    w += shape.rows;
    layer.relu_and_pool = shape.relu_and_pool;
    layers_.push_back(std::move(layer));
  }
}

void LiuNetwork::Forward(std::span<const float> points, int count, int layer_count,
                         Eigen::MatrixXf* out, Eigen::RowVectorXf* pooled) const {
  POSEBENCH_CHECK(count > 0 &&
                  points.size() == static_cast<std::size_t>(count) *
                                       static_cast<std::size_t>(config_.input_features))
      << "liu encoder: " << points.size() << " floats for " << count << " points";
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::MatrixXf x = Eigen::Map<const RowMajor>(points.data(), count, config_.input_features);
  Eigen::RowVectorXf s;
  for (int l = 0; l < layer_count; ++l) {
    const Layer& layer = layers_[static_cast<std::size_t>(l)];
    Eigen::RowVectorXf offset = layer.bias;
    if (layer.pooled_t.size() > 0) offset.noalias() += s * layer.pooled_t;
    Eigen::MatrixXf y = x * layer.points_t;
    y.rowwise() += offset;
    if (layer.relu_and_pool) {
      y = y.cwiseMax(0.0f);
      s = y.colwise().maxCoeff();
    }
    x = std::move(y);
  }
  *out = std::move(x);
  *pooled = std::move(s);
}

void LiuNetwork::Describe(std::span<const float> points, int count,
                          std::span<float> descriptor) const {
  POSEBENCH_CHECK(descriptor.size() == static_cast<std::size_t>(config_.descriptor));
  Eigen::MatrixXf out;
  Eigen::RowVectorXf pooled;
  Forward(points, count, kLiuEncoderLayers, &out, &pooled);
  Eigen::Map<Eigen::RowVectorXf>(descriptor.data(), config_.descriptor) = pooled;
}

void LiuNetwork::Reconstruct(std::span<const float> points, int count,
                             std::span<float> output) const {
  POSEBENCH_CHECK(output.size() == points.size());
  Eigen::MatrixXf out;
  Eigen::RowVectorXf pooled;
  Forward(points, count, static_cast<int>(layers_.size()), &out, &pooled);
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<RowMajor>(output.data(), count, config_.input_features) = out;
}

double LiuReconstructionMse(const LiuNetwork& network, std::span<const float> spheres,
                            int points_per_sphere) {
  const std::size_t per_sphere = static_cast<std::size_t>(points_per_sphere) *
                                 static_cast<std::size_t>(network.config().input_features);
  POSEBENCH_CHECK(per_sphere > 0 && spheres.size() % per_sphere == 0 && !spheres.empty());
  std::vector<float> output(per_sphere);
  double sum = 0.0;
  for (std::size_t start = 0; start < spheres.size(); start += per_sphere) {
    const std::span<const float> sphere = spheres.subspan(start, per_sphere);
    network.Reconstruct(sphere, points_per_sphere, output);
    for (std::size_t i = 0; i < per_sphere; ++i) {
      const double d = static_cast<double>(output[i]) - static_cast<double>(sphere[i]);
      sum += d * d;
    }
  }
  return sum / static_cast<double>(spheres.size());
}

void WriteLiuEncoder(const LiuEncoder& encoder, BinaryWriter& out) {
  CheckLiuEncoder(encoder);
  out.I32(encoder.config.input_features);
  for (const int w : encoder.config.widths) out.I32(w);
  out.I32(encoder.config.descriptor);
  out.U64(encoder.weights.size());
  out.F32s(encoder.weights);
}

LiuEncoder ReadLiuEncoder(BinaryReader& in) {
  const std::filesystem::path& path = in.path();
  LiuEncoder encoder;
  encoder.config.input_features = in.I32();
  for (int& w : encoder.config.widths) w = in.I32();
  encoder.config.descriptor = in.I32();
  if (!ConfigValid(encoder.config)) {
    throw InputError(path, "corrupt: encoder layer widths outside 1..4096");
  }
  const std::uint64_t count = in.U64();
  if (count != static_cast<std::uint64_t>(LiuWeightCount(encoder.config))) {
    throw InputError(path, "corrupt: " + std::to_string(count) +
                               " encoder weights, its widths need " +
                               std::to_string(LiuWeightCount(encoder.config)));
  }
  encoder.weights.resize(count);
  in.F32s(encoder.weights);
  for (const float w : encoder.weights) {
    if (!std::isfinite(w)) throw InputError(path, "corrupt: an encoder weight is not finite");
  }
  return encoder;
}

}  // namespace posebench::recognizer
