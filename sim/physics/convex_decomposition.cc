#include "sim/physics/convex_decomposition.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <unordered_map>
#include <utility>

#include <Eigen/Geometry>

#include "core/error.h"
#include "sim/physics/convex_decomposition_internal.h"
#include "sim/shapes/option_checks.h"

namespace posebench::sim {

namespace internal {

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
                  (o * o.transpose() + a * a.transpose() + b * b.transpose() + c * c.transpose() +
                   sum * sum.transpose());
    }
  }
  if (m.volume < 0) {  // faces wound the other way
    m.volume = -m.volume;
    m.first = -m.first;
    m.second = -m.second;
  }
  return m;
}

}  // namespace internal

namespace {

using internal::CheckPositive;
using internal::ComputeHull;
using internal::Hull;
using internal::HullMoments;
using internal::ShrinkHull;
using internal::ShrunkHull;
using internal::ThrowField;

// ---------------------------------------------------------------------------------------------
// Hull volumes (the hulls themselves come from Bullet's hull computer, in bullet_world.cc).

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
      const int i0 =
          std::max(0, static_cast<int>(std::floor((x_lo - box_.min().x()) / cell_m_ - kJitter)));
      const int i1 =
          std::min(nx_ - 1, static_cast<int>(std::floor((x_hi - box_.min().x()) / cell_m_)));
      const int j0 =
          std::max(0, static_cast<int>(std::floor((y_lo - box_.min().y()) / cell_m_ - kJitter)));
      const int j1 =
          std::min(ny_ - 1, static_cast<int>(std::floor((y_hi - box_.min().y()) / cell_m_)));
      for (int j = std::max(0, CellY(y_lo)); j <= std::min(ny_ - 1, CellY(y_hi)); ++j)
        for (int i = std::max(0, CellX(x_lo)); i <= std::min(nx_ - 1, CellX(x_hi)); ++i)
          cell_triangles_[static_cast<std::size_t>(j) * nx_ + i].push_back(static_cast<int>(ti));
      for (int j = j0; j <= j1; ++j) {
        for (int i = i0; i <= i1; ++i) {
          const double px = ColumnX(i), py = ColumnY(j);
          // Barycentric coordinates of the column in the triangle's xy projection.
          const double w1 =
              ((px - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (py - a.y())) / area2;
          const double w2 =
              ((b.x() - a.x()) * (py - a.y()) - (px - a.x()) * (b.y() - a.y())) / area2;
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
      const double w1 =
          ((p.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (p.y() - a.y())) / area2;
      const double w2 =
          ((b.x() - a.x()) * (p.y() - a.y()) - (p.x() - a.x()) * (b.y() - a.y())) / area2;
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
  for (const auto& v : piece.extras)
    (v[axis] < c ? halves.first : halves.second).extras.push_back(v);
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
    std::vector<std::pair<double, std::size_t>> farthest_of_face(planes.size(),
                                                                 {tolerance_m, vertices.size()});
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

}  // namespace

namespace internal {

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

}  // namespace internal

namespace {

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
    const int ia =
        static_cast<int>(std::find(ids.begin(), ids.end(), best_pair.first) - ids.begin());
    const int ib =
        static_cast<int>(std::find(ids.begin(), ids.end(), best_pair.second) - ids.begin());
    MergeCandidate merged = TryMerge((*pieces)[ia], (*pieces)[ib]);
    Piece piece;
    piece.vertices = std::move(merged.points);
    piece.box = (*pieces)[ia].box.merged((*pieces)[ib].box);
    piece.hull_volume = merged.hull_volume;
    piece.solid_volume = (*pieces)[ia].solid_volume + (*pieces)[ib].solid_volume;
    // Keep only the hull's vertices: merged pieces are never cut again.
    piece.vertices = ComputeHull(piece.vertices).vertices;
    for (auto it = added.begin(); it != added.end();) {
      const bool stale =
          it->first.first == best_pair.first || it->first.second == best_pair.first ||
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
  const bool convex =
      root.hull_volume - root.solid_volume < options.convex_excess_fraction * root.solid_volume;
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
        const double score =
            volume + 1e-3 * piece.hull_volume * (std::abs(f - 0.5) + (1 - size[axis] / longest));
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

}  // namespace posebench::sim
