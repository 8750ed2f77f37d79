#include "tests/support/test_support.h"

#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#ifndef POSEBENCH_DEFAULT_SOURCE_DIR
#define POSEBENCH_DEFAULT_SOURCE_DIR "."
#endif
#ifndef POSEBENCH_DEFAULT_BINARY_DIR
#define POSEBENCH_DEFAULT_BINARY_DIR "."
#endif

namespace posebench::testing {

std::uint64_t TestSeed() {
  if (const char* env = std::getenv("POSEBENCH_TEST_SEED")) return std::strtoull(env, nullptr, 10);
  return 20261213;
}

std::mt19937_64 TestRng(std::uint64_t salt) {
  std::seed_seq seq{static_cast<std::uint32_t>(TestSeed()),
                    static_cast<std::uint32_t>(TestSeed() >> 32), static_cast<std::uint32_t>(salt),
                    static_cast<std::uint32_t>(salt >> 32)};
  return std::mt19937_64(seq);
}

std::filesystem::path SourceDir() {
  if (const char* env = std::getenv("POSEBENCH_SOURCE_DIR")) return env;
  return POSEBENCH_DEFAULT_SOURCE_DIR;
}

std::filesystem::path BinaryDir() {
  if (const char* env = std::getenv("POSEBENCH_BINARY_DIR")) return env;
  return POSEBENCH_DEFAULT_BINARY_DIR;
}

std::optional<std::filesystem::path> SharedMeshesDir() {
  const std::filesystem::path dir = SourceDir() / ".." / "shared" / "meshes";
  std::error_code ec;
  if (std::filesystem::is_directory(dir, ec)) return std::filesystem::weakly_canonical(dir);
  return std::nullopt;
}

TempDir::TempDir(const std::string& prefix) {
  static std::mt19937_64 rng(std::random_device{}());
  const auto base = std::filesystem::temp_directory_path();
  for (;;) {
    path_ = base / (prefix + "_" + std::to_string(rng()));
    if (std::filesystem::create_directory(path_)) break;
  }
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

void WriteFile(const std::filesystem::path& path, const std::string& contents) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << contents;
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

CommandResult RunPosebench(const std::string& arguments) {
  static TempDir dir("posebench_cli");
  const auto binary = BinaryDir() / "tools" / "posebench";
  // A stream, not a chain of operator+ (GCC 12 warns falsely on long chains, -Wrestrict).
  std::ostringstream command;
  command << "'" << binary.string() << "' " << arguments << " > '" << (dir / "out").string()
          << "' 2> '" << (dir / "err").string() << "'";
  const int status = std::system(command.str().c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadFile(dir / "out"),
          ReadFile(dir / "err")};
}

::testing::AssertionResult PosesNear(const Pose& a, const Pose& b, double max_angle_rad,
                                     double max_translation_m) {
  const double angle = a.RotationAngleTo(b);
  const double distance = a.TranslationDistanceTo(b);
  if (angle <= max_angle_rad && distance <= max_translation_m) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "poses differ by " << angle << " rad (max " << max_angle_rad << ") and " << distance
         << " m (max " << max_translation_m << ")\n  a: q=" << a.rotation().coeffs().transpose()
         << " t=" << a.translation().transpose() << "\n  b: q=" << b.rotation().coeffs().transpose()
         << " t=" << b.translation().transpose();
}

std::string ShellQuoted(const std::filesystem::path& path) {
  std::string text = "'";
  for (char c : path.string()) {
    if (c == '\'')
      text.append("'\\''");
    else
      text.push_back(c);
  }
  text.push_back('\'');
  return text;
}

}  // namespace posebench::testing
