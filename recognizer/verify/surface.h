#pragma once
// The object's surface as the verification sees it: points with outward normals in the model frame,
// about one per cube of side spacing_m, sampled from the object's mesh (BOP's model) at training.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/mesh.h"
#include "recognizer/model_files/binary_io.h"

namespace posebench::recognizer {

struct SurfaceSample {
  double spacing_m = 0;                           // side of the thinning voxel
  std::vector<Eigen::Vector3f> points_in_model;   // on the surface
  std::vector<Eigen::Vector3f> normals_in_model;  // unit, outward (the triangle's)
  std::vector<cv::Vec3b> colors_bgr;              // the base color there (core/texture.h)
  bool empty() const { return points_in_model.empty(); }
  std::size_t size() const { return points_in_model.size(); }
};

// The spacing used for an object of this diameter: diameter / 40, within [3 mm, 20 mm] (a 25 cm
// box gets 6 mm, about 3 500 points, 80 KiB in the model file).
double DefaultSurfaceSpacingM(double diameter_m);

// The width of surface a sample's color averages (the texture's mipmaps, core/texture.h): about
// what a camera pixel covers at 1.3 m (f = 525 px). The renderer averages a pixel's footprint the
// same way, so a model point and the pixel it lands on show the same mean of the print; a texel
// picked at a point would differ from it wherever the print has contrast.
inline constexpr double kSurfaceColorFootprintM = 0.0025;

// Deterministic: every triangle is sampled on a barycentric grid finer than spacing_m / 2, and each
// voxel of side spacing_m keeps the sample nearest its center (with its triangle's normal, exact on
// flat faces; no averaging across edges) and its base color, unlit, averaged over
// kSurfaceColorFootprintM. Degenerate triangles are skipped.
SurfaceSample SampleSurface(const Mesh& mesh, double spacing_m);

// The sample in a model file's payload: spacing (f64), count (u32), then per point its position
// and normal (3 f32 each) and color (u32 0x00RRGGBB as b | g << 8 | r << 16): 28 bytes a point.
void WriteSurface(const SurfaceSample& surface, BinaryWriter& out);
// Throws InputError(the reader's path, "corrupt: ...") for an implausible sample.
SurfaceSample ReadSurface(BinaryReader& in);

}  // namespace posebench::recognizer
