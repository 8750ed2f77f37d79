#pragma once
// The procedural household object set (`posebench make-objects`): boxes (cereal and tea boxes),
// cans, bottles and jars (lathe profiles with a neck or a lid) and mugs (open, with a handle),
// in realistic sizes, with dense printed-label textures (text, barcodes, corners, blobs) so that
// SIFT finds hundreds of keypoints on each. The meshes are made here; `posebench make-objects`
// writes them as files (pipelines/datagen/make_objects.h).
//
// Frame of every object (as BOP models): meters, origin at the bounding-box center, Z up. Lathe
// objects have their axis along Z (the mug's axis is offset along -X by the handle); a box's
// printed front faces -Y.
//
// Determinism: object i is drawn from a generator seeded from (set seed, i) alone, so it does
// not depend on how many objects are made, and only raw std::mt19937_64 output is used (the
// standard distributions differ between standard libraries). Same seed, byte-identical files.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace posebench::sim {

// The range of texture_size_px of MakeObjectMesh, pixels.
constexpr int kMinObjectTextureSizePx = 64;
constexpr int kMaxObjectTextureSizePx = 8192;

enum class ObjectKind { kBox, kCan, kBottle, kJar, kMug };

// "box", "can", "bottle", "jar", "mug".
std::string ObjectKindName(ObjectKind kind);

struct ObjectSpec {
  int index = 0;                       // position in the set, from 0
  ObjectKind kind = ObjectKind::kBox;  // kinds cycle box, can, bottle, jar, mug with the index
  std::string variant;                 // "cereal", "tea", "soda", "soup", "slim", "wide", ...
  std::string name;                    // "obj_01_box": BOP-like 1-based number and the kind
  std::uint64_t set_seed = 0;          // the seed of the whole set
  std::uint64_t seed = 0;              // this object's own seed, from (set_seed, index)

  // Shape, meters. The bounding box is (width, depth, height) for a box, (2 radius, 2 radius,
  // height) for cans, bottles and jars, and (2 radius + handle_reach, 2 radius, height) for mugs.
  double width_m = 0;         // box: extent along X
  double depth_m = 0;         // box: extent along Y
  double height_m = 0;        // all kinds: extent along Z
  double radius_m = 0;        // lathe kinds: largest radius of the body
  double neck_radius_m = 0;   // bottle, jar: radius of the neck under the cap or lid
  double wall_m = 0;          // mug: wall thickness
  double handle_reach_m = 0;  // mug: how far the handle stands out of the body

  // Filled by MakeObjects (make_objects.h) from the generated mesh (zero / empty from
  // MakeObjectSpec).
  std::string file;                                  // "obj_01_box.glb", relative to out_dir
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // bounding-box extents
  double diameter_m = 0;                             // largest vertex distance (BOP's diameter)
  std::size_t triangle_count = 0;
};

// The shape of object `index` of the set with seed `set_seed` (no mesh, no texture).
ObjectSpec MakeObjectSpec(std::uint64_t set_seed, int index);

// The textured mesh of an object, without touching the disk: one material whose texture is an
// atlas with the longer side texture_size_px (kMinObjectTextureSizePx..kMaxObjectTextureSizePx).
// Closed surfaces wound counter-clockwise seen from outside, smooth normals on curved parts and
// split vertices at creases.
Mesh MakeObjectMesh(const ObjectSpec& spec, int texture_size_px);

}  // namespace posebench::sim
