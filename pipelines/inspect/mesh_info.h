#pragma once
// posebench mesh-info: what a mesh file holds, as text or JSON.

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "core/mesh.h"

namespace posebench::pipelines {

struct MeshInfoOptions {
  std::vector<std::filesystem::path> files;  // one or more mesh files
  double scale = 1.0;                        // meters per source unit
  bool json = false;                         // print one JSON document instead of text
};

// The report of one mesh (also used by make-scene and the BOP writer's logs).
nlohmann::json DescribeMesh(const Mesh& mesh);

// Loads every file first (a bad one throws InputError and nothing is printed), then prints.
int RunMeshInfo(const MeshInfoOptions& options, std::ostream& out);

}  // namespace posebench::pipelines
