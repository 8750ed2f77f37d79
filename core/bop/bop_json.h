#pragma once
// Internal to core/bop: the BOP JSON files. The writing side emits exactly the bytes of
// bop_toolkit's inout.save_json (Python's float repr, sorted keys); the reading side turns the
// files into the types of bop_dataset.h, throwing InputError naming the file and the key path.

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/bop/bop_dataset.h"

namespace posebench::internal {

// save_json of a dict: entries in the given (already sorted) order, one per line; each value as
// Python's json.dumps(v, sort_keys=True).
std::string DumpSaveJson(const std::vector<std::pair<std::string, nlohmann::json>>& entries);
// BOP's files keyed by ids: Python sorts the int keys numerically before writing them.
std::string DumpBopJson(const std::map<int, nlohmann::json>& content);

// One image's entry of scene_camera.json, scene_gt.json and scene_gt_info.json.
nlohmann::json CameraJson(const BopSceneCamera& camera);
nlohmann::json GroundTruthJson(const std::vector<BopGroundTruth>& gts);
nlohmann::json GroundTruthInfoJson(const std::vector<BopGroundTruthInfo>& infos);
// Reads the scene JSONs of a folder. The image ids are those of scene_camera.json; entries of the
// gt files after its last id (a run killed between the renames of a flush) are dropped. Image
// sizes are left unset (BOP stores none).
BopScene ParseSceneJsons(const std::filesystem::path& scene_dir, int scene_id);

// models_info.json: one entry, and the whole file.
nlohmann::json ModelInfoJson(const BopModelInfo& info);
std::map<int, BopModelInfo> ParseModelsInfo(const std::filesystem::path& path);

// posebench.json's "models" section: one entry, and the section of the file's content.
nlohmann::json ModelSourceJson(const BopModelSource& source);
std::map<int, BopModelSource> ParseModelSources(const nlohmann::json& content,
                                                const std::filesystem::path& path);

}  // namespace posebench::internal
