#pragma once
// What turntable.cc shares with render_frame.cc (`posebench render`, split from it): the checks
// of their common flags, defined in turntable.cc.

#include <filesystem>

namespace posebench::pipelines::internal {

// Throws InputError("--scale: ...") unless mesh_scale is a positive finite number.
void CheckMeshScale(double mesh_scale);

// Checks that out_dir can be used, writing nothing. Returns whether it holds anything.
bool CheckOutputFolder(const std::filesystem::path& out_dir, bool overwrite, bool resume);

}  // namespace posebench::pipelines::internal
