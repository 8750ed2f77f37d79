#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <random>
#include <vector>

#include "core/error.h"
#include "core/io/glb_writer.h"
#include "core/io/mesh_io.h"
#include "core/util.h"
#include "pipelines/benchmarks/load_benchmark.h"

namespace posebench::pipelines {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// A UV sphere of about `triangles` triangles, radius 0.1 m, with a 512x512 texture.
Mesh MakeSphere(int triangles) {
  const int rings = std::max(4, static_cast<int>(std::sqrt(triangles / 2.0)));
  const int segments = std::max(4, triangles / (2 * rings));
  Mesh mesh;
  for (int r = 0; r <= rings; ++r) {
    const double theta = M_PI * r / rings;
    for (int s = 0; s <= segments; ++s) {
      const double phi = 2 * M_PI * s / segments;
      const Eigen::Vector3f n(float(std::sin(theta) * std::cos(phi)),
                              float(std::sin(theta) * std::sin(phi)), float(std::cos(theta)));
      mesh.positions_m.push_back(0.1f * n);
      mesh.normals.push_back(n);
      mesh.uvs.emplace_back(float(s) / segments, float(r) / rings);
    }
  }
  for (int r = 0; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const std::uint32_t a = r * (segments + 1) + s, b = a + segments + 1;
      mesh.triangles.push_back({a, b, a + 1});
      mesh.triangles.push_back({a + 1, b, b + 1});
    }
  mesh.triangle_materials.assign(mesh.triangles.size(), 0);
  Material material;
  material.name = "checker";
  material.base_color_bgr = cv::Mat(512, 512, CV_8UC3);
  for (int y = 0; y < 512; ++y)
    for (int x = 0; x < 512; ++x)
      material.base_color_bgr.at<cv::Vec3b>(y, x) =
          ((x / 32 + y / 32) % 2) ? cv::Vec3b(200, 120, 40) : cv::Vec3b(30, 60, 220);
  mesh.materials.push_back(material);
  return mesh;
}

double ReadBytesSeconds(const std::filesystem::path& path) {
  const auto start = Clock::now();
  std::ifstream in(path, std::ios::binary);
  std::vector<char> bytes(std::filesystem::file_size(path));
  in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return Seconds(start);
}

}  // namespace

void LoadBenchmarkOptions::Check() const {
  if (triangles < 2 || triangles > 50'000'000)
    throw InputError("--triangles: must be in 2..50000000, got " + std::to_string(triangles));
  if (repetitions < 1 || repetitions > 100)
    throw InputError("--repetitions: must be in 1..100, got " + std::to_string(repetitions));
}

int RunLoadBenchmark(const LoadBenchmarkOptions& options, std::ostream& out) {
  options.Check();
  const Mesh mesh = MakeSphere(options.triangles);
  const auto dir = std::filesystem::temp_directory_path() /
                   ("posebench_bench_load_" + std::to_string(std::random_device{}()));
  std::filesystem::create_directories(dir);
  struct Entry {
    const char* name;
    std::filesystem::path path;
  };
  std::vector<Entry> entries = {{"GLB (tinygltf)", dir / "mesh.glb"},
                                {"PLY binary (assimp)", dir / "mesh.ply"},
                                {"OBJ (assimp)", dir / "mesh.obj"},
                                {"STL binary (assimp)", dir / "mesh.stl"}};
  SaveGlb(mesh, entries[0].path);
  SaveMeshWithAssimp(mesh, "plyb", entries[1].path);
  SaveMeshWithAssimp(mesh, "obj", entries[2].path);
  SaveMeshWithAssimp(mesh, "stlb", entries[3].path);

  out << "mesh load benchmark: " << mesh.triangles.size() << " triangles, "
      << mesh.positions_m.size() << " vertices, median of " << options.repetitions << "\n";
  out << std::fixed << std::setprecision(3);
  for (const Entry& e : entries) {
    std::vector<double> load, read;
    size_t loaded_triangles = 0;
    for (int i = 0; i < options.repetitions; ++i) {
      read.push_back(ReadBytesSeconds(e.path));
      const auto start = Clock::now();
      loaded_triangles = LoadMesh(e.path).triangles.size();
      load.push_back(Seconds(start));
    }
    const double mb = std::filesystem::file_size(e.path) / 1e6;
    out << "  " << std::left << std::setw(22) << e.name << std::right << std::setw(8) << mb
        << " MB  load " << Median(load) << " s  (" << loaded_triangles << " triangles)  read bytes "
        << Median(read) << " s  ratio load/read " << std::setprecision(1)
        << Median(load) / std::max(Median(read), 1e-9) << std::setprecision(3) << "\n";
  }
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  return 0;
}

}  // namespace posebench::pipelines
