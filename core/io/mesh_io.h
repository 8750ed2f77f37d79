#pragma once
// Loading meshes from files. glTF 2.0 (.gltf + .bin + images, .glb) goes through tinygltf; OBJ
// (+MTL), PLY, DAE, STL, FBX and the other formats assimp knows go through assimp. The format is
// decided from the file's content, so a suffix that lies is reported, not trusted.
//
// Missing texture image: the load fails with an InputError naming the image path (a silently
// untextured object would make a SIFT recognizer look broken for the wrong reason).

#include <filesystem>
#include <string>

#include "core/mesh.h"

namespace posebench {

struct MeshLoadOptions {
  // Meters per source unit, applied after node transforms (1 = the file is in meters).
  double scale = 1.0;
  // glTF: load the nodes of the default scene with their transforms (true), as a viewer does.
  // Throws InputError("--scale: ...") when scale is not a positive finite number.
  void Check() const;
};

// Throws InputError naming the file and the reason for anything unreadable or unsupported.
Mesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options = {});

// Writes a mesh through assimp's exporters (format_id as assimp names them: "plyb", "obj",
// "stlb", "fbxa", "collada", ...): geometry, normals and UVs, no materials. For benchmarks and
// tests of the assimp path; datasets use SaveGlb and the BOP writer. Throws InputError on failure.
void SaveMeshWithAssimp(const Mesh& mesh, const std::string& format_id,
                        const std::filesystem::path& path);

// The format the content of a file has ("GLB", "glTF", "PLY", "OBJ", "STL", ...), from its
// first bytes and suffix; throws InputError when the suffix names a format the content is not.
std::string DetectMeshFormat(const std::filesystem::path& path);

}  // namespace posebench
