#include "core/mesh.h"

#include <algorithm>
#include <numeric>
#include <queue>

#include "core/error.h"

namespace posebench {

Eigen::AlignedBox3f Mesh::BoundingBox() const {
  Eigen::AlignedBox3f box;
  for (const auto& p : positions_m) box.extend(p);
  return box;
}

double Mesh::DiameterM() const { return PointSetDiameter(positions_m); }

bool Mesh::IsTextured() const {
  if (uvs.empty()) return false;
  return std::any_of(materials.begin(), materials.end(),
                     [](const Material& m) { return !m.base_color_bgr.empty(); });
}

void Mesh::CheckConsistent() const {
  const size_t n = positions_m.size();
  POSEBENCH_CHECK(normals.size() == n) << normals.size() << " normals for " << n << " positions";
  POSEBENCH_CHECK(uvs.empty() || uvs.size() == n) << uvs.size() << " uvs for " << n << " positions";
  POSEBENCH_CHECK(vertex_colors.empty() || vertex_colors.size() == n)
      << vertex_colors.size() << " vertex colors for " << n << " positions";
  POSEBENCH_CHECK(triangle_materials.size() == triangles.size())
      << triangle_materials.size() << " triangle materials for " << triangles.size()
      << " triangles";
  POSEBENCH_CHECK(!materials.empty()) << "a mesh needs at least one material";
  for (const auto& t : triangles)
    for (std::uint32_t i : t) POSEBENCH_CHECK(i < n) << "triangle index " << i << " >= " << n;
  for (std::uint32_t m : triangle_materials)
    POSEBENCH_CHECK(m < materials.size()) << "material index " << m << " out of range";
}

void Mesh::ComputeVertexNormals() {
  normals.assign(positions_m.size(), Eigen::Vector3f::Zero());
  for (const auto& t : triangles) {
    const Eigen::Vector3f& a = positions_m[t[0]];
    // The cross product's length is twice the area: the sum is area weighted.
    const Eigen::Vector3f n = (positions_m[t[1]] - a).cross(positions_m[t[2]] - a);
    for (std::uint32_t i : t) normals[i] += n;
  }
  for (auto& n : normals) {
    const float length = n.norm();
    n = length > 0 ? Eigen::Vector3f(n / length) : Eigen::Vector3f::UnitZ();
  }
}

void Mesh::Transform(const Eigen::Affine3f& object_from_source) {
  for (auto& p : positions_m) p = object_from_source * p;
  // Normals transform with the inverse transpose; mirrored transforms also flip the winding.
  const Eigen::Matrix3f normal_matrix = object_from_source.linear().inverse().transpose();
  for (auto& n : normals) {
    n = normal_matrix * n;
    const float length = n.norm();
    if (length > 0) n /= length;
  }
  if (object_from_source.linear().determinant() < 0)
    for (auto& t : triangles) std::swap(t[1], t[2]);
}

namespace {

// A node of the diameter tree: a contiguous range of the permuted points and their box.
struct DiameterNode {
  Eigen::AlignedBox3f box;
  std::uint32_t begin, end;
  std::int32_t left = -1, right = -1;
};

constexpr std::uint32_t kLeafSize = 32;

std::int32_t BuildDiameterTree(std::vector<Eigen::Vector3f>& points, std::uint32_t begin,
                               std::uint32_t end, std::vector<DiameterNode>& nodes) {
  DiameterNode node;
  node.begin = begin;
  node.end = end;
  for (std::uint32_t i = begin; i < end; ++i) node.box.extend(points[i]);
  const auto index = static_cast<std::int32_t>(nodes.size());
  nodes.push_back(node);
  if (end - begin > kLeafSize) {
    int axis;
    node.box.sizes().maxCoeff(&axis);
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(
        points.begin() + begin, points.begin() + mid, points.begin() + end,
        [axis](const Eigen::Vector3f& a, const Eigen::Vector3f& b) { return a[axis] < b[axis]; });
    const std::int32_t left = BuildDiameterTree(points, begin, mid, nodes);
    const std::int32_t right = BuildDiameterTree(points, mid, end, nodes);
    nodes[index].left = left;
    nodes[index].right = right;
  }
  return index;
}

// Largest squared distance between any point of box a and any point of box b.
double MaxSquaredDistance(const Eigen::AlignedBox3f& a, const Eigen::AlignedBox3f& b) {
  double sum = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = std::max(std::abs(double(a.max()[k]) - b.min()[k]),
                              std::abs(double(b.max()[k]) - a.min()[k]));
    sum += d * d;
  }
  return sum;
}

}  // namespace

double PointSetDiameter(const std::vector<Eigen::Vector3f>& input) {
  if (input.size() < 2) return 0.0;
  std::vector<Eigen::Vector3f> points = input;
  std::vector<DiameterNode> nodes;
  nodes.reserve(2 * points.size() / kLeafSize + 2);
  BuildDiameterTree(points, 0, static_cast<std::uint32_t>(points.size()), nodes);

  // Lower bound from the farthest point of the farthest point of the first (a few rounds).
  double best_sq = 0;
  Eigen::Vector3f anchor = points[0];
  for (int round = 0; round < 3; ++round) {
    size_t far = 0;
    double far_sq = -1;
    for (size_t i = 0; i < points.size(); ++i) {
      const double d = (points[i] - anchor).cast<double>().squaredNorm();
      if (d > far_sq) far_sq = d, far = i;
    }
    best_sq = std::max(best_sq, far_sq);
    anchor = points[far];
  }

  // Best-first search over node pairs by their upper bound; stop when no pair can beat best.
  using Entry = std::tuple<double, std::int32_t, std::int32_t>;
  std::priority_queue<Entry> queue;
  queue.emplace(MaxSquaredDistance(nodes[0].box, nodes[0].box), 0, 0);
  while (!queue.empty()) {
    const auto [bound_sq, ia, ib] = queue.top();
    queue.pop();
    if (bound_sq <= best_sq) break;
    const DiameterNode& a = nodes[ia];
    const DiameterNode& b = nodes[ib];
    const bool a_leaf = a.left < 0, b_leaf = b.left < 0;
    if (a_leaf && b_leaf) {
      for (std::uint32_t i = a.begin; i < a.end; ++i)
        for (std::uint32_t j = (ia == ib ? i + 1 : b.begin); j < b.end; ++j)
          best_sq = std::max(best_sq, (points[i] - points[j]).cast<double>().squaredNorm());
      continue;
    }
    auto push = [&](std::int32_t x, std::int32_t y) {
      const double bound = MaxSquaredDistance(nodes[x].box, nodes[y].box);
      if (bound > best_sq) queue.emplace(bound, x, y);
    };
    if (ia == ib) {  // a node against itself: its two children against themselves and each other
      push(a.left, a.left);
      push(a.right, a.right);
      push(a.left, a.right);
    } else if (!a_leaf && (b_leaf || a.box.sizes().maxCoeff() >= b.box.sizes().maxCoeff())) {
      push(a.left, ib);
      push(a.right, ib);
    } else {
      push(ia, b.left);
      push(ia, b.right);
    }
  }
  return std::sqrt(best_sq);
}

}  // namespace posebench
