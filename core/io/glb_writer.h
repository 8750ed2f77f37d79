#pragma once
// Writing a Mesh as a glTF 2.0 binary (.glb) with its textures embedded as PNG.
//
// Layout: one node, one mesh, one primitive per material that has triangles. Each primitive gets
// its own vertex arrays (the vertices its triangles use, in ascending index order), so a loader
// that appends primitives one after another (LoadMesh does) gets back the same vertex order when
// the mesh's vertices are grouped by material, as every single-material mesh is.
// UVs are written unchanged: Mesh and glTF share the top-left image origin.
// The output is deterministic: the same mesh gives byte-identical files.

#include <filesystem>
#include <string>

#include "core/mesh.h"

namespace posebench {

// Writes through a temporary name and a rename (core/atomic_file.h), so a failure leaves no
// partial file; creates the parent folders. The node and mesh are named after the file's stem.
// Throws InputError("<path>: ...") when the file cannot be written and CheckError when the mesh
// is inconsistent, has no triangles or a texture that is not CV_8UC3.
void SaveGlb(const Mesh& mesh, const std::filesystem::path& path);

// The bytes of the .glb file SaveGlb writes, for writers that write several files together.
std::string EncodeGlb(const Mesh& mesh, const std::string& name);

}  // namespace posebench
