// The fuzzer's mutator: the same seed gives the same bytes, and the format-aware operators do what
// they say (a PNG CRC or a container checksum fixed so the parser behind it is reached).
#include "tests/fuzz/mutator.h"

#include <random>
#include <string>

#include <gtest/gtest.h>

namespace posebench::fuzz {
namespace {

const char* kJson = R"({"objects": [{"name": "obj_01_box", "mass_kg": 0.35}], "seed": 3})";

std::string LittleEndian(std::uint64_t value, int size) {
  std::string bytes;
  for (int i = 0; i < size; ++i) bytes.push_back(static_cast<char>(value >> (8 * i) & 0xFF));
  return bytes;
}

// A posebench container (recognizer/model_files/binary_io.h) of a vocabulary payload.
std::string Vocabulary() {
  std::string payload = LittleEndian(2, 4) + LittleEndian(1, 4) + LittleEndian(0, 4) +
                        LittleEndian(0x3F800000, 4) + LittleEndian(0x40000000, 4);
  std::string file = std::string("posebench\0", 10) + LittleEndian(10, 4) + "vocabulary" +
                     LittleEndian(1, 4) + LittleEndian(payload.size(), 8) + payload;
  return file + LittleEndian(Fnv1a64(payload, 0, payload.size()), 8);
}

TEST(MutatorTest, TheSameSeedGivesTheSameBytes) {
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    std::string a = kJson, b = kJson;
    std::mt19937_64 rng_a(seed), rng_b(seed);
    Mutator(rng_a).Mutate(Format::kJson, a);
    Mutator(rng_b).Mutate(Format::kJson, b);
    EXPECT_EQ(a, b) << "seed " << seed;
  }
}

TEST(MutatorTest, ReplaceNumberPutsAWeirdNumberAndNamesTheKey) {
  std::mt19937_64 rng(3);
  Mutator mutator(rng);
  for (int i = 0; i < 20; ++i) {
    std::string text = kJson;
    const Mutation m = mutator.ReplaceNumber(text, /*json_strings=*/true);
    EXPECT_NE(text, kJson);
    EXPECT_TRUE(m.key == "mass_kg" || m.key == "seed") << m.description;
    EXPECT_NE(text.find("obj_01_box"), std::string::npos) << "a digit inside a string changed";
  }
}

TEST(MutatorTest, Crc32AndFnvMatchTheirReferenceValues) {
  const std::string iend = "IEND";
  EXPECT_EQ(Crc32(iend, 0, iend.size()), 0xAE426082u);  // every PNG ends with these bytes
  EXPECT_EQ(Fnv1a64("a", 0, 1), 0xaf63dc4c8601ec8cull);
}

TEST(MutatorTest, ContainerPayloadMutationsKeepTheChecksumRight) {
  std::mt19937_64 rng(11);
  Mutator mutator(rng);
  int payload_mutations = 0;
  for (int i = 0; i < 200; ++i) {
    std::string bytes = Vocabulary();
    const Mutation m = mutator.MutatePosebenchBinary(bytes);
    if (m.description.find("checksum fixed") == std::string::npos) continue;
    ++payload_mutations;
    ASSERT_EQ(bytes.size(), Vocabulary().size()) << m.description;
    const std::size_t payload_offset = 10 + 4 + 10 + 4 + 8, payload_size = 20;
    std::uint64_t checksum = 0;
    for (int b = 7; b >= 0; --b)
      checksum =
          checksum << 8 | static_cast<unsigned char>(bytes[payload_offset + payload_size + b]);
    EXPECT_EQ(checksum, Fnv1a64(bytes, payload_offset, payload_offset + payload_size))
        << m.description;
    EXPECT_NE(bytes, Vocabulary()) << m.description;
  }
  EXPECT_GT(payload_mutations, 100);
}

TEST(MutatorTest, PlyCountLiesChangeTheHeaderOnly) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  std::mt19937_64 rng(5);
  Mutator mutator(rng);
  int header_lies = 0;
  for (int i = 0; i < 100; ++i) {
    std::string bytes = ply;
    const Mutation m = mutator.MutatePly(bytes, /*binary=*/false);
    if (m.description.find("'element vertex 3' ->") == std::string::npos) continue;
    ++header_lies;
    EXPECT_EQ(bytes.substr(bytes.find("end_header")), ply.substr(ply.find("end_header")));
    EXPECT_EQ(bytes.find("element vertex 3\n"), std::string::npos);
  }
  EXPECT_GT(header_lies, 5);
}

}  // namespace
}  // namespace posebench::fuzz
