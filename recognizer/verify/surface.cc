#include "recognizer/verify/surface.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <span>
#include <unordered_map>

#include "core/error.h"
#include "core/pose.h"
#include "core/texture.h"

namespace posebench::recognizer {

double DefaultSurfaceSpacingM(double diameter_m) {
  return std::clamp(diameter_m / 40.0, 0.003, 0.02);
}

SurfaceSample SampleSurface(const Mesh& mesh, double spacing_m) {
  POSEBENCH_CHECK(spacing_m > 0 && std::isfinite(spacing_m));
  struct Best {
    Eigen::Vector3f point, normal;
    float distance2;
    std::size_t triangle;
    float u, v;         // barycentric coordinates of b and c
    std::size_t order;  // first voxel visit: the output order does not depend on the hash map
  };
  std::unordered_map<std::uint64_t, Best> voxels;
  const float spacing = float(spacing_m);
  const float half_spacing = 0.5f * spacing;
  auto key_of = [&](const Eigen::Vector3f& p, Eigen::Vector3f* center) {
    const Eigen::Vector3f cell = (p / spacing).array().floor();
    *center = (cell.array() + 0.5f) * spacing;
    // 21 bits per axis: +-1M voxels, far beyond kMaxPlausibleDistanceM at 3 mm for any mesh.
    auto bits = [](float c) { return std::uint64_t(std::int64_t(c) + (1 << 20)) & 0x1fffff; };
    return bits(cell.x()) | (bits(cell.y()) << 21) | (bits(cell.z()) << 42);
  };
  std::size_t visits = 0;
  for (std::size_t ti = 0; ti < mesh.triangles.size(); ++ti) {
    const auto& t = mesh.triangles[ti];
    const Eigen::Vector3f& a = mesh.positions_m[t[0]];
    const Eigen::Vector3f& b = mesh.positions_m[t[1]];
    const Eigen::Vector3f& c = mesh.positions_m[t[2]];
    const Eigen::Vector3f cross = (b - a).cross(c - a);
    const float norm = cross.norm();
    if (!(norm > 1e-12f) || !std::isfinite(norm)) continue;
    const Eigen::Vector3f normal = cross / norm;
    const float longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    const int n = std::clamp(int(std::ceil(longest / half_spacing)), 1, 4096);
    // Centroids of the n^2 sub-triangles pointing like the triangle (n (n + 1) / 2 of them).
    for (int i = 0; i < n; ++i) {
      for (int j = 0; i + j < n; ++j) {
        const float u = (float(i) + 1.0f / 3.0f) / float(n),
                    v = (float(j) + 1.0f / 3.0f) / float(n);
        const Eigen::Vector3f p = a + u * (b - a) + v * (c - a);
        Eigen::Vector3f center;
        const std::uint64_t key = key_of(p, &center);
        const float d2 = (p - center).squaredNorm();
        auto [it, inserted] = voxels.try_emplace(key, Best{p, normal, d2, ti, u, v, visits});
        if (inserted) {
          ++visits;
        } else if (d2 < it->second.distance2) {
          it->second.point = p;
          it->second.normal = normal;
          it->second.distance2 = d2;
          it->second.triangle = ti;
          it->second.u = u;
          it->second.v = v;
        }
      }
    }
  }
  std::vector<const Best*> ordered;
  ordered.reserve(voxels.size());
  for (const auto& entry : voxels) ordered.push_back(&entry.second);
  std::sort(ordered.begin(), ordered.end(),
            [](const Best* x, const Best* y) { return x->order < y->order; });
  const BaseColorSampler colors(mesh);
  SurfaceSample sample;
  sample.spacing_m = spacing_m;
  sample.points_in_model.reserve(ordered.size());
  sample.normals_in_model.reserve(ordered.size());
  sample.colors_bgr.reserve(ordered.size());
  for (const Best* best : ordered) {
    sample.points_in_model.push_back(best->point);
    sample.normals_in_model.push_back(best->normal);
    const cv::Vec3f bgr =
        colors.At(best->triangle, 1 - best->u - best->v, best->u, best->v, kSurfaceColorFootprintM);
    cv::Vec3b color;
    for (int c = 0; c < 3; ++c) color[c] = cv::saturate_cast<unsigned char>(255.0f * bgr[c]);
    sample.colors_bgr.push_back(color);
  }
  return sample;
}

void WriteSurface(const SurfaceSample& surface, BinaryWriter& out) {
  out.F64(surface.spacing_m);
  out.U32(std::uint32_t(surface.size()));
  for (std::size_t i = 0; i < surface.size(); ++i) {
    out.F32s(std::span<const float>(surface.points_in_model[i].data(), 3));
    out.F32s(std::span<const float>(surface.normals_in_model[i].data(), 3));
    const cv::Vec3b& color = surface.colors_bgr[i];
    out.U32(std::uint32_t(color[0]) | std::uint32_t(color[1]) << 8 | std::uint32_t(color[2]) << 16);
  }
}

SurfaceSample ReadSurface(BinaryReader& in) {
  const std::filesystem::path& path = in.path();
  SurfaceSample surface;
  surface.spacing_m = in.F64();
  const std::uint32_t points = in.U32();
  if (points > in.remaining() / 28) throw InputError(path, "corrupt: truncated surface sample");
  if (points > 0 && !(surface.spacing_m > 0 && surface.spacing_m < 1))
    throw InputError(path, "corrupt: implausible surface spacing");
  for (std::uint32_t i = 0; i < points; ++i) {
    Eigen::Vector3f p, n;
    in.F32s(std::span<float>(p.data(), 3));
    in.F32s(std::span<float>(n.data(), 3));
    const std::uint32_t color = in.U32();
    if (color > 0xffffff) throw InputError(path, "corrupt: a surface color is not valid");
    if (!p.allFinite() || !(p.norm() <= kMaxPlausibleDistanceM) || !(std::abs(n.norm() - 1) < 1e-3))
      throw InputError(path, "corrupt: a surface point is not valid (position or normal)");
    surface.colors_bgr.emplace_back(color & 0xff, (color >> 8) & 0xff, (color >> 16) & 0xff);
    surface.points_in_model.push_back(p);
    surface.normals_in_model.push_back(n);
  }
  return surface;
}

}  // namespace posebench::recognizer
