#include "pipelines/inspect/mesh_info.h"

#include <iomanip>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/io/mesh_io.h"

namespace posebench::pipelines {

nlohmann::json DescribeMesh(const Mesh& mesh) {
  const Eigen::AlignedBox3f box = mesh.BoundingBox();
  const Eigen::Vector3f size = box.sizes();
  nlohmann::json materials = nlohmann::json::array();
  for (const Material& m : mesh.materials) {
    nlohmann::json entry = {{"name", m.name},
                            {"base_color_factor",
                             {m.base_color_factor[0], m.base_color_factor[1],
                              m.base_color_factor[2], m.base_color_factor[3]}}};
    if (!m.base_color_bgr.empty())
      entry["texture"] = {{"source", m.texture_source},
                          {"width_px", m.base_color_bgr.cols},
                          {"height_px", m.base_color_bgr.rows}};
    materials.push_back(entry);
  }
  return {{"file", mesh.source_path.string()},
          {"format", mesh.format},
          {"vertices", mesh.positions_m.size()},
          {"triangles", mesh.triangles.size()},
          {"has_uvs", !mesh.uvs.empty()},
          {"has_vertex_colors", !mesh.vertex_colors.empty()},
          {"textured", mesh.IsTextured()},
          {"materials", materials},
          {"bbox_min_m", {box.min().x(), box.min().y(), box.min().z()}},
          {"bbox_max_m", {box.max().x(), box.max().y(), box.max().z()}},
          {"size_m", {size.x(), size.y(), size.z()}},
          {"diameter_m", mesh.DiameterM()}};
}

int RunMeshInfo(const MeshInfoOptions& options, std::ostream& out) {
  if (options.files.empty()) throw InputError("mesh-info: no mesh file given");
  MeshLoadOptions load;
  load.scale = options.scale;
  load.Check();
  std::vector<nlohmann::json> reports;
  for (const auto& file : options.files) reports.push_back(DescribeMesh(LoadMesh(file, load)));

  if (options.json) {
    out << nlohmann::json(reports).dump(2) << "\n";
    return 0;
  }
  out << std::fixed;
  for (const auto& r : reports) {
    out << r["file"].get<std::string>() << "\n"
        << "  format      " << r["format"].get<std::string>() << "\n"
        << "  vertices    " << r["vertices"].get<size_t>() << "\n"
        << "  triangles   " << r["triangles"].get<size_t>() << "\n"
        << "  textured    " << (r["textured"].get<bool>() ? "yes" : "no") << "\n"
        << std::setprecision(4) << "  size (m)    " << r["size_m"][0].get<double>() << " x "
        << r["size_m"][1].get<double>() << " x " << r["size_m"][2].get<double>() << "\n"
        << "  bbox (m)    [" << r["bbox_min_m"][0].get<double>() << ", "
        << r["bbox_min_m"][1].get<double>() << ", " << r["bbox_min_m"][2].get<double>() << "] .. ["
        << r["bbox_max_m"][0].get<double>() << ", " << r["bbox_max_m"][1].get<double>() << ", "
        << r["bbox_max_m"][2].get<double>() << "]\n"
        << "  diameter    " << r["diameter_m"].get<double>() << " m\n"
        << "  materials   " << r["materials"].size() << "\n";
    for (const auto& m : r["materials"]) {
      out << "    - " << m["name"].get<std::string>();
      if (m.contains("texture"))
        out << ": texture " << m["texture"]["source"].get<std::string>() << " ("
            << m["texture"]["width_px"].get<int>() << "x" << m["texture"]["height_px"].get<int>()
            << ")";
      out << "\n";
    }
  }
  return 0;
}

}  // namespace posebench::pipelines
