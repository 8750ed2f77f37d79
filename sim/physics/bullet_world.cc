#include "sim/physics/bullet_world.h"

#include <btBulletCollisionCommon.h>
#include <btBulletDynamicsCommon.h>
#include <LinearMath/btConvexHullComputer.h>
#include <LinearMath/btScalar.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <ctime>
#include <mutex>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <unordered_map>
#include <utility>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/random.h"
#include "sim/shapes/textures.h"

namespace posebench::sim {

std::string BulletVersionString() {
  const int version = btGetVersion();  // e.g. 324 for 3.24
  return std::to_string(version / 100) + "." + std::to_string(version % 100);
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTableThicknessM = 0.04;
// An object this far below the support surface has fallen off: the attempt fails.
constexpr double kFellOffDepthM = 0.1;
constexpr int kSupportUserIndex = -1;
constexpr double kSupportFriction = 0.6;
// Bullet keeps a box's outer size whatever its margin; this one suits GJK against small hulls.
constexpr double kSupportMarginM = 0.002;

[[noreturn]] void ThrowField(const std::string& field, const std::string& reason) {
  std::string message = field;
  message.append(": ").append(reason);
  throw InputError(message);
}

void CheckPositive(const std::string& field, double value) {
  if (!(value > 0) || !std::isfinite(value)) ThrowField(field, "must be a positive number");
}

// ---------------------------------------------------------------------------------------------
// Randomness from raw std::mt19937_64 output (the standard distributions differ by library).

// Uniform01, UniformIn and RandomRotation come from core/random.h.

// ---------------------------------------------------------------------------------------------
// Convex hulls (Bullet's hull computer) and their volumes.

struct Hull {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::vector<int>> faces;  // counter-clockwise seen from outside
};

// With shrink_m > 0 every face moves inwards by shrink_m, clamped to 0.3 of the hull's inner
// radius so that thin pieces keep their volume; *applied_shrink_m receives the amount used.
Hull ComputeHull(const std::vector<Eigen::Vector3d>& points, double shrink_m = 0,
                 double* applied_shrink_m = nullptr) {
  Hull hull;
  if (applied_shrink_m) *applied_shrink_m = 0;
  if (points.size() < 4) return hull;
  btConvexHullComputer computer;
  const btScalar applied = computer.compute(
      points.front().data(), sizeof(Eigen::Vector3d), static_cast<int>(points.size()),
      static_cast<btScalar>(shrink_m), static_cast<btScalar>(0.3));
  if (applied_shrink_m) *applied_shrink_m = std::max(0.0, static_cast<double>(applied));
  for (int i = 0; i < computer.vertices.size(); ++i) {
    const btVector3& v = computer.vertices[i];
    hull.vertices.emplace_back(v.x(), v.y(), v.z());
  }
  for (int f = 0; f < computer.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &computer.edges[computer.faces[f]];
    const btConvexHullComputer::Edge* edge = first;
    std::vector<int> face;
    do {
      face.push_back(edge->getTargetVertex());
      edge = edge->getNextEdgeOfFace();
    } while (edge != first && face.size() <= hull.vertices.size());
    if (face.size() >= 3) hull.faces.push_back(std::move(face));
  }
  return hull;
}

// Volume, first and second moments of a solid polytope (unit density), by tetrahedra from the
// mean vertex: integral of 1, x and x x^T over the solid.
struct Moments {
  double volume = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
};

Moments HullMoments(const Hull& hull) {
  Moments m;
  if (hull.vertices.empty()) return m;
  Eigen::Vector3d o = Eigen::Vector3d::Zero();
  for (const auto& v : hull.vertices) o += v;
  o /= static_cast<double>(hull.vertices.size());
  for (const auto& face : hull.faces) {
    for (std::size_t k = 1; k + 1 < face.size(); ++k) {
      const Eigen::Vector3d& a = hull.vertices[face[0]];
      const Eigen::Vector3d& b = hull.vertices[face[k]];
      const Eigen::Vector3d& c = hull.vertices[face[k + 1]];
      const double v = (a - o).dot((b - o).cross(c - o)) / 6;
      const Eigen::Vector3d sum = o + a + b + c;
      m.volume += v;
      m.first += v * sum / 4;
      // Tetrahedron second moment: V/20 (sum_i p_i p_i^T + s s^T).
      m.second += v / 20 *
                  (o * o.transpose() + a * a.transpose() + b * b.transpose() +
                   c * c.transpose() + sum * sum.transpose());
    }
  }
  if (m.volume < 0) {  // faces wound the other way
    m.volume = -m.volume;
    m.first = -m.first;
    m.second = -m.second;
  }
  return m;
}

double HullVolume(const std::vector<Eigen::Vector3d>& points) {
  return HullMoments(ComputeHull(points)).volume;
}

// ---------------------------------------------------------------------------------------------
// Solid volume of the mesh inside an axis-aligned box, from vertical columns: each column holds
// the z intervals inside the closed surface (pairs of sorted crossings).

class SolidColumns {
 public:
  SolidColumns(const std::vector<Eigen::Vector3d>& vertices,
               const std::vector<std::array<int, 3>>& triangles, int columns)
      : vertices_(vertices), triangles_(triangles) {
    box_.setEmpty();
    for (const auto& v : vertices) box_.extend(v);
    const Eigen::Vector3d size = box_.sizes();
    cell_m_ = std::max(size.x(), size.y()) / columns;
    if (!(cell_m_ > 0)) cell_m_ = 1e-3;
    nx_ = std::max(1, static_cast<int>(std::ceil(size.x() / cell_m_)));
    ny_ = std::max(1, static_cast<int>(std::ceil(size.y() / cell_m_)));
    intervals_.resize(static_cast<std::size_t>(nx_) * ny_);
    cell_triangles_.resize(intervals_.size());
    std::vector<std::vector<std::pair<double, int>>> hits(intervals_.size());
    for (std::size_t ti = 0; ti < triangles.size(); ++ti) {
      const auto& t = triangles[ti];
      const Eigen::Vector3d &a = vertices[t[0]], &b = vertices[t[1]], &c = vertices[t[2]];
      const double area2 = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
      if (area2 == 0) continue;  // vertical: the column grazes it
      const double x_lo = std::min({a.x(), b.x(), c.x()}), x_hi = std::max({a.x(), b.x(), c.x()});
      const double y_lo = std::min({a.y(), b.y(), c.y()}), y_hi = std::max({a.y(), b.y(), c.y()});
      const int i0 = std::max(0, static_cast<int>(std::floor((x_lo - box_.min().x()) / cell_m_ - kJitter)));
      const int i1 = std::min(nx_ - 1, static_cast<int>(std::floor((x_hi - box_.min().x()) / cell_m_)));
      const int j0 = std::max(0, static_cast<int>(std::floor((y_lo - box_.min().y()) / cell_m_ - kJitter)));
      const int j1 = std::min(ny_ - 1, static_cast<int>(std::floor((y_hi - box_.min().y()) / cell_m_)));
      for (int j = std::max(0, CellY(y_lo)); j <= std::min(ny_ - 1, CellY(y_hi)); ++j)
        for (int i = std::max(0, CellX(x_lo)); i <= std::min(nx_ - 1, CellX(x_hi)); ++i)
          cell_triangles_[static_cast<std::size_t>(j) * nx_ + i].push_back(static_cast<int>(ti));
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const double px = ColumnX(i), py = ColumnY(j);
          // Barycentric coordinates of the column in the triangle's xy projection.
          const double w1 = ((px - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (py - a.y())) / area2;
          const double w2 = ((b.x() - a.x()) * (py - a.y()) - (px - a.x()) * (b.y() - a.y())) / area2;
          const double w0 = 1 - w1 - w2;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          hits[static_cast<std::size_t>(j) * nx_ + i].emplace_back(
              w0 * a.z() + w1 * b.z() + w2 * c.z(), area2 > 0 ? -1 : 1);
        }
      }
    }
    for (std::size_t k = 0; k < hits.size(); ++k) {
      auto& h = hits[k];
      std::sort(h.begin(), h.end());
      // A downward-facing crossing enters the solid, an upward one leaves it (winding count).
      int winding = 0;
      double start = 0;
      for (const auto& [z, sign] : h) {
        const int before = winding;
        winding += sign;
        if (before <= 0 && winding > 0) start = z;
        if (before > 0 && winding <= 0) intervals_[k].emplace_back(start, z);
      }
    }
  }

  // Whether p is inside the closed surface: the winding number of a vertical ray upwards.
  bool Inside(const Eigen::Vector3d& p) const {
    const int i = CellX(p.x()), j = CellY(p.y());
    if (i < 0 || j < 0 || i >= nx_ || j >= ny_) return false;
    int winding = 0;
    for (const int ti : cell_triangles_[static_cast<std::size_t>(j) * nx_ + i]) {
      const auto& t = triangles_[ti];
      const Eigen::Vector3d &a = vertices_[t[0]], &b = vertices_[t[1]], &c = vertices_[t[2]];
      const double area2 = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
      if (area2 == 0) continue;
      const double w1 = ((p.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (p.y() - a.y())) / area2;
      const double w2 = ((b.x() - a.x()) * (p.y() - a.y()) - (p.x() - a.x()) * (b.y() - a.y())) / area2;
      const double w0 = 1 - w1 - w2;
      if (w0 < 0 || w1 < 0 || w2 < 0) continue;
      if (w0 * a.z() + w1 * b.z() + w2 * c.z() > p.z()) winding += area2 > 0 ? 1 : -1;
    }
    return winding > 0;
  }

  double VolumeInBox(const Eigen::AlignedBox3d& box) const {
    double length = 0;
    for (int j = 0; j < ny_; ++j) {
      const double py = ColumnY(j);
      if (py < box.min().y() || py >= box.max().y()) continue;
      for (int i = 0; i < nx_; ++i) {
        const double px = ColumnX(i);
        if (px < box.min().x() || px >= box.max().x()) continue;
        for (const auto& [z0, z1] : intervals_[static_cast<std::size_t>(j) * nx_ + i])
          length += std::max(0.0, std::min(z1, box.max().z()) - std::max(z0, box.min().z()));
      }
    }
    return length * cell_m_ * cell_m_;
  }

 private:
  // Column centers are nudged off the cell centers so that they rarely hit mesh edges exactly.
  static constexpr double kJitter = 0.0137;
  double ColumnX(int i) const { return box_.min().x() + (i + 0.5 + kJitter) * cell_m_; }
  double ColumnY(int j) const { return box_.min().y() + (j + 0.5 + kJitter) * cell_m_; }
  int CellX(double x) const { return static_cast<int>(std::floor((x - box_.min().x()) / cell_m_)); }
  int CellY(double y) const { return static_cast<int>(std::floor((y - box_.min().y()) / cell_m_)); }

  std::vector<Eigen::Vector3d> vertices_;
  std::vector<std::array<int, 3>> triangles_;
  std::vector<std::vector<int>> cell_triangles_;  // triangles whose xy box touches each cell

  Eigen::AlignedBox3d box_;
  double cell_m_ = 0;
  int nx_ = 0, ny_ = 0;
  std::vector<std::vector<std::pair<double, double>>> intervals_;
};

// ---------------------------------------------------------------------------------------------
// Convex decomposition by recursive axis-aligned cuts of the surface.

// The surface inside an axis-aligned box: an indexed triangle soup.
struct Piece {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
  // Points of the solid's boundary on the box's edges and corners, which no triangle holds
  // where the solid fills the box up to its edges.
  std::vector<Eigen::Vector3d> extras;
  Eigen::AlignedBox3d box;
  double hull_volume = 0;
  double solid_volume = 0;
  bool final = false;
};

struct QuantizedKey {
  std::int64_t x, y, z;
  bool operator==(const QuantizedKey& o) const { return x == o.x && y == o.y && z == o.z; }
};
struct QuantizedKeyHash {
  std::size_t operator()(const QuantizedKey& k) const {
    return static_cast<std::size_t>(k.x * 73856093 ^ k.y * 19349663 ^ k.z * 83492791);
  }
};

// Builds a piece from polygons, welding equal positions (to 0.1 micrometer).
class PieceBuilder {
 public:
  int Add(const Eigen::Vector3d& p) {
    const QuantizedKey key{std::llround(p.x() * 1e7), std::llround(p.y() * 1e7),
                           std::llround(p.z() * 1e7)};
    const auto [it, inserted] = index_.emplace(key, static_cast<int>(piece_.vertices.size()));
    if (inserted) piece_.vertices.push_back(p);
    return it->second;
  }
  void AddPolygon(const std::vector<Eigen::Vector3d>& polygon) {
    if (polygon.size() < 3) return;
    std::vector<int> ids;
    for (const auto& p : polygon) {
      const int id = Add(p);
      if (ids.empty() || ids.back() != id) ids.push_back(id);
    }
    if (ids.size() > 1 && ids.front() == ids.back()) ids.pop_back();
    for (std::size_t k = 1; k + 1 < ids.size(); ++k)
      piece_.triangles.push_back({ids[0], ids[k], ids[k + 1]});
  }
  Piece Take() { return std::move(piece_); }

 private:
  Piece piece_;
  std::unordered_map<QuantizedKey, int, QuantizedKeyHash> index_;
};

std::vector<Eigen::Vector3d> PiecePoints(const Piece& piece) {
  std::vector<Eigen::Vector3d> points = piece.vertices;
  points.insert(points.end(), piece.extras.begin(), piece.extras.end());
  return points;
}

// Point where edge (i, j) crosses x[axis] = c, computed from the lower index so that both
// triangles of an edge get the same bits.
Eigen::Vector3d EdgeCut(const Piece& piece, int i, int j, int axis, double c) {
  if (i > j) std::swap(i, j);
  const Eigen::Vector3d &a = piece.vertices[i], &b = piece.vertices[j];
  const double t = (c - a[axis]) / (b[axis] - a[axis]);
  Eigen::Vector3d p = a + t * (b - a);
  p[axis] = c;
  return p;
}

// Where the segment from `start` along +e_axis of length_m crosses the piece's triangles.
void AddPiercings(const Piece& piece, const Eigen::Vector3d& start, int axis, double length_m,
                  std::vector<Eigen::Vector3d>* out) {
  const int b = (axis + 1) % 3, d = (axis + 2) % 3;
  for (const auto& t : piece.triangles) {
    const Eigen::Vector3d &p0 = piece.vertices[t[0]], &p1 = piece.vertices[t[1]],
                          &p2 = piece.vertices[t[2]];
    const double area2 = (p1[b] - p0[b]) * (p2[d] - p0[d]) - (p2[b] - p0[b]) * (p1[d] - p0[d]);
    if (area2 == 0) continue;
    const double w1 =
        ((start[b] - p0[b]) * (p2[d] - p0[d]) - (p2[b] - p0[b]) * (start[d] - p0[d])) / area2;
    const double w2 =
        ((p1[b] - p0[b]) * (start[d] - p0[d]) - (start[b] - p0[b]) * (p1[d] - p0[d])) / area2;
    const double w0 = 1 - w1 - w2;
    if (w0 < 0 || w1 < 0 || w2 < 0) continue;
    const double s = w0 * p0[axis] + w1 * p1[axis] + w2 * p2[axis] - start[axis];
    if (s < 0 || s > length_m) continue;
    Eigen::Vector3d p = start;
    p[axis] += s;
    out->push_back(p);
  }
}

// Boundary points of the solid on the rectangle where x[axis] = c cuts the piece's box: its
// corners inside the solid and where its four edges cross the surface.
std::vector<Eigen::Vector3d> CutRectanglePoints(const Piece& piece, const SolidColumns& columns,
                                                int axis, double c) {
  std::vector<Eigen::Vector3d> points;
  const int b = (axis + 1) % 3, d = (axis + 2) % 3;
  const Eigen::Vector3d lo = piece.box.min(), size = piece.box.sizes();
  for (int k = 0; k < 4; ++k) {
    Eigen::Vector3d corner;
    corner[axis] = c;
    corner[b] = lo[b] + (k & 1 ? size[b] : 0);
    corner[d] = lo[d] + (k & 2 ? size[d] : 0);
    if (columns.Inside(corner)) points.push_back(corner);
    // Edges along b from the corners with k & 1 == 0, along d from those with k & 2 == 0.
    if (!(k & 1)) AddPiercings(piece, corner, b, size[b], &points);
    if (!(k & 2)) AddPiercings(piece, corner, d, size[d], &points);
  }
  return points;
}

// The points of both halves of a piece cut at x[axis] = c: vertices on each side and the edge
// crossings (each undirected edge once, from the triangle that lists it with i < j).
void CutPoints(const Piece& piece, const SolidColumns& columns, int axis, double c,
               std::vector<Eigen::Vector3d>* below, std::vector<Eigen::Vector3d>* above) {
  below->clear();
  above->clear();
  for (const auto& v : piece.vertices) (v[axis] < c ? below : above)->push_back(v);
  for (const auto& v : piece.extras) (v[axis] < c ? below : above)->push_back(v);
  for (const auto& v : CutRectanglePoints(piece, columns, axis, c)) {
    below->push_back(v);
    above->push_back(v);
  }
  for (const auto& t : piece.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int i = t[k], j = t[(k + 1) % 3];
      if (i >= j) continue;
      const bool bi = piece.vertices[i][axis] < c, bj = piece.vertices[j][axis] < c;
      if (bi == bj) continue;
      const Eigen::Vector3d p = EdgeCut(piece, i, j, axis, c);
      below->push_back(p);
      above->push_back(p);
    }
  }
}

std::pair<Piece, Piece> CutPiece(const Piece& piece, const SolidColumns& columns, int axis,
                                 double c) {
  PieceBuilder below, above;
  std::vector<Eigen::Vector3d> poly_below, poly_above;
  for (const auto& t : piece.triangles) {
    poly_below.clear();
    poly_above.clear();
    for (int k = 0; k < 3; ++k) {
      const int i = t[k], j = t[(k + 1) % 3];
      const Eigen::Vector3d& a = piece.vertices[i];
      const bool ai = a[axis] < c, bj = piece.vertices[j][axis] < c;
      (ai ? poly_below : poly_above).push_back(a);
      if (ai != bj) {
        const Eigen::Vector3d p = EdgeCut(piece, i, j, axis, c);
        poly_below.push_back(p);
        poly_above.push_back(p);
      }
    }
    below.AddPolygon(poly_below);
    above.AddPolygon(poly_above);
  }
  std::pair<Piece, Piece> halves{below.Take(), above.Take()};
  halves.first.box = halves.second.box = piece.box;
  halves.first.box.max()[axis] = c;
  halves.second.box.min()[axis] = c;
  for (const auto& v : piece.extras) (v[axis] < c ? halves.first : halves.second).extras.push_back(v);
  for (const auto& v : CutRectanglePoints(piece, columns, axis, c)) {
    halves.first.extras.push_back(v);
    halves.second.extras.push_back(v);
  }
  return halves;
}

// Outward unit normal and offset (n.x <= d inside) of each face of a hull.
std::vector<std::pair<Eigen::Vector3d, double>> FacePlanes(const Hull& hull) {
  std::vector<std::pair<Eigen::Vector3d, double>> planes;
  for (const auto& face : hull.faces) {
    const Eigen::Vector3d& a = hull.vertices[face[0]];
    Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // Newell's normal, outward
    for (std::size_t k = 0; k < face.size(); ++k)
      normal += (hull.vertices[face[k]] - a).cross(hull.vertices[face[(k + 1) % face.size()]] - a);
    if (normal.norm() <= 0) continue;
    normal.normalize();
    planes.emplace_back(normal, normal.dot(a));
  }
  return planes;
}

// A hull of few vertices inside the given one, within tolerance_m of it (when max_vertices
// allows): vertices are added farthest-outside first. Support mapping in Bullet is a scan over
// the vertices, so a lathe body's hundreds of ring vertices would dominate the cost of every
// contact.
std::vector<Eigen::Vector3d> SimplifyHull(const std::vector<Eigen::Vector3d>& vertices,
                                          double tolerance_m, int max_vertices) {
  if (static_cast<int>(vertices.size()) <= 8) return vertices;
  std::vector<bool> used(vertices.size(), false);
  std::vector<Eigen::Vector3d> subset;
  const auto take = [&](std::size_t i) {
    if (!used[i]) {
      used[i] = true;
      subset.push_back(vertices[i]);
    }
  };
  // Extremes along the axes and the diagonals give a first hull of volume.
  for (int axis = 0; axis < 13; ++axis) {
    Eigen::Vector3d direction = Eigen::Vector3d::Zero();
    if (axis < 3) {
      direction[axis] = 1;
    } else {
      const int k = axis - 3;
      direction = Eigen::Vector3d(1, k & 1 ? -1 : 1, k & 2 ? -1 : 1);
      if (k >= 4) direction[k % 3] = 0;
    }
    std::size_t lo = 0, hi = 0;
    for (std::size_t i = 1; i < vertices.size(); ++i) {
      if (vertices[i].dot(direction) < vertices[lo].dot(direction)) lo = i;
      if (vertices[i].dot(direction) > vertices[hi].dot(direction)) hi = i;
    }
    take(lo);
    take(hi);
  }
  // Quickhull-like rounds: each face of the current hull takes its farthest vertex outside it
  // (beyond the tolerance), farthest first while the budget lasts, so a few rounds suffice.
  while (static_cast<int>(subset.size()) < max_vertices) {
    const Hull hull = ComputeHull(subset);
    const auto planes = FacePlanes(hull);
    if (planes.empty()) break;
    std::vector<std::pair<double, std::size_t>> farthest_of_face(
        planes.size(), {tolerance_m, vertices.size()});
    for (std::size_t i = 0; i < vertices.size(); ++i) {
      if (used[i]) continue;
      double outside = -std::numeric_limits<double>::infinity();
      std::size_t face = 0;
      for (std::size_t f = 0; f < planes.size(); ++f) {
        const double d = planes[f].first.dot(vertices[i]) - planes[f].second;
        if (d > outside) {
          outside = d;
          face = f;
        }
      }
      if (outside > farthest_of_face[face].first) farthest_of_face[face] = {outside, i};
    }
    std::vector<std::pair<double, std::size_t>> picks;
    for (const auto& pick : farthest_of_face)
      if (pick.second < vertices.size()) picks.push_back(pick);
    if (picks.empty()) break;
    // Farthest first; ties by index, so the result never depends on the sort's implementation.
    std::sort(picks.begin(), picks.end(), [](const auto& a, const auto& b) {
      return a.first != b.first ? a.first > b.first : a.second < b.second;
    });
    for (const auto& pick : picks) {
      if (static_cast<int>(subset.size()) >= max_vertices) break;
      take(pick.second);
    }
  }
  return ComputeHull(subset).vertices;
}

// Re-simplifying a shrunk hull may cut its corners by this much, meters.
constexpr double kShrunkHullToleranceM = 0.00005;
// A hull too thin to shrink keeps this margin (and is that much larger than the mesh).
constexpr double kMinHullMarginM = 0.0001;

struct ShrunkHull {
  std::vector<Eigen::Vector3d> vertices;
  double margin_m = 0;
};

// The hull shrunk by margin_m (less for a thin one) with the margin that restores its size.
// Shrinking splits every vertex of degree > 3, so the result is simplified again to the
// vertex count the hull had.
ShrunkHull ShrinkHull(const std::vector<Eigen::Vector3d>& vertices, double margin_m) {
  ShrunkHull result;
  double applied_m = 0;
  const Hull shrunk = ComputeHull(vertices, margin_m, &applied_m);
  if (shrunk.vertices.size() >= 4) {
    result.vertices = ComputeHull(SimplifyHull(shrunk.vertices, kShrunkHullToleranceM,
                                               std::max<int>(8, static_cast<int>(vertices.size()))))
                          .vertices;
    result.margin_m = applied_m;
  }
  if (result.vertices.size() < 4) {
    result.vertices = vertices;
    result.margin_m = 0;
  }
  result.margin_m = std::max(result.margin_m, kMinHullMarginM);
  return result;
}

// Cuts are global within a piece, so a cut made for one feature (a mug's handle) also slices
// the rest; splitting into more pieces than wanted and then merging touching pieces whose
// joint hull adds little undoes those needless cuts.
constexpr int kSplitBudgetFactor = 3;

struct MergeCandidate {
  double added_m3;
  std::vector<Eigen::Vector3d> points;
  double hull_volume;
};

bool Touch(const Eigen::AlignedBox3d& a, const Eigen::AlignedBox3d& b) {
  constexpr double kEps = 1e-9;
  return (a.min().array() <= b.max().array() + kEps).all() &&
         (b.min().array() <= a.max().array() + kEps).all();
}

MergeCandidate TryMerge(const Piece& a, const Piece& b) {
  MergeCandidate m;
  m.points = PiecePoints(a);
  const std::vector<Eigen::Vector3d> pb = PiecePoints(b);
  m.points.insert(m.points.end(), pb.begin(), pb.end());
  m.hull_volume = HullVolume(m.points);
  m.added_m3 = m.hull_volume - a.hull_volume - b.hull_volume;
  return m;
}

// Merges the touching pair that adds the least hull volume while that is below max_added_m3
// or there are more than max_pieces pieces.
void MergePieces(int max_pieces, double max_added_m3, std::vector<Piece>* pieces) {
  const double inf = std::numeric_limits<double>::infinity();
  std::map<std::pair<int, int>, double> added;  // by piece ids, lower first
  std::vector<int> ids(pieces->size());
  for (std::size_t i = 0; i < pieces->size(); ++i) ids[i] = static_cast<int>(i);
  int next_id = static_cast<int>(pieces->size());
  const auto key = [](int a, int b) { return std::make_pair(std::min(a, b), std::max(a, b)); };
  for (std::size_t i = 0; i < pieces->size(); ++i)
    for (std::size_t j = i + 1; j < pieces->size(); ++j)
      if (Touch((*pieces)[i].box, (*pieces)[j].box))
        added[key(ids[i], ids[j])] = TryMerge((*pieces)[i], (*pieces)[j]).added_m3;
  while (pieces->size() > 1) {
    double best = inf;
    std::pair<int, int> best_pair{-1, -1};
    for (const auto& [pair, volume] : added)
      if (volume < best) {
        best = volume;
        best_pair = pair;
      }
    if (best_pair.first < 0) break;
    if (best >= max_added_m3 && static_cast<int>(pieces->size()) <= max_pieces) break;
    const int ia = static_cast<int>(std::find(ids.begin(), ids.end(), best_pair.first) - ids.begin());
    const int ib = static_cast<int>(std::find(ids.begin(), ids.end(), best_pair.second) - ids.begin());
    MergeCandidate merged = TryMerge((*pieces)[ia], (*pieces)[ib]);
    Piece piece;
    piece.vertices = std::move(merged.points);
    piece.box = (*pieces)[ia].box.merged((*pieces)[ib].box);
    piece.hull_volume = merged.hull_volume;
    piece.solid_volume = (*pieces)[ia].solid_volume + (*pieces)[ib].solid_volume;
    // Keep only the hull's vertices: merged pieces are never cut again.
    piece.vertices = ComputeHull(piece.vertices).vertices;
    for (auto it = added.begin(); it != added.end();) {
      const bool stale = it->first.first == best_pair.first || it->first.second == best_pair.first ||
                         it->first.first == best_pair.second || it->first.second == best_pair.second;
      it = stale ? added.erase(it) : std::next(it);
    }
    const int hi = std::max(ia, ib), lo = std::min(ia, ib);
    pieces->erase(pieces->begin() + hi);
    ids.erase(ids.begin() + hi);
    (*pieces)[lo] = std::move(piece);
    ids[lo] = next_id++;
    for (std::size_t j = 0; j < pieces->size(); ++j)
      if (static_cast<int>(j) != lo && Touch((*pieces)[lo].box, (*pieces)[j].box))
        added[key(ids[lo], ids[j])] = TryMerge((*pieces)[lo], (*pieces)[j]).added_m3;
  }
}

}  // namespace

void ConvexDecompositionOptions::Check() const {
  CheckPositive("convex_excess_fraction", convex_excess_fraction);
  CheckPositive("max_excess_fraction", max_excess_fraction);
  if (max_hulls < 1) ThrowField("max_hulls", "must be at least 1");
  if (planes_per_axis < 1) ThrowField("planes_per_axis", "must be at least 1");
  CheckPositive("min_piece_extent_m", min_piece_extent_m);
  CheckPositive("simplify_tolerance_m", simplify_tolerance_m);
  if (max_hull_vertices < 8) ThrowField("max_hull_vertices", "must be at least 8");
  if (volume_grid_columns < 8 || volume_grid_columns > 4096)
    ThrowField("volume_grid_columns", "must be in 8..4096");
  if (!(collision_margin_m >= 0) || collision_margin_m > 0.02)
    ThrowField("collision_margin_m", "must be in 0..0.02");
}

CollisionModel ComputeCollisionModel(const Mesh& mesh, const ConvexDecompositionOptions& options) {
  options.Check();
  if (mesh.triangles.empty() || mesh.positions_m.empty())
    throw InputError(mesh.source_path, "mesh has no triangles for a collision shape");
  mesh.CheckConsistent();
  // Weld the split vertices (UV seams, creases) so that the surface is one closed piece.
  PieceBuilder builder;
  std::vector<int> welded(mesh.positions_m.size());
  for (std::size_t i = 0; i < mesh.positions_m.size(); ++i)
    welded[i] = builder.Add(mesh.positions_m[i].cast<double>());
  Piece root = builder.Take();
  for (const auto& t : mesh.triangles) {
    const std::array<int, 3> w{welded[t[0]], welded[t[1]], welded[t[2]]};
    if (w[0] != w[1] && w[1] != w[2] && w[0] != w[2]) root.triangles.push_back(w);
  }
  root.box.setEmpty();
  for (const auto& v : root.vertices) root.box.extend(v);
  const SolidColumns columns(root.vertices, root.triangles, options.volume_grid_columns);
  root.hull_volume = HullVolume(root.vertices);
  // The sampled solid can exceed a thin hull slightly; clamp so the excess is never negative.
  root.solid_volume = std::min(columns.VolumeInBox(root.box), root.hull_volume);

  CollisionModel model;
  model.solid_volume_m3 = root.solid_volume;
  const double tolerance_m3 =
      options.max_excess_fraction * std::max(root.solid_volume, 1e-3 * root.hull_volume);
  const bool convex = root.hull_volume - root.solid_volume <
                      options.convex_excess_fraction * root.solid_volume;
  std::vector<Piece> pieces;
  pieces.push_back(std::move(root));
  if (convex) pieces.front().final = true;
  std::vector<Eigen::Vector3d> below, above;
  while (true) {
    // The unfinished piece whose hull wastes the most volume.
    int worst = -1;
    double worst_excess = tolerance_m3;
    for (std::size_t k = 0; k < pieces.size(); ++k) {
      const double excess = pieces[k].hull_volume - pieces[k].solid_volume;
      if (!pieces[k].final && excess > worst_excess) {
        worst = static_cast<int>(k);
        worst_excess = excess;
      }
    }
    if (worst < 0 || static_cast<int>(pieces.size()) >= kSplitBudgetFactor * options.max_hulls)
      break;
    const Piece& piece = pieces[worst];
    const Eigen::Vector3d size = piece.box.sizes();
    const double longest = size.maxCoeff();
    // Cut where the two hulls lose the most volume; among equals (a tube cut anywhere loses
    // nothing at first) prefer the middle of the longest side.
    int best_axis = -1;
    double best_c = 0, best_score = std::numeric_limits<double>::infinity();
    for (int axis = 0; axis < 3; ++axis) {
      if (size[axis] < 2 * options.min_piece_extent_m) continue;
      for (int k = 1; k <= options.planes_per_axis; ++k) {
        const double f = static_cast<double>(k) / (options.planes_per_axis + 1);
        const double c = piece.box.min()[axis] + f * size[axis];
        CutPoints(piece, columns, axis, c, &below, &above);
        const double volume = HullVolume(below) + HullVolume(above);
        const double score = volume + 1e-3 * piece.hull_volume *
                                          (std::abs(f - 0.5) + (1 - size[axis] / longest));
        if (score < best_score) {
          best_score = score;
          best_axis = axis;
          best_c = c;
        }
      }
    }
    if (best_axis < 0) {
      pieces[worst].final = true;
      continue;
    }
    auto [lo, hi] = CutPiece(piece, columns, best_axis, best_c);
    Piece parent = std::move(pieces[worst]);
    pieces.erase(pieces.begin() + worst);
    for (Piece* child : {&lo, &hi}) {
      child->hull_volume = HullVolume(PiecePoints(*child));
      if (child->hull_volume <= 0) continue;  // a sliver without volume
      child->solid_volume = std::min(columns.VolumeInBox(child->box), child->hull_volume);
      pieces.push_back(std::move(*child));
    }
  }
  MergePieces(options.max_hulls, 0.25 * tolerance_m3, &pieces);
  for (const Piece& piece : pieces) {
    const Hull full = ComputeHull(PiecePoints(piece));
    if (full.vertices.size() < 4) continue;
    const Hull hull = ComputeHull(
        SimplifyHull(full.vertices, options.simplify_tolerance_m, options.max_hull_vertices));
    if (hull.vertices.size() < 4) continue;
    model.hull_vertices_m.push_back(hull.vertices);
    model.hull_volume_m3 += HullMoments(hull).volume;
    ShrunkHull shrunk = ShrinkHull(hull.vertices, options.collision_margin_m);
    model.shrunk_hull_vertices_m.push_back(std::move(shrunk.vertices));
    model.hull_margins_m.push_back(shrunk.margin_m);
  }
  POSEBENCH_CHECK(!model.hull_vertices_m.empty()) << "no hull for the mesh";
  return model;
}

bool CollisionModelContains(const CollisionModel& model, const Eigen::Vector3d& x_in_object) {
  for (const auto& vertices : model.hull_vertices_m) {
    const Hull hull = ComputeHull(vertices);
    bool inside = !hull.faces.empty();
    for (const auto& face : hull.faces) {
      const Eigen::Vector3d& a = hull.vertices[face[0]];
      Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // Newell's normal, outward
      for (std::size_t k = 0; k < face.size(); ++k) {
        const Eigen::Vector3d& p = hull.vertices[face[k]];
        const Eigen::Vector3d& q = hull.vertices[face[(k + 1) % face.size()]];
        normal += (p - a).cross(q - a);
      }
      if (normal.dot(x_in_object - a) > 0) {
        inside = false;
        break;
      }
    }
    if (inside) return true;
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Support

void Support::Check() const {
  if (!(table_size_m.x() > 0) || !(table_size_m.y() > 0))
    ThrowField("table_size_m", "must be positive");
  if (kind != Kind::kTable) {
    if (!(bin_inner_size_m.minCoeff() > 0)) ThrowField("bin_inner_size_m", "must be positive");
    CheckPositive("wall_thickness_m", wall_thickness_m);
  }
}

double SupportSurfaceHeightM(const Support& support) {
  return support.kind == Support::Kind::kTable ? 0.0 : support.world_from_bin.translation().z();
}

namespace {

struct SupportBox {
  Pose world_from_box;             // box center
  Eigen::Vector3d half_extents_m;  // along the box axes
};

std::vector<SupportBox> SupportBoxes(const Support& support) {
  std::vector<SupportBox> boxes;
  if (support.kind != Support::Kind::kBin) {
    boxes.push_back({Pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 0, -kTableThicknessM / 2)),
                     Eigen::Vector3d(support.table_size_m.x() / 2, support.table_size_m.y() / 2,
                                     kTableThicknessM / 2)});
  }
  if (support.kind != Support::Kind::kTable) {
    const double x = support.bin_inner_size_m.x(), y = support.bin_inner_size_m.y();
    const double h = support.bin_inner_size_m.z(), t = support.wall_thickness_m;
    const auto add = [&](const Eigen::Vector3d& center_in_bin, const Eigen::Vector3d& half) {
      boxes.push_back(
          {support.world_from_bin * Pose(Eigen::Quaterniond::Identity(), center_in_bin), half});
    };
    add(Eigen::Vector3d(0, 0, -t / 2), Eigen::Vector3d(x / 2 + t, y / 2 + t, t / 2));  // floor
    for (const double s : {-1.0, 1.0}) {
      add(Eigen::Vector3d(s * (x / 2 + t / 2), 0, h / 2), Eigen::Vector3d(t / 2, y / 2 + t, h / 2));
      add(Eigen::Vector3d(0, s * (y / 2 + t / 2), h / 2), Eigen::Vector3d(x / 2, t / 2, h / 2));
    }
  }
  return boxes;
}

}  // namespace

Mesh MakeSupportMesh(const Support& support, int texture_size_px, double uv_period_m) {
  support.Check();
  if (texture_size_px < 8 || texture_size_px > 8192)
    ThrowField("texture_size_px", "must be in 8..8192");
  CheckPositive("uv_period_m", uv_period_m);
  Mesh mesh;
  mesh.format = "procedural";
  Material material;
  material.name = "support_wood";
  material.base_color_bgr = MakeWoodTexture(texture_size_px);
  material.texture_source = "embedded";
  mesh.materials.push_back(material);
  for (const SupportBox& box : SupportBoxes(support)) {
    const Eigen::Matrix3d r = box.world_from_box.RotationMatrix();
    for (int axis = 0; axis < 3; ++axis) {
      for (const double s : {-1.0, 1.0}) {
        // Face with outward normal s * e_axis; (u, v) axes chosen so that u x v = normal.
        const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
        const std::uint32_t base = static_cast<std::uint32_t>(mesh.positions_m.size());
        const double corners[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
        for (const auto& corner : corners) {
          Eigen::Vector3d p_in_box = Eigen::Vector3d::Zero();
          p_in_box[axis] = s * box.half_extents_m[axis];
          p_in_box[ua] = corner[0] * box.half_extents_m[ua];
          p_in_box[va] = corner[1] * box.half_extents_m[va];
          const Eigen::Vector3d p = box.world_from_box * p_in_box;
          Eigen::Vector3d n_in_box = Eigen::Vector3d::Zero();
          n_in_box[axis] = s;
          mesh.positions_m.push_back(p.cast<float>());
          mesh.normals.push_back((r * n_in_box).cast<float>());
          // Texture in meters over the face, so wood scale is the same on every box.
          mesh.uvs.emplace_back(static_cast<float>(p_in_box[ua] / uv_period_m),
                                static_cast<float>(p_in_box[va] / uv_period_m));
        }
        if (s > 0) {
          mesh.triangles.push_back({base, base + 1, base + 2});
          mesh.triangles.push_back({base, base + 2, base + 3});
        } else {
          mesh.triangles.push_back({base, base + 2, base + 1});
          mesh.triangles.push_back({base, base + 3, base + 2});
        }
        mesh.triangle_materials.insert(mesh.triangle_materials.end(), 2, 0);
      }
    }
  }
  mesh.CheckConsistent();
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// Options

void DropRegion::Check() const {
  if (xy_m.isEmpty() || !xy_m.min().allFinite() || !xy_m.max().allFinite())
    ThrowField("xy_m", "must be a non-empty box");
  if (!(min_height_m >= 0) || !std::isfinite(min_height_m))
    ThrowField("min_height_m", "must be >= 0");
  if (!(max_height_m >= min_height_m) || !std::isfinite(max_height_m))
    ThrowField("max_height_m", "must be >= min_height_m");
  if (one_after_another) CheckPositive("drop_interval_s", drop_interval_s);
}

void SettleOptions::Check() const {
  CheckPositive("time_step_s", time_step_s);
  if (time_step_s > 0.05) ThrowField("time_step_s", "must be at most 0.05 s");
  CheckPositive("rest_linear_speed_mps", rest_linear_speed_mps);
  CheckPositive("rest_angular_speed_radps", rest_angular_speed_radps);
  if (!(rest_duration_s >= 0) || !std::isfinite(rest_duration_s))
    ThrowField("rest_duration_s", "must be >= 0");
  CheckPositive("max_time_s", max_time_s);
  if (max_retries < 0) ThrowField("max_retries", "must be >= 0");
  if (!(confirm_time_s >= 0) || !std::isfinite(confirm_time_s))
    ThrowField("confirm_time_s", "must be >= 0");
  CheckPositive("confirm_max_translation_m", confirm_max_translation_m);
  CheckPositive("confirm_max_rotation_rad", confirm_max_rotation_rad);
}

// ---------------------------------------------------------------------------------------------
// The Bullet world

namespace {

btVector3 ToBt(const Eigen::Vector3d& v) {
  return btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()),
                   static_cast<btScalar>(v.z()));
}

btTransform ToBt(const Pose& pose) {
  const Eigen::Quaterniond& q = pose.rotation();
  return btTransform(btQuaternion(static_cast<btScalar>(q.x()), static_cast<btScalar>(q.y()),
                                  static_cast<btScalar>(q.z()), static_cast<btScalar>(q.w())),
                     ToBt(pose.translation()));
}

Pose FromBt(const btTransform& transform) {
  const btQuaternion q = transform.getRotation();
  const btVector3& t = transform.getOrigin();
  return Pose(Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()), Eigen::Vector3d(t.x(), t.y(), t.z()));
}

// A body type: shape in the principal frame of inertia, shared by objects with the same model.
struct BodyShape {
  std::vector<std::unique_ptr<btCollisionShape>> owned;  // the hulls (and compound), owned
  btCollisionShape* shape = nullptr;
  Pose object_from_body;
  Eigen::Vector3d inertia_per_kg = Eigen::Vector3d::Zero();  // principal moments / mass
  std::vector<Eigen::Vector3d> vertices_in_object;           // hull vertices, for AABBs
  double min_extent_m = 0;
};

std::unique_ptr<BodyShape> MakeBodyShape(const CollisionModel& model) {
  auto body = std::make_unique<BodyShape>();
  Moments total;
  std::vector<Hull> hulls;
  for (const auto& vertices : model.hull_vertices_m) {
    hulls.push_back(ComputeHull(vertices));
    const Moments m = HullMoments(hulls.back());
    total.volume += m.volume;
    total.first += m.first;
    total.second += m.second;
    body->vertices_in_object.insert(body->vertices_in_object.end(), vertices.begin(),
                                    vertices.end());
  }
  POSEBENCH_CHECK(total.volume > 0) << "collision model without volume";
  const Eigen::Vector3d com = total.first / total.volume;
  const Eigen::Matrix3d covariance = total.second / total.volume - com * com.transpose();
  const Eigen::Matrix3d inertia =
      covariance.trace() * Eigen::Matrix3d::Identity() - covariance;  // per unit mass
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(inertia);
  Eigen::Matrix3d axes = solver.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) = -axes.col(2);
  body->object_from_body = Pose(axes, com);
  body->inertia_per_kg = solver.eigenvalues().cwiseMax(1e-9);
  const Pose body_from_object = body->object_from_body.Inverse();

  Eigen::AlignedBox3d box;
  for (const auto& v : body->vertices_in_object) box.extend(v);
  body->min_extent_m = box.sizes().minCoeff();

  auto compound = std::make_unique<btCompoundShape>(/*enableDynamicAabbTree=*/true,
                                                    static_cast<int>(hulls.size()));
  // The shrunk hulls of the model, or of hull_vertices_m by the default margin (a hand-made model).
  std::vector<ShrunkHull> shrunk;
  const bool has_shrunk = model.shrunk_hull_vertices_m.size() == model.hull_vertices_m.size() &&
                          model.hull_margins_m.size() == model.hull_vertices_m.size();
  for (std::size_t h = 0; h < model.hull_vertices_m.size(); ++h) {
    shrunk.push_back(has_shrunk ? ShrunkHull{model.shrunk_hull_vertices_m[h], model.hull_margins_m[h]}
                                : ShrinkHull(model.hull_vertices_m[h],
                                             ConvexDecompositionOptions().collision_margin_m));
  }
  for (std::size_t h = 0; h < shrunk.size(); ++h) {
    auto hull_shape = std::make_unique<btConvexHullShape>();
    for (const auto& v : shrunk[h].vertices) hull_shape->addPoint(ToBt(body_from_object * v), false);
    hull_shape->recalcLocalAabb();
    hull_shape->setMargin(static_cast<btScalar>(shrunk[h].margin_m));
    hull_shape->initializePolyhedralFeatures();
    compound->addChildShape(btTransform::getIdentity(), hull_shape.get());
    body->owned.push_back(std::move(hull_shape));
  }
  if (hulls.size() == 1) {
    body->shape = body->owned.front().get();
  } else {
    body->shape = compound.get();
    body->owned.push_back(std::move(compound));
  }
  return body;
}

// Bullet puts a body to sleep once it has stayed below its sleeping speeds (our rest speeds)
// this long; its default is 2 s. The value is a process-wide Bullet global, so it is set once,
// before the first world, and never differs between worlds.
constexpr double kSleepAfterS = 0.5;

void SetBulletSleepTime() {
  static std::once_flag once;
  std::call_once(once, [] { gDeactivationTime = static_cast<btScalar>(kSleepAfterS); });
}

class World {
 public:
  explicit World(const SettleOptions& options)
      : dispatcher_(&configuration_),
        world_(&dispatcher_, &broadphase_, &solver_, &configuration_),
        options_(options) {
    SetBulletSleepTime();
    world_.setGravity(btVector3(0, 0, static_cast<btScalar>(-9.81)));
    solver_.setRandSeed(0);
    btContactSolverInfo& info = world_.getSolverInfo();
    // 20 iterations and two friction directions per contact: with Bullet's defaults (10, one
    // direction) leaning objects crept at a few mm/s and piles missed the rest test for seconds.
    info.m_numIterations = 20;
    info.m_solverMode |= SOLVER_USE_2_FRICTION_DIRECTIONS | SOLVER_ENABLE_FRICTION_DIRECTION_CACHING;
    info.m_splitImpulse = 1;
    // Push resting contacts apart without adding energy for any penetration beyond 0.5 mm.
    info.m_splitImpulsePenetrationThreshold = static_cast<btScalar>(-0.0005);
  }
  ~World() {
    for (int i = world_.getNumCollisionObjects() - 1; i >= 0; --i)
      world_.removeCollisionObject(world_.getCollisionObjectArray()[i]);
  }

  void AddSupport(const Support& support) {
    auto compound = std::make_unique<btCompoundShape>();
    for (const SupportBox& box : SupportBoxes(support)) {
      auto shape = std::make_unique<btBoxShape>(ToBt(box.half_extents_m));
      shape->setMargin(static_cast<btScalar>(kSupportMarginM));
      shape->initializePolyhedralFeatures();  // full contact manifolds against the table
      compound->addChildShape(ToBt(box.world_from_box), shape.get());
      support_shapes_.push_back(std::move(shape));
    }
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, compound.get());
    // Bullet multiplies the two frictions of a contact; square roots make that the geometric
    // mean, so an object of friction 0.6 on the table (0.6) gets 0.6, not 0.36.
    info.m_friction = static_cast<btScalar>(std::sqrt(kSupportFriction));
    info.m_restitution = 0.1f;
    info.m_rollingFriction = 0.002f;
    info.m_spinningFriction = 0.002f;
    support_body_ = std::make_unique<btRigidBody>(info);
    support_body_->setUserIndex(kSupportUserIndex);
    support_body_->setCollisionFlags(support_body_->getCollisionFlags() |
                                     btCollisionObject::CF_HAS_FRICTION_ANCHOR);
    support_shapes_.push_back(std::move(compound));
    world_.addRigidBody(support_body_.get());
  }

  // Adds object `index` (its body frame at world_from_body) and returns the body.
  btRigidBody* AddObject(int index, const PhysicsObject& object, const BodyShape& shape,
                         const Pose& world_from_body, bool never_sleep) {
    const btScalar mass = static_cast<btScalar>(object.mass_kg);
    btRigidBody::btRigidBodyConstructionInfo info(
        mass, nullptr, shape.shape, ToBt(Eigen::Vector3d(object.mass_kg * shape.inertia_per_kg)));
    info.m_startWorldTransform = ToBt(world_from_body);
    info.m_friction = static_cast<btScalar>(std::sqrt(object.friction));
    info.m_restitution = static_cast<btScalar>(object.restitution);
    // Rolling and spinning friction stop cans and bottles from rolling forever.
    info.m_rollingFriction = 0.002f;
    info.m_spinningFriction = 0.002f;
    info.m_linearDamping = 0.05f;
    info.m_angularDamping = 0.1f;
    info.m_linearSleepingThreshold = static_cast<btScalar>(options_.rest_linear_speed_mps);
    info.m_angularSleepingThreshold = static_cast<btScalar>(options_.rest_angular_speed_radps);
    auto body = std::make_unique<btRigidBody>(info);
    body->setUserIndex(index);
    // Continuous collision for fast small objects (falling into a mug's thin wall).
    body->setCcdMotionThreshold(static_cast<btScalar>(0.25 * shape.min_extent_m));
    body->setCcdSweptSphereRadius(static_cast<btScalar>(0.2 * shape.min_extent_m));
    // Friction anchors: a contact point inside the friction cone keeps its place instead of
    // being replaced by the newest one, so static friction holds. Without them leaning objects
    // in piles crept 1-2 mm per second for ever: the rest confirmation failed in 8 of 20
    // tabletop_clutter arrangements (seed 1), with them in none.
    body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_HAS_FRICTION_ANCHOR);
    if (never_sleep) body->setActivationState(DISABLE_DEACTIVATION);
    world_.addRigidBody(body.get());
    bodies_.push_back(std::move(body));
    return bodies_.back().get();
  }

  void Step() { world_.stepSimulation(static_cast<btScalar>(options_.time_step_s), 1,
                                      static_cast<btScalar>(options_.time_step_s)); }

  // Deepest contact among current overlaps (runs collision detection on the current poses).
  double MaxPenetrationM(bool include_support) {
    world_.performDiscreteCollisionDetection();
    double deepest = 0;
    for (int m = 0; m < dispatcher_.getNumManifolds(); ++m) {
      const btPersistentManifold* manifold = dispatcher_.getManifoldByIndexInternal(m);
      const bool support_pair = manifold->getBody0()->getUserIndex() == kSupportUserIndex ||
                                manifold->getBody1()->getUserIndex() == kSupportUserIndex;
      if (support_pair && !include_support) continue;
      for (int c = 0; c < manifold->getNumContacts(); ++c)
        deepest = std::max(deepest, -static_cast<double>(manifold->getContactPoint(c).getDistance()));
    }
    return deepest;
  }

  const std::vector<std::unique_ptr<btRigidBody>>& bodies() const { return bodies_; }

 private:
  btDefaultCollisionConfiguration configuration_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_;
  SettleOptions options_;
  std::vector<std::unique_ptr<btCollisionShape>> support_shapes_;
  std::unique_ptr<btRigidBody> support_body_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
};

// Body shapes of the objects, one per distinct collision model (or mesh) in the list.
struct PreparedObjects {
  std::vector<std::unique_ptr<BodyShape>> shapes;
  std::vector<const BodyShape*> of_object;
};

PreparedObjects Prepare(const std::vector<PhysicsObject>& objects) {
  PreparedObjects prepared;
  std::map<const void*, const BodyShape*> by_source;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const PhysicsObject& object = objects[i];
    POSEBENCH_CHECK(object.mesh || object.collision) << "object " << i << " has no mesh";
    POSEBENCH_CHECK(object.mass_kg > 0) << "object " << i << " mass_kg " << object.mass_kg;
    const void* source = object.collision ? static_cast<const void*>(object.collision.get())
                                          : static_cast<const void*>(object.mesh.get());
    auto it = by_source.find(source);
    if (it == by_source.end()) {
      const CollisionModel model =
          object.collision ? *object.collision : ComputeCollisionModel(*object.mesh);
      prepared.shapes.push_back(MakeBodyShape(model));
      it = by_source.emplace(source, prepared.shapes.back().get()).first;
    }
    prepared.of_object.push_back(it->second);
  }
  return prepared;
}

Eigen::AlignedBox3d WorldBox(const BodyShape& shape, const Pose& world_from_object) {
  Eigen::AlignedBox3d box;
  for (const auto& v : shape.vertices_in_object) box.extend(world_from_object * v);
  return box;
}

Eigen::AlignedBox3d BodyAabb(const btRigidBody& body) {
  btVector3 lo, hi;
  body.getAabb(lo, hi);
  return Eigen::AlignedBox3d(Eigen::Vector3d(lo.x(), lo.y(), lo.z()),
                             Eigen::Vector3d(hi.x(), hi.y(), hi.z()));
}

std::vector<Pose> ObjectPoses(const World& world, const PreparedObjects& prepared) {
  std::vector<Pose> poses;
  for (std::size_t i = 0; i < world.bodies().size(); ++i)
    poses.push_back(FromBt(world.bodies()[i]->getWorldTransform()) *
                    prepared.of_object[i]->object_from_body.Inverse());
  return poses;
}

// Adds every object at world_from_object (object frames) to a world holding only the support.
void AddObjectsAt(World& world, const std::vector<PhysicsObject>& objects,
                  const PreparedObjects& prepared, const std::vector<Pose>& world_from_object,
                  bool never_sleep) {
  for (std::size_t i = 0; i < objects.size(); ++i)
    world.AddObject(static_cast<int>(i), objects[i], *prepared.of_object[i],
                    world_from_object[i] * prepared.of_object[i]->object_from_body, never_sleep);
}

// Speeds for the rest test are pose changes over this interval, seconds.
constexpr double kRestSampleS = 0.05;

// Places drawn for a dropped object before it is raised above the obstacles instead.
constexpr int kFreePlaceDraws = 300;

// A drop pose for object i: random (or given) orientation and position, raised until its box
// is clear of every body already in the world and of the support's walls.
Pose DropPose(const PhysicsObject& object, const BodyShape& shape, const Support& support,
              const DropRegion& region, const World& world, std::mt19937_64& rng) {
  std::vector<Eigen::AlignedBox3d> obstacles;
  for (const auto& body : world.bodies()) obstacles.push_back(BodyAabb(*body));
  for (const SupportBox& box : SupportBoxes(support)) {
    Eigen::AlignedBox3d b;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner((k & 1 ? 1 : -1) * box.half_extents_m.x(),
                                   (k & 2 ? 1 : -1) * box.half_extents_m.y(),
                                   (k & 4 ? 1 : -1) * box.half_extents_m.z());
      b.extend(box.world_from_box * corner);
    }
    obstacles.push_back(b);
  }
  constexpr double kClearanceM = 0.002;
  const auto padded_box = [&](const Pose& world_from_object) {
    Eigen::AlignedBox3d mine = WorldBox(shape, world_from_object);
    mine.min().array() -= kClearanceM;
    mine.max().array() += kClearanceM;
    return mine;
  };
  const auto clear = [&](const Pose& world_from_object) {
    const Eigen::AlignedBox3d mine = padded_box(world_from_object);
    for (const auto& other : obstacles)
      if (mine.intersects(other)) return false;
    return true;
  };

  Pose world_from_object;
  if (object.world_from_object_initial) {
    world_from_object = *object.world_from_object_initial;
  } else {
    const Eigen::Quaterniond rotation =
        region.random_orientation
            ? RandomRotation(rng)
            : Eigen::Quaterniond(Eigen::AngleAxisd(UniformIn(rng, 0, 2 * kPi), Eigen::Vector3d::UnitZ()));
    const double height = UniformIn(rng, region.min_height_m, region.max_height_m);
    const Pose rotated(rotation, Eigen::Vector3d::Zero());
    const double z = SupportSurfaceHeightM(support) + height - WorldBox(shape, rotated).min().z();
    // A free place in the region at the drawn height first: raising the object above whatever
    // is in the way (the last resort) builds towers, or drops it from high above objects that
    // are still falling, and such drops scatter the pile off the table.
    for (int k = 0; k < kFreePlaceDraws; ++k) {
      const double x = UniformIn(rng, region.xy_m.min().x(), region.xy_m.max().x());
      const double y = UniformIn(rng, region.xy_m.min().y(), region.xy_m.max().y());
      world_from_object = Pose(rotation, Eigen::Vector3d(x, y, z));
      if (clear(world_from_object)) break;
    }
  }
  for (int pass = 0; pass < 1000; ++pass) {
    const Eigen::AlignedBox3d mine = padded_box(world_from_object);
    double raise = 0;
    for (const auto& other : obstacles)
      if (mine.intersects(other)) raise = std::max(raise, other.max().z() - mine.min().z());
    if (raise <= 0) break;
    world_from_object = Pose(world_from_object.rotation(),
                             world_from_object.translation() + Eigen::Vector3d(0, 0, raise + 1e-4));
  }
  return world_from_object;
}

struct Attempt {
  std::vector<Pose> poses;
  std::string failure;  // why it was given up; empty when settled
  double simulated_time_s = 0;
  std::int64_t steps = 0;
  double max_penetration_m = 0;
  bool settled = false;
  double confirm_max_translation_m = 0;
  double confirm_max_rotation_rad = 0;
  int failed_confirmations = 0;
};

// The largest motion of any of the first before.size() entries between two sets of poses, and
// the entry farthest beyond the limits (score = max(translation / limit, rotation / limit)).
struct Motion {
  double max_translation_m = 0;
  double max_rotation_rad = 0;
  int worst_object = -1;  // -1 when nothing moved at all
  double worst_score = 0;
  double worst_translation_m = 0, worst_rotation_rad = 0;  // of worst_object
};

Motion LargestMotion(const std::vector<Pose>& before, const std::vector<Pose>& after,
                     double translation_limit_m, double rotation_limit_rad) {
  Motion motion;
  for (std::size_t i = 0; i < before.size(); ++i) {
    const double t = before[i].TranslationDistanceTo(after[i]);
    const double r = before[i].RotationAngleTo(after[i]);
    motion.max_translation_m = std::max(motion.max_translation_m, t);
    motion.max_rotation_rad = std::max(motion.max_rotation_rad, r);
    const double score = std::max(t / translation_limit_m, r / rotation_limit_rad);
    if (score > motion.worst_score) {
      motion.worst_score = score;
      motion.worst_object = static_cast<int>(i);
      motion.worst_translation_m = t;
      motion.worst_rotation_rad = r;
    }
  }
  return motion;
}

// world_from_body of every body, in double (see the rest test).
std::vector<Pose> BodyPoses(const World& world) {
  std::vector<Pose> poses;
  for (const auto& body : world.bodies()) poses.push_back(FromBt(body->getWorldTransform()));
  return poses;
}

// Deepest contact (m, >= 0) at these object poses, from collision detection in a new world (so
// that measuring leaves the world being simulated untouched).
double PenetrationAt(const std::vector<PhysicsObject>& objects, const PreparedObjects& prepared,
                     const Support& support, const std::vector<Pose>& world_from_object,
                     const SettleOptions& options, bool include_support) {
  World world(options);
  world.AddSupport(support);
  AddObjectsAt(world, objects, prepared, world_from_object, /*never_sleep=*/false);
  return world.MaxPenetrationM(include_support);
}

Attempt RunAttempt(const std::vector<PhysicsObject>& objects, const PreparedObjects& prepared,
                   const Support& support, const DropRegion& region, const SettleOptions& options,
                   std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  World world(options);
  world.AddSupport(support);
  const int n = static_cast<int>(objects.size());
  const std::int64_t interval_steps =
      region.one_after_another
          ? std::max<std::int64_t>(1, std::llround(region.drop_interval_s / options.time_step_s))
          : 0;
  const std::int64_t max_steps = std::llround(options.max_time_s / options.time_step_s);
  const std::int64_t confirm_steps = std::llround(options.confirm_time_s / options.time_step_s);
  const double surface_z = SupportSurfaceHeightM(support);
  Attempt attempt;
  int spawned = 0;
  int fell_off_object = -1;
  std::int64_t step = 0;
  const auto spawn = [&]() {
    const BodyShape& shape = *prepared.of_object[spawned];
    const Pose world_from_object =
        DropPose(objects[spawned], shape, support, region, world, rng);
    world.AddObject(spawned, objects[spawned], shape, world_from_object * shape.object_from_body,
                    /*never_sleep=*/false);
    ++spawned;
  };
  // Speeds are measured as pose change over each sample interval, not from Bullet's velocities:
  // those spike for single steps in resting piles while nothing moves.
  const std::int64_t sample_steps =
      std::max<std::int64_t>(1, std::llround(kRestSampleS / options.time_step_s));
  const double sample_s = static_cast<double>(sample_steps) * options.time_step_s;
  // Poses in double: Bullet's float quaternions give angles between close rotations (acos of a
  // dot near 1) only to ~7e-4 rad, which is 0.014 rad/s over a sample.
  std::vector<Pose> sampled;  // world_from_body of every body at the last sample
  double rest_s = 0;
  // The body farthest above the rest speeds at the last sample, for the report of a timeout.
  int worst_body = -1;
  double worst_linear_mps = 0, worst_angular_radps = 0;
  // The confirmation under way (confirm_end_step > 0) and the object poses at its start; the
  // motion of the last one that failed, for the report of a timeout.
  std::int64_t confirm_end_step = 0;
  std::vector<Pose> confirm_start_poses;
  Motion failed_motion;
  for (; step < max_steps; ++step) {
    while (spawned < n && (interval_steps == 0 || step >= spawned * interval_steps)) spawn();
    world.Step();
    for (const auto& body : world.bodies())
      if (body->getWorldTransform().getOrigin().z() < surface_z - kFellOffDepthM)
        fell_off_object = body->getUserIndex();
    if (fell_off_object >= 0) break;
    if (confirm_end_step > 0) {
      if (step + 1 < confirm_end_step) continue;
      const Motion motion =
          LargestMotion(confirm_start_poses, ObjectPoses(world, prepared),
                        options.confirm_max_translation_m, options.confirm_max_rotation_rad);
      if (motion.max_translation_m <= options.confirm_max_translation_m &&
          motion.max_rotation_rad <= options.confirm_max_rotation_rad) {
        attempt.settled = true;
        attempt.confirm_max_translation_m = motion.max_translation_m;
        attempt.confirm_max_rotation_rad = motion.max_rotation_rad;
        ++step;
        break;
      }
      // Still moving (creeping, or a pile tipping over slowly): back to the rest test, with
      // sleeping allowed again.
      failed_motion = motion;
      ++attempt.failed_confirmations;
      confirm_end_step = 0;
      for (const auto& body : world.bodies()) body->forceActivationState(ACTIVE_TAG);
      rest_s = 0;
      sampled.clear();
      continue;
    }
    if ((step + 1) % sample_steps != 0) continue;
    std::vector<Pose> now = BodyPoses(world);
    // Speed limits as motion over the sample; bodies added since the last sample are moving.
    const Motion motion =
        LargestMotion(sampled, now, options.rest_linear_speed_mps * sample_s,
                      options.rest_angular_speed_radps * sample_s);
    const bool all_rest = sampled.size() == now.size() && motion.worst_score < 1;
    worst_body = motion.worst_object;
    worst_linear_mps = motion.worst_translation_m / sample_s;
    worst_angular_radps = motion.worst_rotation_rad / sample_s;
    sampled = std::move(now);
    rest_s = all_rest ? rest_s + sample_s : 0;
    if (spawned == n && rest_s >= options.rest_duration_s - 1e-9) {
      if (confirm_steps == 0) {
        attempt.settled = true;
        ++step;
        break;
      }
      confirm_start_poses = ObjectPoses(world, prepared);
      confirm_end_step = step + 1 + confirm_steps;
      // Sleeping bodies would pass any confirmation.
      for (const auto& body : world.bodies()) body->forceActivationState(DISABLE_DEACTIVATION);
    }
  }
  attempt.steps = step;
  attempt.simulated_time_s = static_cast<double>(step) * options.time_step_s;
  if (!attempt.settled) {
    std::ostringstream why;
    why << "seed " << seed << ": ";
    if (fell_off_object >= 0) {
      why << "object " << fell_off_object << " fell off the support after "
          << attempt.simulated_time_s << " s";
    } else {
      why << "not at rest after " << attempt.simulated_time_s << " s";
      if (confirm_end_step == 0 && worst_body >= 0) {
        why << " (object " << worst_body << " at " << worst_linear_mps << " m/s, "
            << worst_angular_radps << " rad/s)";
      } else if (failed_motion.worst_object >= 0) {
        // Timed out during a confirmation, or in a rest test after a failed one.
        why << " (object " << failed_motion.worst_object << " moved "
            << failed_motion.max_translation_m * 1000 << " mm, "
            << failed_motion.max_rotation_rad * 180 / kPi << " deg in the last "
            << options.confirm_time_s << " s confirmation)";
      }
    }
    attempt.failure = why.str();
  }
  while (spawned < n) spawn();  // a timed-out attempt still returns a pose for every object
  attempt.poses = attempt.settled && confirm_steps > 0 ? std::move(confirm_start_poses)
                                                       : ObjectPoses(world, prepared);
  attempt.max_penetration_m =
      PenetrationAt(objects, prepared, support, attempt.poses, options, /*include_support=*/false);
  return attempt;
}

void CheckPoses(const std::vector<PhysicsObject>& objects, const std::vector<Pose>& poses) {
  POSEBENCH_CHECK(objects.size() == poses.size())
      << objects.size() << " objects but " << poses.size() << " poses";
}

}  // namespace

SettleResult SettleObjects(const std::vector<PhysicsObject>& objects, const Support& support,
                           const DropRegion& region, const SettleOptions& options,
                           std::uint64_t seed) {
  options.Check();
  support.Check();
  region.Check();
  const PreparedObjects prepared = Prepare(objects);
  SettleResult result;
  for (int attempt_index = 0; attempt_index <= options.max_retries; ++attempt_index) {
    const std::uint64_t attempt_seed = seed + static_cast<std::uint64_t>(attempt_index);
    Attempt attempt = RunAttempt(objects, prepared, support, region, options, attempt_seed);
    result.world_from_object = std::move(attempt.poses);
    result.retries = attempt_index;
    result.seed_used = attempt_seed;
    result.simulated_time_s = attempt.simulated_time_s;
    result.steps = attempt.steps;
    result.max_penetration_m = attempt.max_penetration_m;
    result.settled = attempt.settled;
    result.confirm_max_translation_m = attempt.confirm_max_translation_m;
    result.confirm_max_rotation_rad = attempt.confirm_max_rotation_rad;
    result.failed_confirmations = attempt.failed_confirmations;
    if (attempt.settled) break;
    result.failed_attempts.push_back(attempt.failure);
  }
  return result;
}

double MaxPenetrationM(const std::vector<PhysicsObject>& objects, const Support& support,
                       const std::vector<Pose>& world_from_object, const SettleOptions& options,
                       bool include_support) {
  options.Check();
  support.Check();
  CheckPoses(objects, world_from_object);
  return PenetrationAt(objects, Prepare(objects), support, world_from_object, options,
                       include_support);
}

std::vector<Pose> SimulateFurther(const std::vector<PhysicsObject>& objects,
                                  const Support& support,
                                  const std::vector<Pose>& world_from_object, double duration_s,
                                  const SettleOptions& options) {
  options.Check();
  support.Check();
  CheckPoses(objects, world_from_object);
  if (!(duration_s >= 0)) ThrowField("duration_s", "must be >= 0");
  const PreparedObjects prepared = Prepare(objects);
  World world(options);
  world.AddSupport(support);
  AddObjectsAt(world, objects, prepared, world_from_object, /*never_sleep=*/true);
  const std::int64_t steps = std::llround(duration_s / options.time_step_s);
  for (std::int64_t s = 0; s < steps; ++s) world.Step();
  return ObjectPoses(world, prepared);
}

double SleepingWorldCpuSeconds(const std::vector<PhysicsObject>& objects, const Support& support,
                               const std::vector<Pose>& world_from_object, std::int64_t steps,
                               const SettleOptions& options) {
  options.Check();
  support.Check();
  CheckPoses(objects, world_from_object);
  const PreparedObjects prepared = Prepare(objects);
  World world(options);
  world.AddSupport(support);
  AddObjectsAt(world, objects, prepared, world_from_object, /*never_sleep=*/false);
  for (const auto& body : world.bodies()) body->forceActivationState(ISLAND_SLEEPING);
  const std::clock_t start = std::clock();
  for (std::int64_t s = 0; s < steps; ++s) world.Step();
  return static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
}

}  // namespace posebench::sim
