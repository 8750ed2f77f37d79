#pragma once
// Internal to core: the per-library loaders behind LoadMesh (mesh_io.cc). Each returns the mesh in
// the file's units with node transforms applied; LoadMesh validates and scales it.

#include <filesystem>
#include <string>

#include "core/mesh.h"

namespace posebench::internal {

Mesh LoadGltfMesh(const std::filesystem::path& path, bool binary);
Mesh LoadAssimpMesh(const std::filesystem::path& path);

// Throws InputError naming the file and the vertex when a vertex, times `scale` (meters per file
// unit), is NaN or infinite or lies farther than kMaxPlausibleDistanceM (core/pose.h) from the
// origin: no object is that large, and the ray caster aborts on such coordinates.
void CheckVertexPositions(const std::filesystem::path& path, const Mesh& mesh_in_file_units,
                          double scale);

}  // namespace posebench::internal
