#pragma once
// The fuzzer's seeded mutator: one or a few mutations of a file's bytes, aware of its format where
// that finds more (a PLY header's counts, a glTF accessor, a PNG chunk, a posebench container's
// payload behind its checksum), byte-level otherwise. Every choice draws from the generator it is
// given, so the same seed gives the same bytes.

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace posebench::fuzz {

enum class Format {
  kJson,             // BOP JSON, scene and suite files, models.json, results_stages.json
  kGltf,             // glTF JSON (accessors, buffers, images get targeted lies)
  kGlb,              // binary glTF: header, JSON chunk, BIN chunk
  kPlyAscii,         //
  kPlyBinary,        // binary_little_endian, vertex element of scalars, face list
  kObj,              //
  kMtl,              //
  kStlAscii,         //
  kStlBinary,        // 80-byte header, u32 triangle count, 50 bytes per triangle
  kOff,              //
  kPng,              //
  kCsv,              // BOP results CSV
  kPosebenchBinary,  // recognizer/model_files/binary_io.h container (.pbmodel, .pbvocab)
  kBytes,            // anything else (a glTF .bin buffer): byte-level only
};

// One applied mutation: what was done, for the report, and the JSON key (or flag) it touched,
// which an error message may name instead of the file.
struct Mutation {
  std::string description;
  std::string key;
};

class Mutator {
 public:
  explicit Mutator(std::mt19937_64& rng) : rng_(rng) {}

  // Applies 1 to 3 mutations (mostly 1) of the format's operators to `bytes`.
  std::vector<Mutation> Mutate(Format format, std::string& bytes);
  // One mutation of the format's operators.
  Mutation MutateOnce(Format format, std::string& bytes);

  // A number literal that parsers get wrong: overflow, underflow, NaN, huge counts, negatives.
  std::string WeirdNumber();
  // All of them, in a fixed order (the flag targets go through them one by one).
  static const std::vector<std::string>& WeirdNumbers();

  // Byte-level operators (any format).
  Mutation FlipBytes(std::string& bytes);
  Mutation InsertBytes(std::string& bytes);
  Mutation DeleteBytes(std::string& bytes);
  Mutation Truncate(std::string& bytes);

  // Text operators: one number token replaced by WeirdNumber(); a line deleted or duplicated.
  Mutation ReplaceNumber(std::string& text, bool json_strings);
  Mutation MutateLines(std::string& text);

  // Format-aware operators. Each falls back to a byte-level one when the input is not what it
  // expects (an earlier mutation may have broken it).
  Mutation MutateJson(std::string& text);  // tree-aware: types, keys, duplicates, nesting
  Mutation MutateGltf(std::string& text);  // JSON, plus lying counts and lengths
  Mutation MutateGlb(std::string& bytes);
  Mutation MutatePly(std::string& bytes, bool binary);
  Mutation MutateObj(std::string& text);
  Mutation MutateMtl(std::string& text);
  Mutation MutateStlBinary(std::string& bytes);
  Mutation MutateOff(std::string& text);
  Mutation MutatePng(std::string& bytes);
  Mutation MutateCsv(std::string& text);
  Mutation MutatePosebenchBinary(std::string& bytes);

 private:
  // Uniform in [0, n); n > 0.
  std::size_t Below(std::size_t n) {
    return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }
  bool Chance(double p) { return std::uniform_real_distribution<double>(0, 1)(rng_) < p; }
  template <typename T>
  const T& Pick(const std::vector<T>& items) {
    return items[Below(items.size())];
  }
  Mutation ByteLevel(std::string& bytes);
  // `count` replaced by a lie: 0, one more, one less, a huge count or a negative one.
  std::string LyingCount(long long count);

  std::mt19937_64& rng_;
};

// CRC-32 as PNG uses it (ISO 3309, polynomial 0xEDB88320).
std::uint32_t Crc32(const std::string& bytes, std::size_t begin, std::size_t end);
// FNV-1a 64, the posebench container's checksum (recognizer/model_files/binary_io.h).
std::uint64_t Fnv1a64(const std::string& bytes, std::size_t begin, std::size_t end);

}  // namespace posebench::fuzz
