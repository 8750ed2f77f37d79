#pragma once
// What the pieces of the procedural object set share: procedural_objects.cc (specs, the atlas,
// MakeObjectMesh), procedural_meshes.cc (the surfaces) and label_texture.cc (the printed labels).

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/mesh.h"
#include "sim/shapes/procedural_objects.h"

namespace posebench::sim::internal {

// A rectangle of the texture in normalized UV coordinates; At(s, t) maps [0, 1]^2 into it.
struct UvRect {
  double u0 = 0, v0 = 0, du = 1, dv = 1;
  Eigen::Vector2f At(double s, double t) const {
    return Eigen::Vector2f(static_cast<float>(u0 + s * du), static_cast<float>(v0 + t * dv));
  }
};

class MeshBuilder {
 public:
  std::uint32_t Vertex(const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                       const Eigen::Vector2f& uv) {
    mesh_.positions_m.push_back(p.cast<float>());
    mesh_.normals.push_back(n.normalized().cast<float>());
    mesh_.uvs.push_back(uv);
    return static_cast<std::uint32_t>(mesh_.positions_m.size() - 1);
  }
  void Triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    mesh_.triangles.push_back({a, b, c});
    mesh_.triangle_materials.push_back(0);
  }
  Mesh& mesh() { return mesh_; }

 private:
  Mesh mesh_;
};

// A piece of surface with its own rectangle of the texture atlas.
struct Part {
  Eigen::Vector2d region_m;  // physical size of its texture region: along u, along v
  bool wrap_u = false;       // wraps around (cylindrical): the texture continues across u = 0/1
  bool label = false;        // a main face: gets a large brand name
  std::function<void(const UvRect&, MeshBuilder*)> emit;
};

// The pieces of surface of the object (lathe sections, box faces, the mug handle's tube and
// caps), each to be emitted into its rectangle of the texture atlas.
void AddObjectParts(const ObjectSpec& spec, std::vector<Part>* parts);

// A per-object palette: four related hues, a complementary one, near-white and near-black.
std::vector<cv::Scalar> MakePalette(std::mt19937_64& rng);

// A made-up word of two to four syllables, capitalized or in capitals.
std::string MadeUpWord(std::mt19937_64& rng);

// Paints one atlas region as a printed label: canvas is the padded region, inner the region its
// UVs cover (in canvas coordinates); a region that wraps around (wrap_u) continues across its
// u seam, and a main face (label) gets the brand name large.
void PaintLabelRegion(std::mt19937_64& rng, const std::vector<cv::Scalar>& palette, cv::Mat canvas,
                      const cv::Rect& inner, bool wrap_u, bool label, const std::string& brand);

}  // namespace posebench::sim::internal
