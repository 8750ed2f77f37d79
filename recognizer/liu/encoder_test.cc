#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "core/error.h"
#include "core/random.h"
#include "recognizer/liu/encoder.h"
#include "recognizer/liu/encoder_train.h"

namespace posebench::recognizer {
namespace {

namespace fs = std::filesystem;

LiuEncoderConfig Tiny() {
  LiuEncoderConfig config;
  EXPECT_TRUE(LiuEncoderConfigNamed("tiny", &config));
  return config;
}

// A sphere of `count` normalized points on a plane (or two, a corner) through its center: xyz in
// the unit ball, a color that varies along the surface, the plane's unit normal.
std::vector<float> SurfaceSphere(std::mt19937_64& rng, int count) {
  const Eigen::Vector3f n1 = RandomRotation(rng).toRotationMatrix().col(2).cast<float>();
  const Eigen::Vector3f n2 = RandomRotation(rng).toRotationMatrix().col(2).cast<float>();
  const bool corner = Chance(rng, 0.5);
  const Eigen::Vector3f color(static_cast<float>(Uniform01(rng)),
                              static_cast<float>(Uniform01(rng)),
                              static_cast<float>(Uniform01(rng)));
  std::vector<float> sphere;
  while (static_cast<int>(sphere.size()) < count * 9) {
    Eigen::Vector3f p(static_cast<float>(UniformIn(rng, -1, 1)),
                      static_cast<float>(UniformIn(rng, -1, 1)),
                      static_cast<float>(UniformIn(rng, -1, 1)));
    if (p.norm() > 1.0f) continue;
    const bool second = corner && p.dot(n2) > 0.0f;
    const Eigen::Vector3f n = second ? n2 : n1;
    p -= n * p.dot(n);
    const Eigen::Vector3f c = (color + 0.3f * p).cwiseMax(0.0f).cwiseMin(1.0f);
    for (int k = 0; k < 3; ++k) sphere.push_back(p[k]);
    for (int k = 0; k < 3; ++k) sphere.push_back(c[k]);
    for (int k = 0; k < 3; ++k) sphere.push_back(n[k]);
  }
  return sphere;
}

std::vector<float> Spheres(int spheres, int points, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<float> all;
  for (int i = 0; i < spheres; ++i) {
    const std::vector<float> s = SurfaceSphere(rng, points);
    all.insert(all.end(), s.begin(), s.end());
  }
  return all;
}

// The paper's layer literally: the previous layer's pooled feature concatenated onto every point,
// one matrix product with the whole W. The network must equal it.
std::vector<float> LiteralDescriptor(const LiuEncoder& e, const std::vector<float>& points, int m) {
  const std::vector<LiuLayerShape> shapes = LiuLayerShapes(e.config);
  Eigen::MatrixXf x(m, e.config.input_features);
  for (int i = 0; i < m; ++i)
    for (int k = 0; k < e.config.input_features; ++k)
      x(i, k) = points[static_cast<std::size_t>(i * e.config.input_features + k)];
  const float* w = e.weights.data();
  Eigen::RowVectorXf pooled;
  for (int l = 0; l < kLiuEncoderLayers; ++l) {
    const LiuLayerShape& s = shapes[static_cast<std::size_t>(l)];
    Eigen::MatrixXf in = x;
    if (s.stacked_input) {
      in.resize(m, s.cols);
      in << x, pooled.replicate(m, 1);
    }
    Eigen::MatrixXf weight(s.rows, s.cols);
    for (int r = 0; r < s.rows; ++r)
      for (int c = 0; c < s.cols; ++c) weight(r, c) = *w++;
    Eigen::RowVectorXf bias(s.rows);
    for (int r = 0; r < s.rows; ++r) bias[r] = *w++;
    Eigen::MatrixXf y = in * weight.transpose();
    y.rowwise() += bias;
    x = y.cwiseMax(0.0f);
    pooled = x.colwise().maxCoeff();
  }
  return {pooled.data(), pooled.data() + pooled.size()};
}

TEST(LiuEncoderTest, SplitLayersEqualTheLiteralConcatenation) {
  const LiuEncoder encoder = InitialLiuEncoder(Tiny(), 7);
  const LiuNetwork network(encoder);
  std::mt19937_64 rng(3);
  const std::vector<float> sphere = SurfaceSphere(rng, 100);
  std::vector<float> descriptor(static_cast<std::size_t>(encoder.config.descriptor));
  network.Describe(sphere, 100, descriptor);
  const std::vector<float> literal = LiteralDescriptor(encoder, sphere, 100);
  ASSERT_EQ(literal.size(), descriptor.size());
  float largest = 0.0f;
  for (std::size_t i = 0; i < literal.size(); ++i) {
    EXPECT_NEAR(descriptor[i], literal[i], 1e-5f * (1.0f + std::abs(literal[i]))) << i;
    largest = std::max(largest, std::abs(literal[i]));
  }
  EXPECT_GT(largest, 0.01f);  // not all zero after the ReLUs
}

TEST(LiuEncoderTest, DescriptorIsAFunctionOfThePointSet) {
  const LiuEncoder encoder = InitialLiuEncoder(Tiny(), 7);
  const LiuNetwork network(encoder);
  std::mt19937_64 rng(4);
  const std::vector<float> sphere = SurfaceSphere(rng, 40);
  // Reversed order, and the 40 points repeated to 64 (the paper's repeated random sampling).
  std::vector<float> reversed, repeated = sphere;
  for (int i = 39; i >= 0; --i)
    reversed.insert(reversed.end(), sphere.begin() + i * 9, sphere.begin() + i * 9 + 9);
  for (int i = 0; i < 24; ++i) {
    const int j = UniformInt(rng, 0, 39);
    repeated.insert(repeated.end(), sphere.begin() + j * 9, sphere.begin() + j * 9 + 9);
  }
  const std::size_t d = static_cast<std::size_t>(encoder.config.descriptor);
  std::vector<float> a(d), b(d), c(d);
  network.Describe(sphere, 40, a);
  network.Describe(reversed, 40, b);
  network.Describe(repeated, 64, c);
  for (std::size_t i = 0; i < d; ++i) {
    EXPECT_NEAR(a[i], b[i], 1e-6f);
    EXPECT_NEAR(a[i], c[i], 1e-6f);
  }
}

TEST(LiuEncoderTest, InitialWeightsFollowTheSeedAndTheFanIn) {
  const LiuEncoder a = InitialLiuEncoder(Tiny(), 1), b = InitialLiuEncoder(Tiny(), 1),
                   c = InitialLiuEncoder(Tiny(), 2);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_NE(a.weights, c.weights);
  ASSERT_EQ(static_cast<std::int64_t>(a.weights.size()), LiuWeightCount(a.config));
  // The first layer's weights lie within 1/sqrt(9) and fill most of that range.
  float largest = 0.0f;
  for (int i = 0; i < 8 * 9; ++i)
    largest = std::max(largest, std::abs(a.weights[static_cast<std::size_t>(i)]));
  EXPECT_LE(largest, 1.0f / 3.0f);
  EXPECT_GT(largest, 0.25f);
}

TEST(LiuEncoderFileTest, RoundTripAndBadFiles) {
  const fs::path dir = fs::path(::testing::TempDir()) / "liu_encoder_file";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const LiuEncoder encoder = InitialLiuEncoder(Tiny(), 5);
  const fs::path path = dir / "liu_encoder.pbliu";
  // As a models folder stores it: the encoder's payload in the binary container.
  const auto save = [](const LiuEncoder& e, const fs::path& p) {
    BinaryWriter out;
    WriteLiuEncoder(e, out);
    WriteBinaryFile(p, "liu encoder", 1, out.bytes());
  };
  const auto load = [](const fs::path& p) {
    const std::string payload = ReadBinaryFile(p, "liu encoder", 1);
    BinaryReader in(payload, p);
    LiuEncoder e = ReadLiuEncoder(in);
    in.ExpectEnd();
    return e;
  };
  save(encoder, path);
  const LiuEncoder loaded = load(path);
  EXPECT_EQ(loaded.weights, encoder.weights);
  EXPECT_EQ(loaded.config.descriptor, encoder.config.descriptor);

  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto write = [&](const std::string& name, const std::string& content) {
    std::ofstream(dir / name, std::ios::binary) << content;
    return dir / name;
  };
  const auto message = [&](const fs::path& p) {
    try {
      load(p);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string truncated =
      message(write("truncated.pbliu", bytes.substr(0, bytes.size() / 2)));
  EXPECT_NE(truncated.find("truncated.pbliu: "), std::string::npos) << truncated;
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x40);
  const std::string corrupt = message(write("corrupt.pbliu", flipped));
  EXPECT_NE(corrupt.find("corrupt"), std::string::npos) << corrupt;
  EXPECT_NE(message(dir / "missing.pbliu").find("missing.pbliu"), std::string::npos);
  // Implausible widths inside an intact container.
  LiuEncoder wide = encoder;
  wide.config.widths[1] = 5000;
  BinaryWriter out;
  out.I32(9);
  for (const int w : wide.config.widths) out.I32(w);
  out.I32(16);
  out.U64(0);
  WriteBinaryFile(dir / "wide.pbliu", "liu encoder", 1, out.bytes());
  const std::string widths = message(dir / "wide.pbliu");
  EXPECT_NE(widths.find("wide.pbliu: corrupt: encoder layer widths"), std::string::npos) << widths;
  for (const std::string& m : {truncated, corrupt, widths})
    EXPECT_EQ(m.find('\n'), std::string::npos);
}

// Training needs the torch module of this build.
TEST(LiuEncoderTrainTest, LossFallsAndTheSameSeedGivesTheSameBytes) {
  const int points = 64;
  const std::vector<float> spheres = Spheres(512, points, 11);
  LiuEncoderTrainOptions options;
  options.epochs = 12;
  options.batch = 4;
  options.learning_rate = 3e-3f;
  options.seed = 21;
  const LiuEncoderTrainResult a = TrainLiuEncoder(Tiny(), spheres, points, options);
  const LiuEncoderTrainResult b = TrainLiuEncoder(Tiny(), spheres, points, options);
  std::printf("liu tiny: loss %.4f before, epochs", a.initial_loss);
  for (const float l : a.epoch_loss) std::printf(" %.4f", l);
  std::printf(", %.4f after\n", a.final_loss);
  ASSERT_EQ(a.epoch_loss.size(), 12u);
  // Against the best constant output (each feature's mean): its loss is the features' variance.
  double variance = 0.0;
  for (int k = 0; k < 9; ++k) {
    double sum = 0.0, sum2 = 0.0;
    const std::size_t n = spheres.size() / 9;
    for (std::size_t i = 0; i < n; ++i) {
      sum += spheres[i * 9 + static_cast<std::size_t>(k)];
      sum2 += spheres[i * 9 + static_cast<std::size_t>(k)] *
              spheres[i * 9 + static_cast<std::size_t>(k)];
    }
    variance += (sum2 / static_cast<double>(n) -
                 (sum / static_cast<double>(n)) * (sum / static_cast<double>(n))) /
                9.0;
  }
  std::printf("liu tiny: the constant output's loss %.4f\n", variance);
  EXPECT_LT(a.final_loss, 0.5f * a.initial_loss);
  EXPECT_LT(a.final_loss, 0.6 * variance);
  EXPECT_EQ(a.encoder.weights, b.encoder.weights);  // bitwise: float == float
  EXPECT_EQ(a.epoch_loss, b.epoch_loss);
  EXPECT_NE(a.encoder.weights, InitialLiuEncoder(Tiny(), 21).weights);

  // The Eigen forward pass (recognition) equals torch's (training) on the trained network.
  const double eigen_mse = LiuReconstructionMse(LiuNetwork(a.encoder), spheres, points);
  EXPECT_NEAR(eigen_mse, a.final_loss, 1e-5 * (1.0 + a.final_loss));
  const double eigen_initial =
      LiuReconstructionMse(LiuNetwork(InitialLiuEncoder(Tiny(), 21)), spheres, points);
  EXPECT_NEAR(eigen_initial, a.initial_loss, 1e-5 * (1.0 + a.initial_loss));

  // Another seed: other weights.
  options.seed = 22;
  EXPECT_NE(TrainLiuEncoder(Tiny(), spheres, points, options).encoder.weights, a.encoder.weights);
}

}  // namespace
}  // namespace posebench::recognizer
