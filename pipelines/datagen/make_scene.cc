#include "pipelines/datagen/make_scene.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <map>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io/mesh_io.h"
#include "sim/scene/scene_file.h"

namespace posebench::pipelines {

using sim::WriteSceneFile;
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Share of a bounding box a typical object fills when its mesh is not closed (no volume).
constexpr double kFallbackFill = 0.5;
// A bin is made so that the objects' boxes fill this much of it (LoadSceneConfig allows 60 %).
constexpr double kBinFill = 0.35;

// Volume enclosed by a closed, outward-wound mesh (divergence theorem); <= 0 when it is not.
double EnclosedVolumeM3(const Mesh& mesh) {
  double six_volume = 0;
  for (const auto& t : mesh.triangles)
    six_volume += mesh.positions_m[t[0]].cast<double>().dot(
        mesh.positions_m[t[1]].cast<double>().cross(mesh.positions_m[t[2]].cast<double>()));
  return six_volume / 6.0;
}

}  // namespace

void MakeSceneOptions::Check() const {
  if (meshes.empty()) throw InputError("--mesh: give at least one mesh file");
  if (count != 0 && count < static_cast<int>(meshes.size()))
    throw InputError("--count: must be at least the number of meshes (" +
                     std::to_string(meshes.size()) + "), got " + std::to_string(count));
  if (count > 500) throw InputError("--count: must be at most 500, got " + std::to_string(count));
  if (!std::isfinite(density_kg_m3) || density_kg_m3 <= 0 || density_kg_m3 > 30000)
    throw InputError("--density: must be in (0, 30000] kg/m^3, got " +
                     std::to_string(density_kg_m3));
  if (out.empty()) throw InputError("--out: no scene file given");
  if (out.extension() != ".json") throw InputError(out, "--out: a scene file must end in .json");
  MeshLoadOptions load;
  load.scale = scale;
  load.Check();
}

void MakeScene(const MakeSceneOptions& options, std::ostream* log) {
  options.Check();
  std::error_code ec;
  if (fs::exists(options.out, ec) && !options.overwrite)
    throw InputError(options.out, "--out: exists (pass --overwrite to replace it)");
  const fs::path out_dir = fs::absolute(options.out).parent_path();

  const int total = options.count == 0 ? static_cast<int>(options.meshes.size()) : options.count;
  std::map<std::string, int> stems;
  for (const auto& path : options.meshes) ++stems[path.stem().string()];
  json objects = json::array();
  double boxes_m3 = 0, largest_footprint_m = 0, tallest_side_m = 0, mean_size_m = 0;
  for (size_t i = 0; i < options.meshes.size(); ++i) {
    const fs::path& path = options.meshes[i];
    MeshLoadOptions load;
    load.scale = options.scale;
    const Mesh mesh = LoadMesh(path, load);
    const Eigen::Vector3d size = mesh.BoundingBox().sizes().cast<double>();
    const double box_m3 = size.prod();
    double volume_m3 = EnclosedVolumeM3(mesh);
    if (!(volume_m3 > 0 && volume_m3 <= box_m3 * 1.01)) volume_m3 = kFallbackFill * box_m3;
    const double mass_kg = std::clamp(options.density_kg_m3 * volume_m3, 0.01, 50.0);
    // Spread the total: the first (total % n) meshes get one more.
    const int n = static_cast<int>(options.meshes.size());
    const int count = total / n + (static_cast<int>(i) < total % n ? 1 : 0);
    // Unique names: YCB folders all hold textured.obj, so the folder names them then.
    std::string name = path.stem().string();
    if (stems[name] > 1) name = path.parent_path().filename().string() + "_" + name;
    const fs::path relative = fs::relative(fs::absolute(path), out_dir, ec);
    json object = {{"mesh", (ec ? fs::absolute(path) : relative).generic_string()},
                   {"name", name},
                   {"count", count},
                   {"mass_kg", std::round(mass_kg * 1000.0) / 1000.0}};
    if (options.scale != 1.0) object["scale"] = options.scale;
    objects.push_back(object);
    Eigen::Vector3d sorted = size;
    std::sort(sorted.data(), sorted.data() + 3);
    boxes_m3 += count * box_m3;
    largest_footprint_m = std::max(largest_footprint_m, sorted[1]);
    tallest_side_m = std::max(tallest_side_m, sorted[1]);
    mean_size_m += count * sorted.sum() / 3.0 / total;
    if (log)
      *log << path.string() << ": " << std::fixed << std::setprecision(3) << size.x() << " x "
           << size.y() << " x " << size.z() << " m, " << mesh.triangles.size() << " triangles, "
           << (mesh.IsTextured() ? "textured" : "untextured") << ", mass " << mass_kg
           << " kg, count " << count << "\n";
  }

  std::string description = "made by posebench make-scene from ";
  description.append(std::to_string(options.meshes.size())).append(" mesh files");
  json scene = {{"description", description}, {"seed", 0}, {"objects", objects}};
  // Drop region: about the area the objects need side by side, at least 20 x 15 cm.
  const double side_m = std::max(0.2, 1.5 * mean_size_m * std::sqrt(double(total)));
  Eigen::Vector2d half(0.5 * side_m, 0.375 * side_m);
  Eigen::Vector2d table_m(std::max(1.2, 2.5 * side_m), std::max(0.8, 2.0 * side_m));
  if (options.bin) {
    const double wall_m = std::max(0.1, 1.2 * tallest_side_m);
    const double area_m2 =
        std::max(boxes_m3 / (kBinFill * wall_m), 1.5 * largest_footprint_m * largest_footprint_m);
    const Eigen::Vector2d inner(std::sqrt(area_m2 * 4.0 / 3.0), std::sqrt(area_m2 * 3.0 / 4.0));
    const Eigen::Vector2d inner_m =
        inner.cwiseMax(Eigen::Vector2d::Constant(1.2 * largest_footprint_m));
    half = 0.35 * inner_m;
    table_m = table_m.cwiseMax(inner_m + Eigen::Vector2d::Constant(0.3));
    scene["support"] = {
        {"table", {{"size_m", {table_m.x(), table_m.y()}}, {"texture", "wood"}}},
        {"bin", {{"inner_size_m", {inner_m.x(), inner_m.y()}}, {"wall_height_m", wall_m}}}};
  } else {
    scene["support"] = {{"table", {{"size_m", {table_m.x(), table_m.y()}}, {"texture", "wood"}}}};
  }
  scene["drop"] = {{"region_m", {{-half.x(), -half.y()}, {half.x(), half.y()}}},
                   {"height_m", {0.05, 0.3}},
                   {"mode", "one_after_another"}};
  const double distance_m = std::max(0.8, 2.5 * side_m);
  scene["camera"] = {{"orbit",
                      {{"elevations_deg", {35, 60}},
                       {"azimuths_deg", {0, 45, 90, 135, 180, 225, 270, 315}},
                       {"distance_m", distance_m},
                       {"target_m", {0, 0, 0.05}}}}};
  scene["sensor"] = {{"profile", "kinect_v1"}};

  WriteSceneFile(options.out, scene.dump(2) + "\n");
  if (log) *log << "wrote " << options.out.string() << " (" << total << " objects)\n";
}

}  // namespace posebench::pipelines
