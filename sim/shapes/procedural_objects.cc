#include "sim/shapes/procedural_objects.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>
#include <regex>
#include <set>
#include <system_error>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/random.h"
#include "core/io/glb_writer.h"

namespace posebench::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kLatheSegments = 64;   // around the axis; a multiple of 4 puts vertices on the bbox
constexpr int kHandleSegments = 40;  // along the mug handle
constexpr int kHandleSides = 20;     // around the handle's cross-section
constexpr int kGutterPx = 6;         // texture margin around each atlas region (filtering bleed)
constexpr int kMinTextureSizePx = 64;
constexpr int kMaxTextureSizePx = 8192;
constexpr char kObjectsJson[] = "objects.json";

// ---------------------------------------------------------------------------------------------
// Randomness: raw mt19937_64 output only, turned into numbers by core/random.h, so every
// standard library gives the same objects.

std::uint64_t ObjectSeed(std::uint64_t set_seed, int index) {
  return Mix64(Mix64(set_seed) ^
                    (0xD1B54A32D192ED03ull * (static_cast<std::uint64_t>(index) + 1)));
}


// ---------------------------------------------------------------------------------------------
// Mesh assembly.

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

// Lathe profiles: points (r, z) from the axis at the bottom round the outside. A crease splits
// normals and UVs; a seam splits only UVs (a new texture region, the normal stays smooth).
enum class Joint { kSmooth, kSeam, kCrease };
struct ProfilePoint {
  double r_m, z_m;
  Joint joint = Joint::kSmooth;
};

Eigen::Vector2d SegmentNormal(const ProfilePoint& a, const ProfilePoint& b) {
  // Right of the direction of travel in the (r, z) half-plane: outward for a profile that runs
  // from the bottom axis up the outside.
  return Eigen::Vector2d(b.z_m - a.z_m, -(b.r_m - a.r_m)).normalized();
}

void AddLatheParts(const std::vector<ProfilePoint>& profile, int label_section,
                   std::vector<Part>* parts) {
  const int n = static_cast<int>(profile.size());
  POSEBENCH_CHECK(n >= 2);
  std::vector<Eigen::Vector2d> segment_normals;
  for (int k = 0; k + 1 < n; ++k) {
    POSEBENCH_CHECK((Eigen::Vector2d(profile[k + 1].r_m, profile[k + 1].z_m) -
                     Eigen::Vector2d(profile[k].r_m, profile[k].z_m))
                        .norm() > 1e-7)
        << "profile points " << k << " and " << k + 1 << " coincide";
    segment_normals.push_back(SegmentNormal(profile[k], profile[k + 1]));
  }
  // Normal at point k seen from segment `segment` (k - 1 or k): smooth joints average both.
  auto point_normal = [&](int k, int segment) -> Eigen::Vector2d {
    if (k == 0 || k == n - 1 || profile[k].joint == Joint::kCrease) return segment_normals[segment];
    return (segment_normals[k - 1] + segment_normals[k]).normalized();
  };

  int begin = 0, section = 0;
  for (int k = 1; k < n; ++k) {
    if (k != n - 1 && profile[k].joint == Joint::kSmooth) continue;
    const int end = k;  // the section runs over points [begin, end]
    double r_max = 0, length_m = 0;
    bool planar = true;
    double mean_nr = 0;
    for (int i = begin; i <= end; ++i) {
      r_max = std::max(r_max, profile[i].r_m);
      planar = planar && std::abs(profile[i].z_m - profile[begin].z_m) < 1e-12;
    }
    std::vector<double> arc(1, 0.0);
    for (int i = begin; i < end; ++i) {
      length_m +=
          std::hypot(profile[i + 1].r_m - profile[i].r_m, profile[i + 1].z_m - profile[i].z_m);
      arc.push_back(length_m);
      mean_nr += segment_normals[i].x();
    }
    std::vector<ProfilePoint> points(profile.begin() + begin, profile.begin() + end + 1);
    std::vector<Eigen::Vector2d> normals;
    for (int i = begin; i <= end; ++i) normals.push_back(point_normal(i, i == end ? i - 1 : i));

    Part part;
    part.label = section == label_section;
    if (planar) {
      part.region_m = Eigen::Vector2d(2 * r_max, 2 * r_max);
      const bool faces_up = normals.front().y() > 0;
      part.emit = [points, normals, r_max, faces_up](const UvRect& rect, MeshBuilder* builder) {
        // Seen from the side it faces, with +X to the right.
        auto uv = [&](double x, double y) {
          return rect.At(0.5 + x / (2 * r_max),
                         faces_up ? 0.5 - y / (2 * r_max) : 0.5 + y / (2 * r_max));
        };
        std::vector<std::vector<std::uint32_t>> rings;
        for (size_t i = 0; i < points.size(); ++i) {
          std::vector<std::uint32_t> ring;
          for (int j = 0; j <= kLatheSegments; ++j) {
            const double theta = 2 * kPi * (j % kLatheSegments) / kLatheSegments;
            const double x = points[i].r_m * std::cos(theta), y = points[i].r_m * std::sin(theta);
            ring.push_back(builder->Vertex(Eigen::Vector3d(x, y, points[i].z_m),
                                           Eigen::Vector3d(0, 0, normals[i].y()), uv(x, y)));
          }
          rings.push_back(std::move(ring));
        }
        for (size_t i = 0; i + 1 < points.size(); ++i)
          for (int j = 0; j < kLatheSegments; ++j) {
            const std::uint32_t a = rings[i][j], b = rings[i][j + 1], c = rings[i + 1][j + 1],
                                d = rings[i + 1][j];
            if (points[i].r_m > 0) builder->Triangle(a, b, c);
            if (points[i + 1].r_m > 0) builder->Triangle(a, c, d);
          }
      };
    } else {
      part.region_m = Eigen::Vector2d(2 * kPi * r_max, length_m);
      part.wrap_u = true;
      // Upright and unmirrored seen from the side the surface faces.
      const bool faces_in = mean_nr < 0;
      const bool goes_up = points.back().z_m >= points.front().z_m;
      part.emit = [points, normals, arc, length_m, faces_in, goes_up](const UvRect& rect,
                                                                      MeshBuilder* builder) {
        std::vector<std::vector<std::uint32_t>> rings;
        for (size_t i = 0; i < points.size(); ++i) {
          std::vector<std::uint32_t> ring;
          const double t = goes_up ? 1 - arc[i] / length_m : arc[i] / length_m;
          for (int j = 0; j <= kLatheSegments; ++j) {
            const double theta = 2 * kPi * (j % kLatheSegments) / kLatheSegments;
            const double c = std::cos(theta), s = std::sin(theta);
            const double u = static_cast<double>(j) / kLatheSegments;
            ring.push_back(builder->Vertex(
                Eigen::Vector3d(points[i].r_m * c, points[i].r_m * s, points[i].z_m),
                Eigen::Vector3d(normals[i].x() * c, normals[i].x() * s, normals[i].y()),
                rect.At(faces_in ? 1 - u : u, t)));
          }
          rings.push_back(std::move(ring));
        }
        for (size_t i = 0; i + 1 < points.size(); ++i)
          for (int j = 0; j < kLatheSegments; ++j) {
            const std::uint32_t a = rings[i][j], b = rings[i][j + 1], c = rings[i + 1][j + 1],
                                d = rings[i + 1][j];
            if (points[i].r_m > 0) builder->Triangle(a, b, c);
            if (points[i + 1].r_m > 0) builder->Triangle(a, c, d);
          }
      };
    }
    parts->push_back(std::move(part));
    begin = end;
    ++section;
  }
}

// Appends a quarter (or any) circular arc of profile points, excluding its first point.
void AppendArc(std::vector<ProfilePoint>* profile, double center_r, double center_z, double radius,
               double from_rad, double to_rad, int steps) {
  for (int i = 1; i <= steps; ++i) {
    const double a = from_rad + (to_rad - from_rad) * i / steps;
    profile->push_back({center_r + radius * std::cos(a), center_z + radius * std::sin(a)});
  }
}

// Bottom: from the axis out to a rounded foot of radius fillet_m, ending at (radius, fillet).
std::vector<ProfilePoint> RoundedBase(double radius_m, double fillet_m) {
  std::vector<ProfilePoint> profile = {{0, 0}, {radius_m - fillet_m, 0, Joint::kSeam}};
  AppendArc(&profile, radius_m - fillet_m, fillet_m, fillet_m, -kPi / 2, 0, 4);
  return profile;
}

// A smooth S-shaped shoulder from (r0, z0) to (r1, z1), excluding its first point.
void AppendShoulder(std::vector<ProfilePoint>* profile, double r0, double z0, double r1, double z1,
                    int steps) {
  for (int i = 1; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    profile->push_back({r1 + (r0 - r1) * 0.5 * (1 + std::cos(kPi * t)), z0 + (z1 - z0) * t});
  }
}

// Cap or lid: from the neck (the last point, at z_bottom) out to cap_r, up to height, over a small
// round edge to the axis.
void AppendCap(std::vector<ProfilePoint>* profile, double cap_r, double z_bottom, double height_m) {
  const double edge = std::min(0.003, 0.25 * (height_m - z_bottom));
  profile->back().joint = Joint::kCrease;
  profile->push_back({cap_r, z_bottom, Joint::kCrease});
  profile->push_back({cap_r, height_m - edge});
  AppendArc(profile, cap_r - edge, height_m - edge, edge, 0, kPi / 2, 3);
  profile->back().joint = Joint::kSeam;
  profile->push_back({0, height_m});
}

std::vector<ProfilePoint> CanProfile(const ObjectSpec& spec) {
  const double r = spec.radius_m, h = spec.height_m;
  // A recessed bottom inside a foot ring and a recessed lid inside a rim, as drink cans have.
  return {{0, 0.003},
          {r - 0.006, 0.003, Joint::kCrease},
          {r - 0.0035, 0, Joint::kCrease},
          {r, 0.004, Joint::kCrease},
          {r, h - 0.007, Joint::kCrease},
          {r - 0.004, h, Joint::kCrease},
          {r - 0.006, h, Joint::kCrease},
          {r - 0.006, h - 0.004, Joint::kCrease},
          {0, h - 0.004}};
}

std::vector<ProfilePoint> BottleProfile(const ObjectSpec& spec) {
  const double r = spec.radius_m, h = spec.height_m, neck = spec.neck_radius_m;
  const double cap_h = std::clamp(0.09 * h, 0.016, 0.026);
  const double z_cap = h - cap_h;
  const double z_shoulder = 0.55 * z_cap, z_neck = 0.8 * z_cap;
  std::vector<ProfilePoint> profile = RoundedBase(r, 0.006);
  profile.push_back({r, z_shoulder});
  AppendShoulder(&profile, r, z_shoulder, neck, z_neck, 16);
  profile.push_back({neck, z_cap});
  AppendCap(&profile, neck + 0.0015, z_cap, h);
  return profile;
}

std::vector<ProfilePoint> JarProfile(const ObjectSpec& spec) {
  const double r = spec.radius_m, h = spec.height_m, neck = spec.neck_radius_m;
  const double lid_h = std::clamp(0.16 * h, 0.015, 0.022);
  const double z_lid = h - lid_h;
  const double z_neck = z_lid - 0.006;
  const double z_shoulder = z_neck - 1.2 * (r - neck);
  std::vector<ProfilePoint> profile = RoundedBase(r, 0.006);
  profile.push_back({r, z_shoulder});
  AppendShoulder(&profile, r, z_shoulder, neck, z_neck, 8);
  profile.push_back({neck, z_lid});
  AppendCap(&profile, neck + 0.002, z_lid, h);
  return profile;
}

std::vector<ProfilePoint> MugProfile(const ObjectSpec& spec) {
  const double r = spec.radius_m, h = spec.height_m, t = spec.wall_m;
  const double bottom = 0.007, inner_fillet = 0.003;
  std::vector<ProfilePoint> profile = RoundedBase(r, 0.004);
  profile.push_back({r, h - t / 2, Joint::kSeam});
  AppendArc(&profile, r - t / 2, h - t / 2, t / 2, 0, kPi, 6);  // the rounded rim
  profile.back().joint = Joint::kSeam;
  profile.push_back({r - t, bottom + inner_fillet});
  AppendArc(&profile, r - t - inner_fillet, bottom + inner_fillet, inner_fillet, 0, -kPi / 2, 3);
  profile.back().joint = Joint::kSeam;
  profile.push_back({0, bottom});
  return profile;
}

// The mug handle: a tube of elliptic cross-section along a squarish arc in the XZ plane whose
// ends sit inside the mug wall (capped there, out of sight), so the surface looks closed.
void AddHandleParts(const ObjectSpec& spec, std::vector<Part>* parts) {
  const double r = spec.radius_m, h = spec.height_m, t = spec.wall_m;
  const double half_thick = 0.0045, half_width = 0.0065;  // in the arc's plane, across it
  const double x0 = r - t / 2, a = spec.handle_reach_m - half_thick + t / 2;
  const double z_low = 0.2 * h, z_high = 0.8 * h;
  const double zc = 0.5 * (z_low + z_high), b = 0.5 * (z_high - z_low);
  const double exponent = 0.75;  // < 1: squarer than an ellipse, like most mug handles
  std::vector<Eigen::Vector3d> path;
  for (int i = 0; i <= kHandleSegments; ++i) {
    const double phi = kPi / 2 - kPi * i / kHandleSegments;
    const double c = std::cos(phi), s = std::sin(phi);
    path.emplace_back(x0 + a * std::pow(std::max(c, 0.0), exponent), 0,
                      zc + b * std::copysign(std::pow(std::abs(s), exponent), s));
  }
  path.front().z() = z_high;
  path.back().z() = z_low;
  path.front().x() = path.back().x() = x0;
  std::vector<Eigen::Vector3d> tangents(path.size());
  tangents.front() = Eigen::Vector3d::UnitX();  // leaves the wall horizontally ...
  tangents.back() = -Eigen::Vector3d::UnitX();  // ... and enters it again
  for (size_t i = 1; i + 1 < path.size(); ++i)
    tangents[i] = (path[i + 1] - path[i - 1]).normalized();
  std::vector<double> arc(1, 0.0);
  for (size_t i = 1; i < path.size(); ++i)
    arc.push_back(arc.back() + (path[i] - path[i - 1]).norm());
  const double length_m = arc.back();
  const Eigen::Vector3d across = Eigen::Vector3d::UnitY();
  // The cross-section frame (normal, across) with normal = across x tangent keeps the winding
  // counter-clockwise from outside (see the tube triangles below).
  // Captures by value: the emit functions outlive this scope.
  auto section_point = [path, tangents, across, half_thick, half_width](size_t i, double alpha,
                                                                        Eigen::Vector3d* normal) {
    const Eigen::Vector3d in_plane = across.cross(tangents[i]);
    *normal = (in_plane * std::cos(alpha) / half_thick + across * std::sin(alpha) / half_width)
                  .normalized();
    return Eigen::Vector3d(path[i] + in_plane * half_thick * std::cos(alpha) +
                           across * half_width * std::sin(alpha));
  };

  Part tube;
  tube.region_m = Eigen::Vector2d(
      kPi * std::sqrt(2 * (half_thick * half_thick + half_width * half_width)), length_m);
  tube.wrap_u = true;
  tube.emit = [=](const UvRect& rect, MeshBuilder* builder) {
    std::vector<std::vector<std::uint32_t>> rings;
    for (size_t i = 0; i < path.size(); ++i) {
      std::vector<std::uint32_t> ring;
      for (int j = 0; j <= kHandleSides; ++j) {
        const double alpha = 2 * kPi * (j % kHandleSides) / kHandleSides;
        Eigen::Vector3d normal;
        const Eigen::Vector3d p = section_point(i, alpha, &normal);
        ring.push_back(builder->Vertex(
            p, normal, rect.At(static_cast<double>(j) / kHandleSides, arc[i] / length_m)));
      }
      rings.push_back(std::move(ring));
    }
    for (size_t i = 0; i + 1 < path.size(); ++i)
      for (int j = 0; j < kHandleSides; ++j) {
        const std::uint32_t a0 = rings[i][j], b0 = rings[i][j + 1], c0 = rings[i + 1][j + 1],
                            d0 = rings[i + 1][j];
        builder->Triangle(a0, b0, c0);
        builder->Triangle(a0, c0, d0);
      }
  };
  parts->push_back(std::move(tube));

  // End caps (hidden in the wall), facing back along the path at the start and forward at the end.
  for (const bool at_end : {false, true}) {
    Part cap;
    cap.region_m = Eigen::Vector2d(2 * half_width, 2 * half_width);
    cap.emit = [=](const UvRect& rect, MeshBuilder* builder) {
      const size_t i = at_end ? path.size() - 1 : 0;
      const Eigen::Vector3d normal = at_end ? tangents[i] : Eigen::Vector3d(-tangents[i]);
      const std::uint32_t center = builder->Vertex(path[i], normal, rect.At(0.5, 0.5));
      std::vector<std::uint32_t> ring;
      for (int j = 0; j <= kHandleSides; ++j) {
        const double alpha = 2 * kPi * (j % kHandleSides) / kHandleSides;
        Eigen::Vector3d unused;
        ring.push_back(
            builder->Vertex(section_point(i, alpha, &unused), normal,
                            rect.At(0.5 + 0.5 * std::cos(alpha), 0.5 + 0.5 * std::sin(alpha))));
      }
      for (int j = 0; j < kHandleSides; ++j) {
        if (at_end)
          builder->Triangle(center, ring[j], ring[j + 1]);
        else
          builder->Triangle(center, ring[j + 1], ring[j]);
      }
    };
    parts->push_back(std::move(cap));
  }
}

// A box: six faces with their own vertices (sharp edges); the printed front faces -Y.
void AddBoxParts(const ObjectSpec& spec, std::vector<Part>* parts) {
  const Eigen::Vector3d half(spec.width_m / 2, spec.depth_m / 2, spec.height_m / 2);
  struct Face {
    Eigen::Vector3d right, up;  // seen from outside, upright; normal = right x up
    bool label;
  };
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(),
                        z = Eigen::Vector3d::UnitZ();
  const std::array<Face, 6> faces = {{{x, z, true},      // front (-Y)
                                      {y, z, false},     // right (+X)
                                      {-x, z, true},     // back (+Y)
                                      {-y, z, false},    // left (-X)
                                      {x, y, false},     // top (+Z), front edge at the bottom
                                      {x, -y, false}}};  // bottom (-Z), front edge at the top
  for (const Face& face : faces) {
    const Eigen::Vector3d normal = face.right.cross(face.up);
    const double a = face.right.cwiseAbs().dot(half), b = face.up.cwiseAbs().dot(half);
    Part part;
    part.region_m = Eigen::Vector2d(2 * a, 2 * b);
    part.label = face.label;
    part.emit = [=](const UvRect& rect, MeshBuilder* builder) {
      const Eigen::Vector3d c = normal.cwiseProduct(half);
      const std::uint32_t v0 =
          builder->Vertex(c - a * face.right - b * face.up, normal, rect.At(0, 1));
      const std::uint32_t v1 =
          builder->Vertex(c + a * face.right - b * face.up, normal, rect.At(1, 1));
      const std::uint32_t v2 =
          builder->Vertex(c + a * face.right + b * face.up, normal, rect.At(1, 0));
      const std::uint32_t v3 =
          builder->Vertex(c - a * face.right + b * face.up, normal, rect.At(0, 0));
      builder->Triangle(v0, v1, v2);
      builder->Triangle(v0, v2, v3);
    };
    parts->push_back(std::move(part));
  }
}

// ---------------------------------------------------------------------------------------------
// Texture atlas: shelf packing of the parts' regions at one pixels-per-meter scale, so no part
// is stretched more than its own UV mapping does.

struct Atlas {
  cv::Size size_px;
  std::vector<cv::Rect> inner_px;   // the region each part's UVs cover
  std::vector<cv::Rect> padded_px;  // with the gutter, painted with the same design
  double px_per_m = 0;
};

// Places sizes on shelves of the given width; returns the used extent.
Eigen::Vector2d PackShelves(const std::vector<Eigen::Vector2d>& sizes, double width_m,
                            std::vector<Eigen::Vector2d>* corners) {
  std::vector<size_t> order(sizes.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (sizes[a].y() != sizes[b].y()) return sizes[a].y() > sizes[b].y();
    return sizes[a].x() > sizes[b].x();
  });
  corners->assign(sizes.size(), Eigen::Vector2d::Zero());
  double x = 0, y = 0, shelf = 0, used_x = 0;
  for (size_t i : order) {
    if (x > 0 && x + sizes[i].x() > width_m) {
      y += shelf;
      x = shelf = 0;
    }
    (*corners)[i] = Eigen::Vector2d(x, y);
    x += sizes[i].x();
    used_x = std::max(used_x, x);
    shelf = std::max(shelf, sizes[i].y());
  }
  return Eigen::Vector2d(used_x, y + shelf);
}

// Tries shelf widths between the widest region and all in one row; keeps the squarest atlas.
Eigen::Vector2d PackSquarish(const std::vector<Eigen::Vector2d>& sizes,
                             std::vector<Eigen::Vector2d>* corners) {
  double widest = 0, total = 0;
  for (const auto& s : sizes) widest = std::max(widest, s.x()), total += s.x();
  Eigen::Vector2d best_extent(std::numeric_limits<double>::infinity(), 0);
  constexpr int kTries = 32;
  for (int k = 0; k <= kTries; ++k) {
    std::vector<Eigen::Vector2d> trial;
    const Eigen::Vector2d extent =
        PackShelves(sizes, widest + (total - widest) * k / kTries, &trial);
    if (extent.maxCoeff() < best_extent.maxCoeff()) best_extent = extent, *corners = trial;
  }
  return best_extent;
}

Atlas LayoutAtlas(const std::vector<Part>& parts, int texture_size_px) {
  std::vector<Eigen::Vector2d> sizes;
  for (const Part& part : parts) sizes.push_back(part.region_m);
  std::vector<Eigen::Vector2d> corners;
  // First without gutters to learn the scale, then with gutters of kGutterPx at that scale.
  const double scale0 = texture_size_px / PackSquarish(sizes, &corners).maxCoeff();
  const double gutter_m = kGutterPx / scale0;
  for (auto& s : sizes) s += Eigen::Vector2d::Constant(2 * gutter_m);
  const Eigen::Vector2d extent = PackSquarish(sizes, &corners);
  Atlas atlas;
  atlas.px_per_m = texture_size_px / extent.maxCoeff();
  const double s = atlas.px_per_m;
  atlas.size_px = cv::Size(std::max(1, static_cast<int>(std::ceil(extent.x() * s - 1e-6))),
                           std::max(1, static_cast<int>(std::ceil(extent.y() * s - 1e-6))));
  for (size_t i = 0; i < parts.size(); ++i) {
    auto px = [&](double m) { return static_cast<int>(std::lround(m * s)); };
    const Eigen::Vector2d c = corners[i];
    const cv::Rect padded(cv::Point(px(c.x()), px(c.y())),
                          cv::Point(px(c.x() + sizes[i].x()), px(c.y() + sizes[i].y())));
    cv::Rect inner(
        cv::Point(px(c.x() + gutter_m), px(c.y() + gutter_m)),
        cv::Point(px(c.x() + sizes[i].x() - gutter_m), px(c.y() + sizes[i].y() - gutter_m)));
    inner.width = std::max(inner.width, 1);
    inner.height = std::max(inner.height, 1);
    atlas.padded_px.push_back(padded & cv::Rect(cv::Point(0, 0), atlas.size_px));
    atlas.inner_px.push_back(inner & cv::Rect(cv::Point(0, 0), atlas.size_px));
  }
  return atlas;
}

// ---------------------------------------------------------------------------------------------
// Label painting: a per-object palette, then text, barcodes, tables, rectangles, checkers,
// polygons, blobs and lines, all of which give SIFT corners and blobs at many scales.
// Everything is drawn without anti-aliasing: printed labels have hard edges, the renderer filters
// the texture anyway, and anti-aliased edges made the PNGs three times larger.

cv::Scalar HsvToBgr(double h_deg, double s, double v) {
  const double c = v * s, hp = std::fmod(h_deg, 360.0) / 60.0;
  const double x = c * (1 - std::abs(std::fmod(hp, 2.0) - 1));
  double r = 0, g = 0, b = 0;
  if (hp < 1)
    r = c, g = x;
  else if (hp < 2)
    r = x, g = c;
  else if (hp < 3)
    g = c, b = x;
  else if (hp < 4)
    g = x, b = c;
  else if (hp < 5)
    r = x, b = c;
  else
    r = c, b = x;
  const double m = v - c;
  return cv::Scalar(std::round(255 * (b + m)), std::round(255 * (g + m)),
                    std::round(255 * (r + m)));
}

double Luma(const cv::Scalar& bgr) { return 0.114 * bgr[0] + 0.587 * bgr[1] + 0.299 * bgr[2]; }

const std::vector<std::string> kSyllables = {"ka",  "lo",  "mi",  "ra",  "to",  "ne",  "su",  "vi",
                                             "po",  "de",  "ba",  "chi", "fle", "gro", "zan", "mar",
                                             "tel", "qui", "bor", "sa",  "ni",  "ve",  "ru",  "plo",
                                             "den", "ko",  "lu",  "tra", "mo",  "gen"};
const std::vector<std::string> kWords = {
    "ORGANIC", "CRUNCHY",   "FRESH",       "CLASSIC", "NATURAL", "BREAKFAST", "GREEN TEA",
    "HONEY",   "COFFEE",    "WHOLE GRAIN", "EXTRA",   "LIGHT",   "ORIGINAL",  "FAMILY SIZE",
    "NEW",     "RECIPE",    "MINT",        "BERRY",   "CITRUS",  "COCOA",     "VANILLA",
    "ROASTED", "SPARKLING", "PURE",        "RICH"};
const std::vector<int> kFonts = {cv::FONT_HERSHEY_SIMPLEX,        cv::FONT_HERSHEY_PLAIN,
                                 cv::FONT_HERSHEY_DUPLEX,         cv::FONT_HERSHEY_COMPLEX,
                                 cv::FONT_HERSHEY_TRIPLEX,        cv::FONT_HERSHEY_COMPLEX_SMALL,
                                 cv::FONT_HERSHEY_SCRIPT_SIMPLEX, cv::FONT_HERSHEY_SCRIPT_COMPLEX};

std::string MadeUpWord(std::mt19937_64& rng) {
  std::string word;
  const int syllables = UniformInt(rng, 2, 4);
  for (int i = 0; i < syllables; ++i) word += Pick(rng, kSyllables);
  if (Chance(rng, 0.5)) {
    for (char& c : word) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  } else {
    word[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(word[0])));
  }
  return word;
}

std::string Digits(std::mt19937_64& rng, int count) {
  std::string s;
  for (int i = 0; i < count; ++i) s += static_cast<char>('0' + UniformInt(rng, 0, 9));
  return s;
}

std::string RandomText(std::mt19937_64& rng) {
  switch (UniformInt(rng, 0, 7)) {
    case 0:
      return Pick(rng, kWords);
    case 1:
      return MadeUpWord(rng) + " " + MadeUpWord(rng);
    case 2:
      return "NET WT " + std::to_string(UniformInt(rng, 1, 99)) + " OZ (" + Digits(rng, 3) + " g)";
    case 3:
      return std::to_string(UniformInt(rng, 1, 19)) + "." + Digits(rng, 2);
    case 4:
      return "No. " + Digits(rng, 5);
    case 5:
      return "EXP 20" + Digits(rng, 2) + "-0" + std::to_string(UniformInt(rng, 1, 9)) + "-" +
             Digits(rng, 2);
    case 6:
      return std::to_string(UniformInt(rng, 1, 99)) + "% " + Pick(rng, kWords);
    default:
      return MadeUpWord(rng);
  }
}

class LabelPainter {
 public:
  LabelPainter(std::mt19937_64& rng, const std::vector<cv::Scalar>& palette)
      : rng_(rng), palette_(palette) {}

  // canvas: the padded region; inner: the region its UVs cover, in canvas coordinates.
  void Paint(cv::Mat canvas, const cv::Rect& inner, bool wrap_u, bool label,
             const std::string& brand) {
    canvas_ = canvas;
    inner_ = inner;
    wrap_ = wrap_u;
    background_ = Pick(rng_, palette_);
    canvas_.setTo(background_);
    const int w = inner.width, h = inner.height;
    // A few background bands: long straight edges, and large areas of a second color.
    const int bands = UniformInt(rng_, 0, 3);
    for (int i = 0; i < bands; ++i) {
      const cv::Scalar color = Pick(rng_, palette_);
      if (Chance(rng_, 0.6)) {
        const int y0 = UniformInt(rng_, 0, std::max(0, h - 1)),
                  bh = UniformInt(rng_, 2, std::max(3, h / 4));
        Rect(cv::Rect(-w, y0, 3 * w, bh), color, -1);
      } else {
        const int x0 = UniformInt(rng_, 0, std::max(0, w - 1)),
                  bw = UniformInt(rng_, 2, std::max(3, w / 4));
        Rect(cv::Rect(x0, -h, bw, 3 * h), color, -1);
      }
    }
    // About one item per 60 x 60 pixels, at least a few on tiny regions.
    const int items = std::max(3, w * h / 3600);
    for (int i = 0; i < items; ++i) Item();
    if (label && h >= 24 && w >= 24) Brand(brand);
  }

 private:
  cv::Scalar Contrasting() {
    cv::Scalar color = Pick(rng_, palette_);
    for (int tries = 0; tries < 8 && std::abs(Luma(color) - Luma(background_)) < 70; ++tries)
      color = Pick(rng_, palette_);
    if (std::abs(Luma(color) - Luma(background_)) < 70)
      color = Luma(background_) > 128 ? cv::Scalar(20, 20, 20) : cv::Scalar(245, 245, 245);
    return color;
  }
  cv::Point RandomPoint() {
    return cv::Point(UniformInt(rng_, 0, inner_.width - 1), UniformInt(rng_, 0, inner_.height - 1));
  }
  int MaxExtent() const { return std::max(4, std::min(inner_.width, inner_.height)); }

  // Calls draw(offset) once, or three times shifted by the region width when the region wraps,
  // so that what crosses the u = 0/1 seam continues on the other side.
  template <typename Draw>
  void Wrapped(Draw draw) {
    const cv::Point origin = inner_.tl();
    draw(origin);
    if (wrap_) {
      draw(origin + cv::Point(inner_.width, 0));
      draw(origin - cv::Point(inner_.width, 0));
    }
  }
  void Rect(const cv::Rect& rect, const cv::Scalar& color, int thickness) {
    Wrapped([&](cv::Point o) { cv::rectangle(canvas_, rect + o, color, thickness, cv::LINE_8); });
  }
  void Text(const std::string& text, cv::Point org, int font, double scale, const cv::Scalar& color,
            int thickness) {
    Wrapped([&](cv::Point o) {
      cv::putText(canvas_, text, org + o, font, scale, color, thickness, cv::LINE_8);
    });
  }
  // Font scale for a text height in pixels.
  static double ScaleFor(const std::string& text, int font, int height_px) {
    int baseline = 0;
    const cv::Size unit = cv::getTextSize(text, font, 1.0, 1, &baseline);
    return height_px / static_cast<double>(std::max(1, unit.height));
  }

  void Item() {
    const int kind = UniformInt(rng_, 0, 99);
    const cv::Scalar color = Contrasting();
    const cv::Point p = RandomPoint();
    const int m = MaxExtent();
    if (kind < 34) {  // text of many sizes and fonts
      const std::string text = RandomText(rng_);
      const int font = Pick(rng_, kFonts) | (Chance(rng_, 0.2) ? cv::FONT_ITALIC : 0);
      const int height = UniformInt(rng_, 8, std::max(9, std::min(70, m / 3)));
      Text(text, p, font, ScaleFor(text, font, height), color,
           height > 30 ? UniformInt(rng_, 1, 3) : 1);
    } else if (kind < 44) {  // a block of small print
      const int rows = UniformInt(rng_, 2, 6), height = UniformInt(rng_, 7, 11);
      for (int r = 0; r < rows; ++r) {
        std::string line = MadeUpWord(rng_);
        for (int k = UniformInt(rng_, 1, 4); k > 0; --k)
          line += (Chance(rng_, 0.3) ? ", " + Digits(rng_, 2) + "%" : " ") + MadeUpWord(rng_);
        Text(line, p + cv::Point(0, r * (height + 4)), cv::FONT_HERSHEY_SIMPLEX,
             ScaleFor(line, cv::FONT_HERSHEY_SIMPLEX, height), color, 1);
      }
    } else if (kind < 50) {  // barcode with digits
      const int height = UniformInt(rng_, 16, std::max(17, std::min(60, m / 2)));
      const cv::Scalar ink(15, 15, 15), paper(250, 250, 250);
      int x = 0;
      const int bars = UniformInt(rng_, 20, 40);
      std::vector<std::pair<int, int>> runs;
      for (int i = 0; i < bars; ++i) {
        const int bar = UniformInt(rng_, 1, 4), space = UniformInt(rng_, 1, 3);
        runs.push_back({x, bar});
        x += bar + space;
      }
      Rect(cv::Rect(p.x - 4, p.y - 4, x + 8, height + 18), paper, -1);
      for (const auto& [bx, bw] : runs) Rect(cv::Rect(p.x + bx, p.y, bw, height), ink, -1);
      const std::string digits = Digits(rng_, 12);
      Text(digits, p + cv::Point(0, height + 11), cv::FONT_HERSHEY_PLAIN,
           ScaleFor(digits, cv::FONT_HERSHEY_PLAIN, 8), ink, 1);
    } else if (kind < 62) {  // rectangles, filled or outlined
      const cv::Rect rect(
          p, cv::Size(UniformInt(rng_, 6, std::max(7, m / 3)),
                      UniformInt(rng_, 6, std::max(7, m / 3))));
      Rect(rect, color, Chance(rng_, 0.6) ? -1 : UniformInt(rng_, 1, 4));
    } else if (kind < 68) {  // checker patch
      const int cell = UniformInt(rng_, 3, 10), n = UniformInt(rng_, 3, 6);
      const cv::Scalar other = Contrasting();
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c)
          Rect(cv::Rect(p.x + c * cell, p.y + r * cell, cell, cell), (r + c) % 2 ? color : other,
               -1);
    } else if (kind < 84) {  // blobs: discs and ellipses
      const int radius = UniformInt(rng_, 3, std::max(4, std::min(50, m / 4)));
      if (Chance(rng_, 0.5)) {
        Wrapped([&](cv::Point o) { cv::circle(canvas_, p + o, radius, color, -1, cv::LINE_8); });
      } else {
        const cv::Size axes(radius,
                            std::max(2, static_cast<int>(radius * UniformIn(rng_, 0.3, 1.0))));
        const double angle = UniformIn(rng_, 0, 180);
        Wrapped([&](cv::Point o) {
          cv::ellipse(canvas_, p + o, axes, angle, 0, 360, color, -1, cv::LINE_8);
        });
      }
    } else if (kind < 92) {  // irregular polygons: stars and shards
      const int corners = UniformInt(rng_, 3, 9),
                radius = UniformInt(rng_, 5, std::max(6, std::min(60, m / 3)));
      std::vector<cv::Point> polygon;
      for (int i = 0; i < corners; ++i) {
        const double a = 2 * kPi * (i + UniformIn(rng_, 0, 0.7)) / corners;
        const double rr = radius * UniformIn(rng_, 0.3, 1.0);
        polygon.emplace_back(p.x + static_cast<int>(rr * std::cos(a)),
                             p.y + static_cast<int>(rr * std::sin(a)));
      }
      Wrapped([&](cv::Point o) {
        std::vector<cv::Point> shifted = polygon;
        for (auto& q : shifted) q += o;
        cv::fillPoly(canvas_, std::vector<std::vector<cv::Point>>{shifted}, color, cv::LINE_8);
      });
    } else {  // lines and zigzags
      std::vector<cv::Point> line = {p};
      for (int k = UniformInt(rng_, 1, 4); k > 0; --k)
        line.push_back(line.back() + cv::Point(UniformInt(rng_, -m / 3, m / 3),
                                               UniformInt(rng_, -m / 3, m / 3)));
      const int thickness = UniformInt(rng_, 1, 4);
      Wrapped([&](cv::Point o) {
        std::vector<cv::Point> shifted = line;
        for (auto& q : shifted) q += o;
        cv::polylines(canvas_, shifted, false, color, thickness, cv::LINE_8);
      });
    }
  }

  // The product name, large, on a plate of a contrasting color.
  void Brand(const std::string& brand) {
    const int font = Chance(rng_, 0.5) ? cv::FONT_HERSHEY_TRIPLEX : cv::FONT_HERSHEY_DUPLEX;
    const int w = inner_.width, h = inner_.height;
    int baseline = 0;
    const cv::Size unit = cv::getTextSize(brand, font, 1.0, 2, &baseline);
    const double scale = std::min(0.8 * w / unit.width, 0.18 * h / unit.height);
    const cv::Size size =
        cv::getTextSize(brand, font, scale, std::max(1, static_cast<int>(2 * scale)), &baseline);
    const cv::Point org((w - size.width) / 2, static_cast<int>(h * UniformIn(rng_, 0.3, 0.5)));
    const cv::Scalar plate = Contrasting();
    Rect(cv::Rect(org.x - size.height / 3, org.y - size.height - size.height / 3,
                  size.width + 2 * (size.height / 3),
                  size.height + 2 * (size.height / 3) + baseline),
         plate, -1);
    const cv::Scalar ink = std::abs(Luma(plate) - 20) > std::abs(Luma(plate) - 245)
                               ? cv::Scalar(20, 20, 20)
                               : cv::Scalar(245, 245, 245);
    Text(brand, org, font, scale, ink, std::max(1, static_cast<int>(2 * scale)));
  }

  std::mt19937_64& rng_;
  const std::vector<cv::Scalar>& palette_;
  cv::Mat canvas_;
  cv::Rect inner_;
  bool wrap_ = false;
  cv::Scalar background_;
};

std::vector<cv::Scalar> MakePalette(std::mt19937_64& rng) {
  const double hue = UniformIn(rng, 0, 360);
  std::vector<cv::Scalar> palette;
  // Related hues plus one complementary color, light and dark, and near-white and near-black.
  for (int i = 0; i < 4; ++i)
    palette.push_back(HsvToBgr(hue + 35 * i + UniformIn(rng, -10, 10), UniformIn(rng, 0.4, 0.95),
                               UniformIn(rng, 0.35, 1.0)));
  palette.push_back(HsvToBgr(hue + 180, UniformIn(rng, 0.5, 1.0), UniformIn(rng, 0.6, 1.0)));
  palette.push_back(cv::Scalar(235, 240, 242));
  palette.push_back(cv::Scalar(25, 22, 20));
  return palette;
}

void CheckShape(const ObjectSpec& spec) {
  POSEBENCH_CHECK(spec.height_m > 0.02) << spec.name << ": height " << spec.height_m;
  if (spec.kind == ObjectKind::kBox) {
    POSEBENCH_CHECK(spec.width_m > 0.02 && spec.depth_m > 0.02) << spec.name;
  } else {
    POSEBENCH_CHECK(spec.radius_m > 0.015) << spec.name << ": radius " << spec.radius_m;
  }
  if (spec.kind == ObjectKind::kBottle || spec.kind == ObjectKind::kJar)
    POSEBENCH_CHECK(spec.neck_radius_m > 0.005 && spec.neck_radius_m < spec.radius_m) << spec.name;
  if (spec.kind == ObjectKind::kMug)
    POSEBENCH_CHECK(spec.wall_m > 0.002 && spec.handle_reach_m > 0.015) << spec.name;
}

// ---------------------------------------------------------------------------------------------
// Writing the set.

double RoundMicro(double x) { return std::round(x * 1e6) / 1e6; }

bool IsOurObjectFile(const std::string& name) {
  static const std::regex pattern("obj_[0-9]+_(box|can|bottle|jar|mug)\\.glb");
  return std::regex_match(name, pattern);
}

// Checks out_dir and creates it when missing; throws before anything is written.
void PrepareOutDir(const MakeObjectsOptions& options) {
  const std::filesystem::path& dir = options.out_dir;
  std::error_code error;
  const auto status = std::filesystem::status(dir, error);
  if (std::filesystem::exists(status)) {
    if (!std::filesystem::is_directory(status)) throw InputError(dir, "exists and is not a folder");
    const bool empty = std::filesystem::is_empty(dir, error);
    if (error) throw InputError(dir, "cannot be read: " + error.message());
    if (!empty && !options.overwrite)
      throw InputError(dir, "folder is not empty (pass --overwrite to replace its objects)");
    return;
  }
  std::filesystem::create_directories(dir, error);
  if (error) throw InputError(dir, "cannot create folder: " + error.message());
}

}  // namespace

std::string ObjectKindName(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::kBox:
      return "box";
    case ObjectKind::kCan:
      return "can";
    case ObjectKind::kBottle:
      return "bottle";
    case ObjectKind::kJar:
      return "jar";
    case ObjectKind::kMug:
      return "mug";
  }
  return "unknown";
}

ObjectSpec MakeObjectSpec(std::uint64_t set_seed, int index) {
  POSEBENCH_CHECK(index >= 0) << "object index " << index;
  static constexpr std::array<ObjectKind, 5> kCycle = {
      ObjectKind::kBox, ObjectKind::kCan, ObjectKind::kBottle, ObjectKind::kJar, ObjectKind::kMug};
  ObjectSpec spec;
  spec.index = index;
  spec.kind = kCycle[index % kCycle.size()];
  spec.set_seed = set_seed;
  spec.seed = ObjectSeed(set_seed, index);
  char name[64];
  std::snprintf(name, sizeof(name), "obj_%02d_%s", index + 1, ObjectKindName(spec.kind).c_str());
  spec.name = name;
  spec.file = spec.name + ".glb";
  std::mt19937_64 rng(Mix64(spec.seed ^ 0x5348415045ull));  // the shape stream ("SHAPE")
  // The first round through the kinds takes the first variant, the second the other one, and so
  // on, so that ten objects hold every variant.
  const bool first_variant = (index / 5) % 2 == 0;
  switch (spec.kind) {
    case ObjectKind::kBox:
      if (first_variant) {
        spec.variant = "cereal";
        spec.width_m = UniformIn(rng, 0.19, 0.25);
        spec.depth_m = UniformIn(rng, 0.055, 0.085);
        spec.height_m = UniformIn(rng, 0.26, 0.30);
      } else {
        spec.variant = "tea";
        spec.width_m = UniformIn(rng, 0.12, 0.17);
        spec.depth_m = UniformIn(rng, 0.06, 0.08);
        spec.height_m = UniformIn(rng, 0.06, 0.08);
      }
      break;
    case ObjectKind::kCan:
      if (first_variant) {
        spec.variant = "soda";
        spec.radius_m = UniformIn(rng, 0.032, 0.034);
        spec.height_m = UniformIn(rng, 0.115, 0.125);
      } else {
        spec.variant = "soup";
        spec.radius_m = UniformIn(rng, 0.037, 0.043);
        spec.height_m = UniformIn(rng, 0.095, 0.11);
      }
      break;
    case ObjectKind::kBottle:
      if (first_variant) {
        spec.variant = "slim";
        spec.radius_m = UniformIn(rng, 0.028, 0.034);
        spec.height_m = UniformIn(rng, 0.21, 0.27);
        spec.neck_radius_m = UniformIn(rng, 0.011, 0.0135);
      } else {
        spec.variant = "wide";
        spec.radius_m = UniformIn(rng, 0.038, 0.045);
        spec.height_m = UniformIn(rng, 0.17, 0.22);
        spec.neck_radius_m = UniformIn(rng, 0.014, 0.018);
      }
      break;
    case ObjectKind::kJar:
      if (first_variant) {
        spec.variant = "jam";
        spec.radius_m = UniformIn(rng, 0.035, 0.042);
        spec.height_m = UniformIn(rng, 0.09, 0.12);
      } else {
        spec.variant = "tall";
        spec.radius_m = UniformIn(rng, 0.04, 0.05);
        spec.height_m = UniformIn(rng, 0.12, 0.15);
      }
      spec.neck_radius_m = spec.radius_m * UniformIn(rng, 0.8, 0.88);
      break;
    case ObjectKind::kMug:
      spec.variant = first_variant ? "mug" : "cup";
      spec.radius_m = first_variant ? UniformIn(rng, 0.038, 0.045) : UniformIn(rng, 0.036, 0.04);
      spec.height_m = first_variant ? UniformIn(rng, 0.085, 0.105) : UniformIn(rng, 0.07, 0.08);
      spec.wall_m = UniformIn(rng, 0.004, 0.006);
      spec.handle_reach_m = UniformIn(rng, 0.025, 0.035);
      break;
  }
  return spec;
}

Mesh MakeObjectMesh(const ObjectSpec& spec, int texture_size_px) {
  CheckShape(spec);
  POSEBENCH_CHECK(texture_size_px >= kMinTextureSizePx && texture_size_px <= kMaxTextureSizePx)
      << "texture size " << texture_size_px;
  std::vector<Part> parts;
  switch (spec.kind) {
    case ObjectKind::kBox:
      AddBoxParts(spec, &parts);
      break;
    case ObjectKind::kCan:
      AddLatheParts(CanProfile(spec), 3, &parts);
      break;
    case ObjectKind::kBottle:
      AddLatheParts(BottleProfile(spec), 1, &parts);
      break;
    case ObjectKind::kJar:
      AddLatheParts(JarProfile(spec), 1, &parts);
      break;
    case ObjectKind::kMug:
      AddLatheParts(MugProfile(spec), 1, &parts);
      AddHandleParts(spec, &parts);
      break;
  }

  const Atlas atlas = LayoutAtlas(parts, texture_size_px);
  std::mt19937_64 rng(Mix64(spec.seed ^ 0x5445585455ull));  // the texture stream ("TEXTU")
  const std::vector<cv::Scalar> palette = MakePalette(rng);
  std::string brand = MadeUpWord(rng);
  for (char& c : brand) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  cv::Mat texture(atlas.size_px, CV_8UC3, cv::Scalar(128, 128, 128));
  LabelPainter painter(rng, palette);
  MeshBuilder builder;
  for (size_t i = 0; i < parts.size(); ++i) {
    const cv::Rect& padded = atlas.padded_px[i];
    const cv::Rect inner = atlas.inner_px[i] - padded.tl();
    painter.Paint(texture(padded), inner, parts[i].wrap_u, parts[i].label, brand);
    const cv::Rect& r = atlas.inner_px[i];
    const UvRect rect{static_cast<double>(r.x) / atlas.size_px.width,
                      static_cast<double>(r.y) / atlas.size_px.height,
                      static_cast<double>(r.width) / atlas.size_px.width,
                      static_cast<double>(r.height) / atlas.size_px.height};
    parts[i].emit(rect, &builder);
  }

  Mesh mesh = std::move(builder.mesh());
  // Origin at the bounding-box center, as BOP models have it.
  const Eigen::Vector3f center = mesh.BoundingBox().center();
  for (auto& p : mesh.positions_m) p -= center;
  Material material;
  material.name = spec.name;
  material.base_color_bgr = texture;
  material.texture_source = "generated";
  mesh.materials.push_back(std::move(material));
  mesh.format = "procedural";
  mesh.CheckConsistent();
  return mesh;
}

void MakeObjectsOptions::Check() const {
  if (count < 1) throw InputError("--count: must be at least 1, got " + std::to_string(count));
  if (texture_size_px < kMinTextureSizePx || texture_size_px > kMaxTextureSizePx)
    throw InputError("--texture-size: must be in " + std::to_string(kMinTextureSizePx) + ".." +
                     std::to_string(kMaxTextureSizePx) + " pixels, got " +
                     std::to_string(texture_size_px));
  if (out_dir.empty()) throw InputError("--out: an output folder is required");
}

std::vector<ObjectSpec> MakeObjects(const MakeObjectsOptions& options) {
  options.Check();
  PrepareOutDir(options);
  std::vector<ObjectSpec> specs;
  std::vector<std::pair<std::filesystem::path, std::string>> files;
  nlohmann::ordered_json objects = nlohmann::ordered_json::array();
  for (int i = 0; i < options.count; ++i) {
    ObjectSpec spec = MakeObjectSpec(options.seed, i);
    const Mesh mesh = MakeObjectMesh(spec, options.texture_size_px);
    const Eigen::Vector3f size = mesh.BoundingBox().sizes();
    spec.size_m = size.cast<double>();
    spec.diameter_m = mesh.DiameterM();
    spec.triangle_count = mesh.triangles.size();
    files.emplace_back(options.out_dir / spec.file, EncodeGlb(mesh, spec.name));
    nlohmann::ordered_json entry;
    entry["name"] = spec.name;
    entry["kind"] = ObjectKindName(spec.kind);
    entry["variant"] = spec.variant;
    entry["file"] = spec.file;
    entry["size_m"] = {RoundMicro(spec.size_m.x()), RoundMicro(spec.size_m.y()),
                       RoundMicro(spec.size_m.z())};
    entry["diameter_m"] = RoundMicro(spec.diameter_m);
    entry["triangle_count"] = spec.triangle_count;
    entry["index"] = spec.index;
    entry["seed"] = spec.set_seed;
    objects.push_back(std::move(entry));
    specs.push_back(std::move(spec));
  }
  nlohmann::ordered_json json;
  json["generator"] = "posebench make-objects";
  json["seed"] = options.seed;
  json["count"] = options.count;
  json["texture_size_px"] = options.texture_size_px;
  json["units"] = "m";
  json["frame"] = "origin at the bounding-box center, Z up";
  json["objects"] = std::move(objects);
  // objects.json last: it is renamed into place only after every object it lists.
  files.emplace_back(options.out_dir / kObjectsJson, json.dump(2) + "\n");
  WriteFilesAtomically(files);

  // Objects of an earlier, larger set would otherwise sit there unlisted.
  std::set<std::string> current;
  for (const auto& spec : specs) current.insert(spec.file);
  std::error_code error;
  std::vector<std::filesystem::path> stale;
  for (const auto& entry : std::filesystem::directory_iterator(options.out_dir, error)) {
    const std::string name = entry.path().filename().string();
    if (IsOurObjectFile(name) && !current.count(name)) stale.push_back(entry.path());
  }
  for (const auto& path : stale) std::filesystem::remove(path, error);
  // And temporaries of an interrupted earlier run.
  RemoveAtomicTemporaries(options.out_dir);
  return specs;
}

}  // namespace posebench::sim
