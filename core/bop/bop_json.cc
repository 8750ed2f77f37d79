#include "core/bop/bop_json.h"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <system_error>

#include <Eigen/Core>

#include "core/bop/bop_dataset_internal.h"
#include "core/error.h"
#include "core/json_field.h"
#include "core/pose.h"

namespace posebench::internal {

using nlohmann::json;
namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// JSON written as bop_toolkit's inout.save_json writes it: the top level one "key": value per
// line, keys sorted numerically; each value as Python's json.dumps(v, sort_keys=True) (", " and
// ": " separators, floats in repr's shortest round-trip form, so 525.0 and 1e-05).

namespace {

// Python's repr of a float: shortest round-trip digits; fixed notation for decimal exponents
// -4..15, else d.ddde+XX.
std::string PythonFloat(double value) {
  POSEBENCH_CHECK(std::isfinite(value)) << "cannot write " << value << " to JSON";
  if (value == 0) return std::signbit(value) ? "-0.0" : "0.0";
  char buffer[64];
  const auto result =
      std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::scientific);
  std::string text(buffer, result.ptr);
  std::string out;
  if (text.front() == '-') {
    out = "-";
    text.erase(0, 1);
  }
  const size_t e = text.find('e');
  const int exponent = std::stoi(text.substr(e + 1));
  std::string digits;
  for (char c : text.substr(0, e))
    if (c != '.') digits += c;
  if (exponent >= -4 && exponent < 16) {
    if (exponent >= 0) {
      if (static_cast<int>(digits.size()) <= exponent + 1) {
        out += digits + std::string(exponent + 1 - digits.size(), '0') + ".0";
      } else {
        out += digits.substr(0, exponent + 1) + "." + digits.substr(exponent + 1);
      }
    } else {
      out += "0." + std::string(-exponent - 1, '0') + digits;
    }
  } else {
    out += digits.substr(0, 1);
    if (digits.size() > 1) out += "." + digits.substr(1);
    out += exponent < 0 ? "e-" : "e+";
    const int magnitude = std::abs(exponent);
    if (magnitude < 10) out += "0";
    out += std::to_string(magnitude);
  }
  return out;
}

void DumpPython(const json& value, std::string& out) {
  switch (value.type()) {
    case json::value_t::null:
      out += "null";
      break;
    case json::value_t::boolean:
      out += value.get<bool>() ? "true" : "false";
      break;
    case json::value_t::number_integer:
      out += std::to_string(value.get<std::int64_t>());
      break;
    case json::value_t::number_unsigned:
      out += std::to_string(value.get<std::uint64_t>());
      break;
    case json::value_t::number_float:
      out += PythonFloat(value.get<double>());
      break;
    case json::value_t::string:
      out += value.dump(-1, ' ', /*ensure_ascii=*/true);
      break;
    case json::value_t::array: {
      out += "[";
      bool first = true;
      for (const auto& element : value) {
        if (!first) out += ", ";
        first = false;
        DumpPython(element, out);
      }
      out += "]";
      break;
    }
    case json::value_t::object: {
      out += "{";
      bool first = true;
      for (const auto& [key, element] : value.items()) {  // std::map: sorted as sort_keys
        if (!first) out += ", ";
        first = false;
        out += json(key).dump(-1, ' ', true) + ": ";
        DumpPython(element, out);
      }
      out += "}";
      break;
    }
    default:
      POSEBENCH_CHECK(false) << "unsupported JSON value";
  }
}

}  // namespace

std::string DumpSaveJson(const std::vector<std::pair<std::string, json>>& entries) {
  std::string out = "{\n";
  for (size_t i = 0; i < entries.size(); ++i) {
    out += "  " + json(entries[i].first).dump(-1, ' ', true) + ": ";
    DumpPython(entries[i].second, out);
    if (i + 1 != entries.size()) out += ",";
    out += "\n";
  }
  out += "}";
  return out;
}

std::string DumpBopJson(const std::map<int, json>& content) {
  std::vector<std::pair<std::string, json>> entries;
  for (const auto& [key, value] : content) entries.emplace_back(std::to_string(key), value);
  return DumpSaveJson(entries);
}

// ---------------------------------------------------------------------------------------------
// Scene JSONs to and from BopScene.

namespace {

json Floats(const double* values, int count) {
  json array = json::array();
  for (int i = 0; i < count; ++i) array.push_back(values[i]);
  return array;
}

json RotationJson(const Eigen::Matrix3d& rotation) {
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> row_major = rotation;
  return Floats(row_major.data(), 9);
}

json TranslationMmJson(const Eigen::Vector3d& translation_m) {
  const Eigen::Vector3d translation_mm = translation_m * kMmPerM;
  return Floats(translation_mm.data(), 3);
}

int ParseIntKey(const std::string& key, const fs::path& file) {
  int id = 0;
  const auto result = std::from_chars(key.data(), key.data() + key.size(), id);
  if (key.empty() || result.ec != std::errc() || result.ptr != key.data() + key.size())
    throw InputError(file, "key '" + key + "': expected an integer id");
  return id;
}

// The top level of a BOP JSON file: an object keyed by integer ids, in numeric order.
std::map<int, JsonField> TopLevelEntries(const json& content, const fs::path& file) {
  if (!content.is_object()) throw InputError(file, "expected a JSON object keyed by ids");
  std::map<int, JsonField> entries;
  for (const auto& [key, value] : content.items()) {
    const int id = ParseIntKey(key, file);
    if (entries.count(id)) throw InputError(file, "key '" + key + "': duplicate id");
    entries.emplace(id, JsonField(value, file, "key '" + key + "'"));
  }
  return entries;
}

Pose PoseFromBop(const JsonField& entry, const std::string& rotation_key,
                 const std::string& translation_key) {
  const Eigen::Matrix3d rotation = entry.Get(rotation_key).Rotation();
  const JsonField translation = entry.Get(translation_key);
  const std::vector<double> t_mm = translation.Numbers(3);
  const Eigen::Vector3d t_m = Eigen::Vector3d(t_mm[0], t_mm[1], t_mm[2]) / kMmPerM;
  const std::string implausible = ImplausiblePositionReason(t_m);
  if (!implausible.empty()) translation.Fail(implausible + " (the file is in mm)");
  return Pose(Eigen::Quaterniond(rotation), t_m);
}

BopSceneCamera ParseCamera(const JsonField& entry) {
  BopSceneCamera camera;
  const std::vector<double> k = entry.Get("cam_K").Numbers(9);
  camera.intrinsics.fx = k[0];
  camera.intrinsics.cx = k[2];
  camera.intrinsics.fy = k[4];
  camera.intrinsics.cy = k[5];
  if (k[0] <= 0 || k[4] <= 0) entry.Get("cam_K").Fail("focal lengths must be positive");
  if (k[1] != 0 || k[3] != 0 || k[6] != 0 || k[7] != 0 || k[8] != 1)
    entry.Get("cam_K").Fail("expected a pinhole matrix [fx 0 cx 0 fy cy 0 0 1] (no skew)");
  // depth_scale is optional in BOP's camera files; 1 (mm) is what a missing one means.
  camera.depth_scale_mm = entry.Has("depth_scale") ? entry.Get("depth_scale").Number() : 1.0;
  if (camera.depth_scale_mm <= 0) entry.Get("depth_scale").Fail("must be positive");
  if (entry.Has("cam_R_w2c") || entry.Has("cam_t_w2c"))
    camera.cam_from_world = PoseFromBop(entry, "cam_R_w2c", "cam_t_w2c");
  return camera;
}

std::vector<BopGroundTruth> ParseGroundTruths(const JsonField& entry) {
  std::vector<BopGroundTruth> gts;
  for (size_t i = 0; i < entry.ArraySize(); ++i) {
    const JsonField item = entry.At(i);
    BopGroundTruth gt;
    gt.obj_id = item.Get("obj_id").Int();
    gt.cam_from_model = PoseFromBop(item, "cam_R_m2c", "cam_t_m2c");
    gts.push_back(gt);
  }
  return gts;
}

std::array<int, 4> ParseBox(const JsonField& field) {
  const std::vector<double> numbers = field.Numbers(4);
  std::array<int, 4> box;
  for (int i = 0; i < 4; ++i) {
    if (numbers[i] != std::floor(numbers[i])) field.Fail("expected 4 integers");
    box[i] = static_cast<int>(numbers[i]);
  }
  return box;
}

std::vector<BopGroundTruthInfo> ParseGroundTruthInfos(const JsonField& entry) {
  std::vector<BopGroundTruthInfo> infos;
  for (size_t i = 0; i < entry.ArraySize(); ++i) {
    const JsonField item = entry.At(i);
    BopGroundTruthInfo info;
    info.bbox_obj = ParseBox(item.Get("bbox_obj"));
    info.bbox_visib = ParseBox(item.Get("bbox_visib"));
    info.px_count_all = item.Get("px_count_all").Int();
    info.px_count_valid = item.Get("px_count_valid").Int();
    info.px_count_visib = item.Get("px_count_visib").Int();
    info.visib_fract = item.Get("visib_fract").Number();
    infos.push_back(info);
  }
  return infos;
}

}  // namespace

json CameraJson(const BopSceneCamera& camera) {
  json entry;
  const Eigen::Matrix3d k = camera.intrinsics.K();
  entry["cam_K"] = RotationJson(k);  // row-wise 3x3, like a rotation
  entry["depth_scale"] = camera.depth_scale_mm;
  if (camera.cam_from_world) {
    entry["cam_R_w2c"] = RotationJson(camera.cam_from_world->RotationMatrix());
    entry["cam_t_w2c"] = TranslationMmJson(camera.cam_from_world->translation());
  }
  return entry;
}

json GroundTruthJson(const std::vector<BopGroundTruth>& gts) {
  json list = json::array();
  for (const auto& gt : gts) {
    json entry;
    entry["obj_id"] = gt.obj_id;
    entry["cam_R_m2c"] = RotationJson(gt.cam_from_model.RotationMatrix());
    entry["cam_t_m2c"] = TranslationMmJson(gt.cam_from_model.translation());
    list.push_back(entry);
  }
  return list;
}

json GroundTruthInfoJson(const std::vector<BopGroundTruthInfo>& infos) {
  json list = json::array();
  for (const auto& info : infos) {
    json entry;
    entry["bbox_obj"] = info.bbox_obj;
    entry["bbox_visib"] = info.bbox_visib;
    entry["px_count_all"] = info.px_count_all;
    entry["px_count_valid"] = info.px_count_valid;
    entry["px_count_visib"] = info.px_count_visib;
    entry["visib_fract"] = info.visib_fract;
    list.push_back(entry);
  }
  return list;
}

BopScene ParseSceneJsons(const fs::path& scene_dir, int scene_id) {
  BopScene scene;
  scene.scene_id = scene_id;
  const fs::path camera_path = scene_dir / "scene_camera.json";
  const json camera_content = ParseJsonFile(camera_path);
  for (const auto& [im_id, entry] : TopLevelEntries(camera_content, camera_path))
    scene.cameras[im_id] = ParseCamera(entry);
  const int last_im_id = scene.cameras.empty() ? -1 : scene.cameras.rbegin()->first;

  auto read_list = [&](const char* name, auto parse, auto& out) {
    const fs::path path = scene_dir / name;
    if (!fs::exists(path)) return;
    const json content = ParseJsonFile(path);
    for (const auto& [im_id, entry] : TopLevelEntries(content, path)) {
      if (!scene.cameras.count(im_id)) {
        if (im_id > last_im_id) continue;
        entry.Fail("image " + std::to_string(im_id) + " is not in scene_camera.json");
      }
      out[im_id] = parse(entry);
    }
    for (const auto& [im_id, camera] : scene.cameras)
      if (!out.count(im_id))
        throw InputError(path,
                         "no entry for image " + std::to_string(im_id) + " of scene_camera.json");
  };
  read_list("scene_gt.json", ParseGroundTruths, scene.gt);
  read_list("scene_gt_info.json", ParseGroundTruthInfos, scene.gt_info);
  if (!scene.gt_info.empty()) {
    for (const auto& [im_id, infos] : scene.gt_info)
      if (!scene.gt.count(im_id) || scene.gt.at(im_id).size() != infos.size())
        throw InputError(
            scene_dir / "scene_gt_info.json",
            "key '" + std::to_string(im_id) + "': not as many entries as in scene_gt.json");
  }
  return scene;
}

// ---------------------------------------------------------------------------------------------
// models_info.json and posebench.json's "models".

json ModelInfoJson(const BopModelInfo& info) {
  json entry;
  entry["diameter"] = info.diameter_m * kMmPerM;
  entry["min_x"] = info.min_m.x() * kMmPerM;
  entry["min_y"] = info.min_m.y() * kMmPerM;
  entry["min_z"] = info.min_m.z() * kMmPerM;
  entry["size_x"] = info.size_m.x() * kMmPerM;
  entry["size_y"] = info.size_m.y() * kMmPerM;
  entry["size_z"] = info.size_m.z() * kMmPerM;
  if (!info.symmetries.discrete.empty()) {
    json list = json::array();
    for (const Pose& symmetry : info.symmetries.discrete) {
      Eigen::Matrix4d matrix = symmetry.ToMatrix();
      matrix.block<3, 1>(0, 3) *= kMmPerM;
      const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> row_major = matrix;
      list.push_back(Floats(row_major.data(), 16));
    }
    entry["symmetries_discrete"] = list;
  }
  if (!info.symmetries.continuous.empty()) {
    json list = json::array();
    for (const auto& symmetry : info.symmetries.continuous) {
      json item;
      item["axis"] = Floats(symmetry.axis.data(), 3);
      item["offset"] = TranslationMmJson(symmetry.offset_m);
      list.push_back(item);
    }
    entry["symmetries_continuous"] = list;
  }
  return entry;
}

std::map<int, BopModelInfo> ParseModelsInfo(const fs::path& path) {
  const json content = ParseJsonFile(path);
  std::map<int, BopModelInfo> infos;
  for (const auto& [obj_id, entry] : TopLevelEntries(content, path)) {
    BopModelInfo info;
    info.diameter_m = entry.Get("diameter").Number() / kMmPerM;
    info.min_m = Eigen::Vector3d(entry.Get("min_x").Number(), entry.Get("min_y").Number(),
                                 entry.Get("min_z").Number()) /
                 kMmPerM;
    info.size_m = Eigen::Vector3d(entry.Get("size_x").Number(), entry.Get("size_y").Number(),
                                  entry.Get("size_z").Number()) /
                  kMmPerM;
    if (entry.Has("symmetries_discrete")) {
      const JsonField list = entry.Get("symmetries_discrete");
      for (size_t i = 0; i < list.ArraySize(); ++i) {
        const JsonField item = list.At(i);
        const std::vector<double> m = item.Numbers(16);
        if (m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1)
          item.Fail("expected a 4x4 rigid transform with last row [0 0 0 1]");
        const json rotation = {m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
        const JsonField rotation_field(rotation, path, item.key_path());
        info.symmetries.discrete.emplace_back(Eigen::Quaterniond(rotation_field.Rotation()),
                                              Eigen::Vector3d(m[3], m[7], m[11]) / kMmPerM);
      }
    }
    if (entry.Has("symmetries_continuous")) {
      const JsonField list = entry.Get("symmetries_continuous");
      for (size_t i = 0; i < list.ArraySize(); ++i) {
        const JsonField item = list.At(i);
        const std::vector<double> axis = item.Get("axis").Numbers(3);
        const std::vector<double> offset = item.Get("offset").Numbers(3);
        BopContinuousSymmetry symmetry;
        symmetry.axis = Eigen::Vector3d(axis[0], axis[1], axis[2]);
        if (symmetry.axis.norm() == 0) item.Get("axis").Fail("must not be zero");
        symmetry.axis.normalize();
        symmetry.offset_m = Eigen::Vector3d(offset[0], offset[1], offset[2]) / kMmPerM;
        info.symmetries.continuous.push_back(symmetry);
      }
    }
    infos[obj_id] = info;
  }
  return infos;
}

json ModelSourceJson(const BopModelSource& source) {
  json entry;
  entry["source"] = source.source;
  entry["model_from_source"]["R"] = RotationJson(source.model_from_source.RotationMatrix());
  const Eigen::Vector3d& t = source.model_from_source.translation();
  entry["model_from_source"]["t_m"] = Floats(t.data(), 3);
  return entry;
}

std::map<int, BopModelSource> ParseModelSources(const json& content, const fs::path& path) {
  std::map<int, BopModelSource> sources;
  if (!content.is_object()) throw InputError(path, "expected a JSON object");
  if (!content.contains("models")) return sources;
  const JsonField models(content.at("models"), path, "models");
  if (!models.value().is_object()) models.Fail("expected an object keyed by obj_id");
  for (const auto& [key, value] : models.value().items()) {
    const int obj_id = ParseIntKey(key, path);
    const JsonField entry(value, path, "models." + key);
    BopModelSource source;
    const JsonField name = entry.Get("source");
    if (!name.value().is_string()) name.Fail("expected a string");
    source.source = name.value().get<std::string>();
    const JsonField transform = entry.Get("model_from_source");
    const std::vector<double> t = transform.Get("t_m").Numbers(3);
    source.model_from_source =
        Pose(Eigen::Quaterniond(transform.Get("R").Rotation()), Eigen::Vector3d(t[0], t[1], t[2]));
    sources[obj_id] = source;
  }
  return sources;
}

}  // namespace posebench::internal
