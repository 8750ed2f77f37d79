// The surfaces of the procedural objects: lathe profiles (cans, bottles, jars, mugs), the mug's
// handle and the six faces of a box, each a Part emitted into its own rectangle of the texture
// atlas (procedural_objects_internal.h).

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "core/error.h"
#include "sim/shapes/procedural_objects_internal.h"

namespace posebench::sim::internal {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kLatheSegments = 64;   // around the axis; a multiple of 4 puts vertices on the bbox
constexpr int kHandleSegments = 40;  // along the mug handle
constexpr int kHandleSides = 20;     // around the handle's cross-section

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

}  // namespace

void AddObjectParts(const ObjectSpec& spec, std::vector<Part>* parts) {
  switch (spec.kind) {
    case ObjectKind::kBox:
      AddBoxParts(spec, parts);
      break;
    case ObjectKind::kCan:
      AddLatheParts(CanProfile(spec), 3, parts);
      break;
    case ObjectKind::kBottle:
      AddLatheParts(BottleProfile(spec), 1, parts);
      break;
    case ObjectKind::kJar:
      AddLatheParts(JarProfile(spec), 1, parts);
      break;
    case ObjectKind::kMug:
      AddLatheParts(MugProfile(spec), 1, parts);
      AddHandleParts(spec, parts);
      break;
  }
}

}  // namespace posebench::sim::internal
