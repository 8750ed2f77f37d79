#include "recognizer/liu/encoder_train.h"

#include <dlfcn.h>

#include <cstdlib>
#include <mutex>
#include <numeric>
#include <random>
#include <string>

#include "core/error.h"
#include "core/random.h"

namespace posebench::recognizer {
namespace {

// Loaded once and never unloaded (torch's static state does not survive dlclose).
PosebenchLiuTrainFunction LoadTrainFunction() {
  static std::mutex mutex;
  static PosebenchLiuTrainFunction function = nullptr;
  const std::lock_guard<std::mutex> lock(mutex);
  if (function != nullptr) return function;
  const std::filesystem::path path = LiuTorchModulePath();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* reason = dlerror();
    throw InputError(path, std::string("cannot load the liu training module (LibTorch, "
                                       "libtorch-dev; set POSEBENCH_LIU_TORCH_MODULE): ") +
                               (reason != nullptr ? reason : "unknown reason"));
  }
  function = reinterpret_cast<PosebenchLiuTrainFunction>(dlsym(handle, "posebench_liu_train"));
  if (function == nullptr) {
    throw InputError(path, "not a liu training module (no posebench_liu_train)");
  }
  return function;
}

}  // namespace

std::filesystem::path LiuTorchModulePath() {
  if (const char* path = std::getenv("POSEBENCH_LIU_TORCH_MODULE"); path != nullptr && *path) {
    return path;
  }
  return POSEBENCH_LIU_TORCH_MODULE;
}

LiuEncoderTrainResult TrainLiuEncoder(const LiuEncoderConfig& config,
                                      std::span<const float> spheres, int points_per_sphere,
                                      const LiuEncoderTrainOptions& options) {
  POSEBENCH_CHECK(options.epochs >= 0 && options.batch > 0 && options.learning_rate > 0.0f);
  const std::size_t per_sphere =
      static_cast<std::size_t>(points_per_sphere) * static_cast<std::size_t>(config.input_features);
  POSEBENCH_CHECK(per_sphere > 0 && !spheres.empty() && spheres.size() % per_sphere == 0)
      << "liu training: " << spheres.size() << " floats are not whole spheres";
  const std::int64_t count = static_cast<std::int64_t>(spheres.size() / per_sphere);

  LiuEncoderTrainResult result;
  result.encoder = InitialLiuEncoder(config, options.seed);

  // Each epoch's order, a Fisher-Yates shuffle from the seed (core/random.h's UniformInt).
  std::vector<std::int64_t> order(static_cast<std::size_t>(count) *
                                  static_cast<std::size_t>(options.epochs));
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    const auto begin = order.begin() + static_cast<std::ptrdiff_t>(epoch) * count;
    std::iota(begin, begin + count, std::int64_t{0});
    std::mt19937_64 rng(DeriveSeed(options.seed, 0x5b0ff1eULL, static_cast<std::uint64_t>(epoch)));
    for (std::int64_t i = count - 1; i > 0; --i) {
      std::swap(begin[i], begin[UniformInt(rng, 0, static_cast<int>(i))]);
    }
  }

  std::vector<float> losses(static_cast<std::size_t>(options.epochs) + 2);
  char error[512] = {};
  PosebenchLiuTrainRequest request{};
  request.abi_version = kLiuTrainAbiVersion;
  request.input_features = config.input_features;
  request.width1 = config.widths[0];
  request.width2 = config.widths[1];
  request.width3 = config.widths[2];
  request.descriptor = config.descriptor;
  request.spheres = spheres.data();
  request.sphere_count = count;
  request.points_per_sphere = points_per_sphere;
  request.order = order.data();
  request.epochs = options.epochs;
  request.batch = options.batch;
  request.learning_rate = options.learning_rate;
  request.weights = result.encoder.weights.data();
  request.weight_count = static_cast<std::int64_t>(result.encoder.weights.size());
  request.losses = losses.data();
  request.error = error;
  request.error_size = sizeof(error);
  if (LoadTrainFunction()(&request) != 0) {
    throw std::runtime_error(error[0] != '\0' ? error : "liu torch module failed");
  }
  result.initial_loss = losses.front();
  result.epoch_loss.assign(losses.begin() + 1, losses.end() - 1);
  result.final_loss = losses.back();
  return result;
}

}  // namespace posebench::recognizer
