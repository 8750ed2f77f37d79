#pragma once
// Internal to core: the per-library loaders behind LoadMesh (mesh_io.cc). Each returns the mesh in
// the file's units with node transforms applied; LoadMesh validates and scales it.

#include <filesystem>
#include <string>

#include "core/mesh.h"

namespace posebench::internal {

Mesh LoadGltfMesh(const std::filesystem::path& path, bool binary);
Mesh LoadAssimpMesh(const std::filesystem::path& path);

}  // namespace posebench::internal
