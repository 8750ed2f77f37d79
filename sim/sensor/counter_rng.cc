#include "sim/sensor/counter_rng.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace posebench::sim {

const float* GaussianTable() {
  static const std::vector<float> table = [] {
    constexpr int kSize = 1 << kGaussianTableBits;
    constexpr int kSamplesPerSlice = 64;
    std::vector<float> samples(kSize * kSamplesPerSlice);
    CounterRng rng(FrameKey(0x5eed, 0), 0);
    for (size_t i = 0; i < samples.size(); i += 2) rng.Gaussian2f(&samples[i], &samples[i + 1]);
    std::sort(samples.begin(), samples.end());
    std::vector<double> means(kSize, 0.0);
    for (int i = 0; i < kSize; ++i) {
      for (int j = 0; j < kSamplesPerSlice; ++j) means[i] += samples[i * kSamplesPerSlice + j];
      means[i] /= kSamplesPerSlice;
    }
    double mean = 0, squares = 0;
    for (double v : means) mean += v;
    mean /= kSize;
    for (double v : means) squares += (v - mean) * (v - mean);
    const double scale = 1 / std::sqrt(squares / kSize);
    std::vector<float> result(kSize);
    for (int i = 0; i < kSize; ++i) result[i] = static_cast<float>((means[i] - mean) * scale);
    return result;
  }();
  return table.data();
}

}  // namespace posebench::sim
