#pragma once
// posebench make-scene: a valid scene file from the user's own mesh files, so that a new test
// scene is one command away. Masses come from each mesh's volume and a density; the result is
// checked with LoadSceneConfig before it is put in place.

#include <filesystem>
#include <ostream>
#include <vector>

namespace posebench::pipelines {

struct MakeSceneOptions {
  std::vector<std::filesystem::path> meshes;  // one or more mesh files
  int count = 0;               // total instances, spread over the meshes; 0 = one per mesh
  bool bin = false;            // drop into a bin (sized to hold them) on the table
  double density_kg_m3 = 400;  // for masses: packaged household goods are ~200-1000 kg/m^3
  double scale = 1.0;          // meters per mesh unit, for every mesh
  std::filesystem::path out;   // the scene file to write (.json)
  bool overwrite = false;      // replace an existing file
  // Throws InputError("--count: ...", "--density: ...", "--out: ...").
  void Check() const;
};

// Writes the scene file and prints each mesh's size and mass. Throws InputError for unreadable
// meshes (naming the file) and bad options; nothing is written then.
void MakeScene(const MakeSceneOptions& options, std::ostream* log);

}  // namespace posebench::pipelines
