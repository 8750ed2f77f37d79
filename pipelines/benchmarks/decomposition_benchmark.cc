#include "pipelines/benchmarks/decomposition_benchmark.h"

#include <chrono>
#include <filesystem>
#include <iomanip>

#include "core/error.h"
#include "core/io/mesh_io.h"
#include "sim/physics/convex_decomposition.h"

namespace posebench::sim {

void DecompositionBenchmarkOptions::Check() const {
  if (meshes.empty()) throw InputError("--mesh: at least one mesh file");
  if (!scales.empty() && scales.size() != meshes.size())
    throw InputError("--scale: one per --mesh or none");
  if (!(hacd_concavity_fraction > 0)) throw InputError("--hacd-concavity: must be positive");
}

int RunDecompositionBenchmark(const DecompositionBenchmarkOptions& options, std::ostream& out) {
  options.Check();
  out << std::fixed << std::setprecision(3);
  out << "mesh | triangles | method | wall s | hulls | hull vertices | hull / solid volume - 1 "
         "| cavity empty | interior covered\n";
  double total_s[2] = {0, 0};
  for (std::size_t m = 0; m < options.meshes.size(); ++m) {
    MeshLoadOptions load;
    load.scale = options.scales.empty() ? 1.0 : options.scales[m];
    const Mesh mesh = LoadMesh(options.meshes[m], load);
    const std::string name = std::filesystem::path(options.meshes[m]).parent_path().filename().string() +
                             "/" + std::filesystem::path(options.meshes[m]).filename().string();
    // Grid points inside the axis-cut hulls (which hold the solid within a few percent): the
    // interior that the other model should cover as well.
    std::vector<Eigen::Vector3d> interior;
    for (const DecompositionMethod method :
         {DecompositionMethod::kAxisCuts, DecompositionMethod::kHacd}) {
      ConvexDecompositionOptions decomposition;
      decomposition.method = method;
      decomposition.hacd_concavity_fraction = options.hacd_concavity_fraction;
      const auto start = std::chrono::steady_clock::now();
      const CollisionModel model = ComputeCollisionModel(mesh, decomposition);
      const double wall_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      total_s[method == DecompositionMethod::kHacd] += wall_s;
      std::size_t vertices = 0;
      for (const auto& hull : model.hull_vertices_m) vertices += hull.size();
      std::string cavity = "-";
      if (name.find("mug") != std::string::npos) {
        // The body is round with the handle on +x: its axis is one radius (half the y extent)
        // from the box's -x side.
        const Eigen::AlignedBox3f box = mesh.BoundingBox();
        const double axis_x = box.min().x() + 0.5 * box.sizes().y();
        const double axis_y = box.center().y();
        int empty = 0;
        for (const double f : {0.23, 0.53, 0.83}) {
          const double z = box.min().z() + f * box.sizes().z();
          empty += !CollisionModelContains(model, Eigen::Vector3d(axis_x, axis_y, z));
        }
        cavity = std::to_string(empty) + "/3";
      }
      if (method == DecompositionMethod::kAxisCuts) {
        const Eigen::AlignedBox3f box = mesh.BoundingBox();
        constexpr int kGrid = 16;
        for (int i = 0; i < kGrid; ++i)
          for (int j = 0; j < kGrid; ++j)
            for (int k = 0; k < kGrid; ++k) {
              const Eigen::Vector3d f((i + 0.5) / kGrid, (j + 0.5) / kGrid, (k + 0.5) / kGrid);
              const Eigen::Vector3d p =
                  box.min().cast<double>() + f.cwiseProduct(box.sizes().cast<double>());
              if (CollisionModelContains(model, p)) interior.push_back(p);
            }
      }
      int covered = 0;
      for (const auto& p : interior) covered += CollisionModelContains(model, p);
      out << name << " | " << mesh.triangles.size() << " | " << DecompositionMethodName(method)
          << " | " << wall_s << " | " << model.hull_vertices_m.size() << " | " << vertices
          << " | " << std::setprecision(1)
          << 100 * (model.hull_volume_m3 / model.solid_volume_m3 - 1) << " % | " << cavity
          << " | " << (interior.empty() ? 0.0 : 100.0 * covered / interior.size()) << " %"
          << std::setprecision(3) << "\n";
      out.flush();
    }
  }
  out << "total wall s: axis-cuts " << total_s[0] << ", hacd " << total_s[1]
      << "; ratio hacd / axis-cuts " << std::setprecision(2)
      << (total_s[0] > 0 ? total_s[1] / total_s[0] : 0.0) << "\n";
  return 0;
}

}  // namespace posebench::sim
