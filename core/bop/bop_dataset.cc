#include "core/bop/bop_dataset.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <set>
#include <system_error>

#include <Eigen/SVD>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/io/image_file.h"
#include "core/io/ply.h"
#include "core/json_field.h"
#include "core/parallel.h"
#include "core/rgbd_frame.h"

namespace posebench {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr double kMmPerM = 1000.0;

std::string Id06(int id) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%06d", id);
  return buffer;
}

std::string ImageName(int im_id) { return Id06(im_id) + ".png"; }
std::string MaskName(int im_id, int gt_id) { return Id06(im_id) + "_" + Id06(gt_id) + ".png"; }

// ---------------------------------------------------------------------------------------------
// JSON written as bop_toolkit's inout.save_json writes it: the top level one "key": value per
// line, keys sorted numerically; each value as Python's json.dumps(v, sort_keys=True) (", " and
// ": " separators, floats in repr's shortest round-trip form, so 525.0 and 1e-05).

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
    case json::value_t::null: out += "null"; break;
    case json::value_t::boolean: out += value.get<bool>() ? "true" : "false"; break;
    case json::value_t::number_integer: out += std::to_string(value.get<std::int64_t>()); break;
    case json::value_t::number_unsigned: out += std::to_string(value.get<std::uint64_t>()); break;
    case json::value_t::number_float: out += PythonFloat(value.get<double>()); break;
    case json::value_t::string: out += value.dump(-1, ' ', /*ensure_ascii=*/true); break;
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
    default: POSEBENCH_CHECK(false) << "unsupported JSON value";
  }
}

// save_json of a dict: entries in the given (already sorted) order, one per line.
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

// BOP's files keyed by ids: Python sorts the int keys numerically before writing them.
std::string DumpBopJson(const std::map<int, json>& content) {
  std::vector<std::pair<std::string, json>> entries;
  for (const auto& [key, value] : content) entries.emplace_back(std::to_string(key), value);
  return DumpSaveJson(entries);
}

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
  const std::vector<double> t_mm = entry.Get(translation_key).Numbers(3);
  return Pose(Eigen::Quaterniond(rotation),
              Eigen::Vector3d(t_mm[0], t_mm[1], t_mm[2]) / kMmPerM);
}

// ---------------------------------------------------------------------------------------------
// Scene JSONs to and from BopScene.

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

// Reads the scene JSONs of a folder. The image ids are those of scene_camera.json; entries of the
// gt files after its last id (a run killed between the renames of a flush) are dropped.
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
        throw InputError(path, "no entry for image " + std::to_string(im_id) +
                                   " of scene_camera.json");
  };
  read_list("scene_gt.json", ParseGroundTruths, scene.gt);
  read_list("scene_gt_info.json", ParseGroundTruthInfos, scene.gt_info);
  if (!scene.gt_info.empty()) {
    for (const auto& [im_id, infos] : scene.gt_info)
      if (!scene.gt.count(im_id) || scene.gt.at(im_id).size() != infos.size())
        throw InputError(scene_dir / "scene_gt_info.json",
                         "key '" + std::to_string(im_id) +
                             "': not as many entries as in scene_gt.json");
  }
  return scene;
}

// ---------------------------------------------------------------------------------------------
// models_info.json.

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
        info.symmetries.discrete.emplace_back(
            Eigen::Quaterniond(rotation_field.Rotation()),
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

// posebench.json's "models" section.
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
    source.model_from_source = Pose(Eigen::Quaterniond(transform.Get("R").Rotation()),
                                    Eigen::Vector3d(t[0], t[1], t[2]));
    sources[obj_id] = source;
  }
  return sources;
}

// ---------------------------------------------------------------------------------------------
// Images.

// OpenCV's default PNG settings (zlib level 1 with its RLE strategy and one fixed row filter),
// deterministic: 2 to 4 times faster than naming level 1 (which also resets the strategy and
// filters), at about the same size (measured on a 640x480 frame: color 10 vs 22 ms, depth 4 vs
// 9 ms, a mask 0.5 vs 2 ms).
std::string EncodePng(const cv::Mat& image) {
  std::vector<uchar> bytes;
  POSEBENCH_CHECK(cv::imencode(".png", image, bytes)) << "PNG encoding failed";
  return std::string(bytes.begin(), bytes.end());
}

// Depth to BOP units; depths outside the uint16 range become 0 ("no return"), as a sensor
// beyond its range would report, rather than a wrong distance.
std::uint16_t DepthToUnits(float depth_m, double depth_scale_mm) {
  if (!HasDepth(depth_m) || !std::isfinite(depth_m)) return 0;
  const double units = std::round(double(depth_m) * kMmPerM / depth_scale_mm);
  return units > 65535.0 ? 0 : static_cast<std::uint16_t>(units);
}

cv::Mat DepthToPng16(const cv::Mat& depth_m, double depth_scale_mm) {
  cv::Mat units(depth_m.size(), CV_16UC1);
  for (int r = 0; r < depth_m.rows; ++r) {
    const float* in = depth_m.ptr<float>(r);
    std::uint16_t* out = units.ptr<std::uint16_t>(r);
    for (int c = 0; c < depth_m.cols; ++c) out[c] = DepthToUnits(in[c], depth_scale_mm);
  }
  return units;
}

// Width and height from a PNG's IHDR chunk, without decoding it.
std::optional<cv::Size> PngSize(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[24];
  if (!in.read(reinterpret_cast<char*>(header), sizeof(header))) return std::nullopt;
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (std::memcmp(header, kSignature, 8) != 0 || std::memcmp(header + 12, "IHDR", 4) != 0)
    return std::nullopt;
  auto big_endian = [&](int offset) {
    return int(header[offset]) << 24 | int(header[offset + 1]) << 16 |
           int(header[offset + 2]) << 8 | int(header[offset + 3]);
  };
  return cv::Size(big_endian(16), big_endian(20));
}

}  // namespace

std::vector<int> BopScene::ImageIds() const {
  std::vector<int> ids;
  for (const auto& [im_id, camera] : cameras) ids.push_back(im_id);
  return ids;
}

Pose BopModelFromSource(const Mesh& mesh_in_source) {
  POSEBENCH_CHECK(!mesh_in_source.positions_m.empty()) << "a model needs vertices";
  const Eigen::AlignedBox3f box = mesh_in_source.BoundingBox();
  const Eigen::Vector3d center_m = (box.min().cast<double>() + box.max().cast<double>()) / 2.0;
  return Pose(Eigen::Quaterniond::Identity(), -center_m);
}

BopGroundTruthInfo ComputeGroundTruthInfo(const cv::Mat& scene_depth_m,
                                          const cv::Mat& object_depth_m,
                                          const CameraIntrinsics& intrinsics, cv::Mat* mask,
                                          cv::Mat* mask_visib, cv::Point frame_origin_px,
                                          double delta_m, double depth_scale_mm) {
  const int width = intrinsics.width_px, height = intrinsics.height_px;
  POSEBENCH_CHECK(scene_depth_m.empty() ||
                  (scene_depth_m.type() == CV_32FC1 && scene_depth_m.cols == width &&
                   scene_depth_m.rows == height))
      << "scene depth must be CV_32F " << width << "x" << height;
  POSEBENCH_CHECK(object_depth_m.empty() || object_depth_m.type() == CV_32FC1)
      << "object depth must be CV_32F";
  POSEBENCH_CHECK(delta_m >= 0 && depth_scale_mm >= 0);
  // The frame's rows and columns that the render covers; elsewhere there is no object.
  const cv::Rect covered =
      cv::Rect(-frame_origin_px.x, -frame_origin_px.y, object_depth_m.cols, object_depth_m.rows) &
      cv::Rect(0, 0, width, height);

  BopGroundTruthInfo info;
  // Full silhouette over the whole canvas (calc_gt_info.py: depth_gt_large > 0).
  int min_x = INT32_MAX, min_y = INT32_MAX, max_x = INT32_MIN, max_y = INT32_MIN;
  for (int r = 0; r < object_depth_m.rows; ++r) {
    const float* row = object_depth_m.ptr<float>(r);
    for (int c = 0; c < object_depth_m.cols; ++c) {
      if (!(row[c] > 0)) continue;
      ++info.px_count_all;
      min_x = std::min(min_x, c - frame_origin_px.x);
      max_x = std::max(max_x, c - frame_origin_px.x);
      min_y = std::min(min_y, r - frame_origin_px.y);
      max_y = std::max(max_y, r - frame_origin_px.y);
    }
  }

  // Visibility as visibility._estimate_visib_mask(..., 'bop19') with bop_toolkit's arithmetic:
  // depths in float32 mm (the loaded PNG times depth_scale), distances in float64, their
  // difference in float32, compared with delta.
  cv::Mat silhouette = cv::Mat::zeros(height, width, CV_8UC1);
  cv::Mat visible = cv::Mat::zeros(height, width, CV_8UC1);
  const float delta_mm = static_cast<float>(delta_m * kMmPerM);
  const float scale_mm = static_cast<float>(depth_scale_mm);
  int visib_min_x = INT32_MAX, visib_min_y = INT32_MAX, visib_max_x = INT32_MIN,
      visib_max_y = INT32_MIN;
  for (int r = covered.y; r < covered.y + covered.height; ++r) {
    const float* object_row = object_depth_m.ptr<float>(r + frame_origin_px.y) + frame_origin_px.x;
    const float* scene_row = scene_depth_m.empty() ? nullptr : scene_depth_m.ptr<float>(r);
    const double ray_y = (r - intrinsics.cy) / intrinsics.fy;
    for (int c = covered.x; c < covered.x + covered.width; ++c) {
      if (!(object_row[c] > 0)) continue;
      silhouette.at<std::uint8_t>(r, c) = 255;
      float scene_mm = 0;
      if (scene_row) {
        scene_mm = depth_scale_mm > 0
                       ? static_cast<float>(DepthToUnits(scene_row[c], depth_scale_mm)) * scale_mm
                       : (HasDepth(scene_row[c]) ? static_cast<float>(scene_row[c] * kMmPerM) : 0);
      }
      if (scene_mm > 0) ++info.px_count_valid;
      const double ray_x = (c - intrinsics.cx) / intrinsics.fx;
      auto distance = [&](double depth) {
        const double x = ray_x * depth, y = ray_y * depth;
        return std::sqrt(x * x + y * y + depth * depth);
      };
      const float object_mm = static_cast<float>(object_row[c] * kMmPerM);
      const double scene_distance = distance(scene_mm);
      const float difference =
          static_cast<float>(distance(object_mm)) - static_cast<float>(scene_distance);
      if (scene_distance == 0 || difference <= delta_mm) {
        visible.at<std::uint8_t>(r, c) = 255;
        ++info.px_count_visib;
        visib_min_x = std::min(visib_min_x, c);
        visib_max_x = std::max(visib_max_x, c);
        visib_min_y = std::min(visib_min_y, r);
        visib_max_y = std::max(visib_max_y, r);
      }
    }
  }
  info.visib_fract = info.px_count_all > 0 ? double(info.px_count_visib) / info.px_count_all : 0.0;
  // calc_gt_info.py fills both boxes only when some pixel is visible; w = max - min (no +1).
  if (info.px_count_visib > 0) {
    info.bbox_obj = {min_x, min_y, max_x - min_x, max_y - min_y};
    info.bbox_visib = {visib_min_x, visib_min_y, visib_max_x - visib_min_x,
                       visib_max_y - visib_min_y};
  }
  if (mask) *mask = silhouette;
  if (mask_visib) *mask_visib = visible;
  return info;
}

// ---------------------------------------------------------------------------------------------
// BopWriter.

void BopWriterOptions::Check() const {
  if (frames_per_flush < 1)
    throw InputError("frames_per_flush: must be at least 1, got " +
                     std::to_string(frames_per_flush));
  if (threads < 0 || threads > 256)
    throw InputError("threads: must be in 0..256, got " + std::to_string(threads));
  if (!std::isfinite(depth_scale_mm) || depth_scale_mm <= 0)
    throw InputError("depth_scale_mm: must be a positive finite number, got " +
                     std::to_string(depth_scale_mm));
}

BopWriter::BopWriter(fs::path root, std::string split, BopWriterOptions options)
    : root_(std::move(root)), split_(std::move(split)), options_(options) {
  options_.Check();
  POSEBENCH_CHECK(!split_.empty() && split_.find('/') == std::string::npos)
      << "bad split name '" << split_ << "'";
  std::error_code ec;
  fs::create_directories(root_, ec);
  if (ec) throw InputError(root_, "cannot create the dataset folder: " + ec.message());
  const fs::path models_info_path = root_ / "models" / "models_info.json";
  if (fs::exists(models_info_path)) models_info_ = ParseModelsInfo(models_info_path);
  const fs::path posebench_path = root_ / "posebench.json";
  if (fs::exists(posebench_path)) {
    const json content = ParseJsonFile(posebench_path);
    model_sources_ = ParseModelSources(content, posebench_path);
    for (const auto& [key, value] : content.items())
      if (key != "models") posebench_fields_[key] = value.dump();
  }
}

BopWriter::~BopWriter() {
  try {
    Flush();
  } catch (const std::exception& error) {
    spdlog::error("BOP writer: the last frames of {} were not recorded: {}", SceneDir().string(),
                  error.what());
  }
}

fs::path BopWriter::SceneDir() const {
  return root_ / split_ / Id06(scene_ ? scene_->scene_id : 0);
}

void BopWriter::WriteModelsInfo() const {
  std::map<int, json> content;
  for (const auto& [obj_id, info] : models_info_) content[obj_id] = ModelInfoJson(info);
  WriteFileAtomically(root_ / "models" / "models_info.json", DumpBopJson(content));
}

void BopWriter::WritePosebenchJson() const {
  json content = json::object();
  for (const auto& [key, text] : posebench_fields_) content[key] = json::parse(text);
  json models = json::object();
  for (const auto& [obj_id, source] : model_sources_)
    models[std::to_string(obj_id)] = ModelSourceJson(source);
  content["models"] = models;
  WriteFileAtomically(root_ / "posebench.json", content.dump(2) + "\n");
}

Pose BopWriter::WriteModel(int obj_id, const Mesh& mesh_in_source,
                           const BopSymmetries& symmetries_in_source) {
  POSEBENCH_CHECK(obj_id >= 0 && obj_id <= 999999) << "obj_id " << obj_id << " out of range";
  mesh_in_source.CheckConsistent();
  for (const auto& p : mesh_in_source.positions_m)
    POSEBENCH_CHECK(p.allFinite()) << "mesh " << mesh_in_source.source_path << " has a NaN vertex";
  const Pose model_from_source = BopModelFromSource(mesh_in_source);
  const BopPlyModel model =
      BuildBopPlyModel(mesh_in_source, -model_from_source.translation());

  // The texture first, so that no PLY ever names a texture that is not there.
  const std::string stem = "obj_" + Id06(obj_id);
  const fs::path models_dir = root_ / "models";
  std::string texture_file;
  if (!model.texture_bgr.empty()) {
    texture_file = stem + ".png";
    WriteFileAtomically(models_dir / texture_file, EncodePng(model.texture_bgr));
  }
  WriteFileAtomically(models_dir / (stem + ".ply"), EncodePly(model, texture_file));

  // models_info from the float mm values as written, as calc_model_info.py computes it from them.
  BopModelInfo info;
  Eigen::Vector3d min_mm = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d max_mm = Eigen::Vector3d::Constant(-1e300);
  for (const auto& p : model.positions_mm) {
    min_mm = min_mm.cwiseMin(p.cast<double>());
    max_mm = max_mm.cwiseMax(p.cast<double>());
  }
  info.min_m = min_mm / kMmPerM;
  info.size_m = (max_mm - min_mm) / kMmPerM;
  info.diameter_m = PointSetDiameter(model.positions_mm) / kMmPerM;
  // A symmetry S of the source is model_from_source * S * source_from_model in the model frame.
  const Pose source_from_model = model_from_source.Inverse();
  for (const Pose& symmetry : symmetries_in_source.discrete)
    info.symmetries.discrete.push_back(model_from_source * symmetry * source_from_model);
  for (const auto& symmetry : symmetries_in_source.continuous) {
    BopContinuousSymmetry converted;
    converted.axis = (model_from_source.rotation() * symmetry.axis).normalized();
    converted.offset_m = model_from_source * symmetry.offset_m;
    info.symmetries.continuous.push_back(converted);
  }
  models_info_[obj_id] = info;
  WriteModelsInfo();
  model_sources_[obj_id] = BopModelSource{mesh_in_source.source_path.string(), model_from_source};
  WritePosebenchJson();
  return model_from_source;
}

std::optional<Pose> BopWriter::ModelFromSource(int obj_id) const {
  const auto it = model_sources_.find(obj_id);
  if (it == model_sources_.end()) return std::nullopt;
  return it->second.model_from_source;
}

void BopWriter::SetPosebenchField(const std::string& key, const std::string& json_text) {
  POSEBENCH_CHECK(key != "models") << "posebench.json's 'models' is written by WriteModel";
  const json value = json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (value.is_discarded()) throw InputError("posebench.json: " + key + ": not valid JSON");
  posebench_fields_[key] = value.dump();
  WritePosebenchJson();
}

void BopWriter::BeginScene(int scene_id) {
  POSEBENCH_CHECK(scene_id >= 0 && scene_id <= 999999) << "scene_id " << scene_id;
  Flush();
  scene_.reset();
  unflushed_frames_ = 0;
  BopScene scene;
  scene.scene_id = scene_id;
  const fs::path dir = root_ / split_ / Id06(scene_id);
  bool resumed_with_changes = false;
  resumed_cameras_.clear();
  resumed_gts_.clear();
  resumed_infos_.clear();
  if (fs::exists(dir / "scene_camera.json")) {
    scene = ParseSceneJsons(dir, scene_id);
    // ParseSceneJsons drops a tail of gt entries without camera: the next flush rewrites them.
    resumed_with_changes = true;
    // The entries of the frames kept, as text (keys were checked by ParseSceneJsons).
    for (const auto& [name, entries] :
         {std::pair{"scene_camera.json", &resumed_cameras_},
          std::pair{"scene_gt.json", &resumed_gts_}, std::pair{"scene_gt_info.json", &resumed_infos_}}) {
      if (!fs::exists(dir / name)) continue;
      const json content = ParseJsonFile(dir / name);
      for (const auto& [key, value] : content.items()) {
        const int im_id = std::stoi(key);
        if (scene.cameras.count(im_id)) (*entries)[im_id] = value.dump();
      }
    }
  }
  // Clean what an interrupted run left: our temporaries and images no JSON claims.
  RemoveAtomicTemporaries(dir);
  int orphans = 0;
  for (const char* folder : {"rgb", "depth", "mask", "mask_visib"}) {
    RemoveAtomicTemporaries(dir / folder);
    std::error_code ec;
    if (!fs::is_directory(dir / folder, ec)) continue;
    const bool is_mask = folder[0] == 'm';
    std::vector<fs::path> remove;
    for (const auto& entry : fs::directory_iterator(dir / folder, ec)) {
      const std::string name = entry.path().filename().string();
      int im_id = -1, gt_id = -1;
      if (is_mask) {
        if (name.size() != 17 || name[6] != '_' || !name.ends_with(".png")) continue;
        im_id = std::atoi(name.substr(0, 6).c_str());
        gt_id = std::atoi(name.substr(7, 6).c_str());
      } else {
        if (name.size() != 10 || !name.ends_with(".png")) continue;
        im_id = std::atoi(name.substr(0, 6).c_str());
      }
      if (name != (is_mask ? MaskName(im_id, gt_id) : ImageName(im_id))) continue;
      const auto gt = scene.gt.find(im_id);
      const bool claimed =
          scene.cameras.count(im_id) &&
          (!is_mask || (gt != scene.gt.end() && gt_id < int(gt->second.size())));
      if (!claimed) remove.push_back(entry.path());
    }
    for (const auto& path : remove) orphans += fs::remove(path, ec) ? 1 : 0;
  }
  if (resumed_with_changes || orphans > 0)
    spdlog::log(orphans > 0 ? spdlog::level::info : spdlog::level::debug,
                "resuming {} after image {} ({} unrecorded images removed)", dir.string(),
                scene.cameras.empty() ? -1 : scene.cameras.rbegin()->first, orphans);
  scene_ = std::move(scene);
  resumed_dirty_ = resumed_with_changes;
}

int BopWriter::NextImageId() const {
  POSEBENCH_CHECK(scene_) << "BeginScene first";
  return scene_->cameras.empty() ? 0 : scene_->cameras.rbegin()->first + 1;
}

int BopWriter::FrameCount() const {
  POSEBENCH_CHECK(scene_) << "BeginScene first";
  return static_cast<int>(scene_->cameras.size());
}

int BopWriter::AddFrame(const BopFrame& frame) {
  POSEBENCH_CHECK(scene_) << "BeginScene before AddFrame";
  const int im_id = frame.im_id < 0 ? NextImageId() : frame.im_id;
  POSEBENCH_CHECK(im_id <= 999999) << "im_id " << im_id << " out of range";
  POSEBENCH_CHECK(!scene_->cameras.count(im_id))
      << "image " << im_id << " of " << SceneDir() << " is already recorded";
  frame.intrinsics.Check();
  const cv::Size size(frame.intrinsics.width_px, frame.intrinsics.height_px);
  POSEBENCH_CHECK(frame.color_bgr.empty() ||
                  (frame.color_bgr.type() == CV_8UC3 && frame.color_bgr.size() == size))
      << "color must be CV_8UC3 of the intrinsics' size";
  POSEBENCH_CHECK(frame.depth_m.empty() ||
                  (frame.depth_m.type() == CV_32FC1 && frame.depth_m.size() == size))
      << "depth must be CV_32F of the intrinsics' size";
  POSEBENCH_CHECK(frame.gt_info.size() == frame.gt.size())
      << frame.gt_info.size() << " gt_info for " << frame.gt.size() << " gt";
  for (const auto* masks : {&frame.masks, &frame.masks_visib}) {
    POSEBENCH_CHECK(masks->empty() || masks->size() == frame.gt.size())
        << masks->size() << " masks for " << frame.gt.size() << " gt";
    for (const cv::Mat& mask : *masks)
      POSEBENCH_CHECK(mask.type() == CV_8UC1 && mask.size() == size)
          << "masks must be CV_8U of the intrinsics' size";
  }
  for (const auto& gt : frame.gt) POSEBENCH_CHECK(gt.obj_id >= 0) << "obj_id " << gt.obj_id;

  // Images first: a frame is recorded (and later flushed) only once all of them are there.
  // Encoding is most of a frame's writing cost, so the images are encoded and written in
  // parallel, each task its own file.
  const fs::path dir = SceneDir();
  std::vector<std::pair<fs::path, std::function<cv::Mat()>>> images;
  if (!frame.color_bgr.empty())
    images.emplace_back(dir / "rgb" / ImageName(im_id), [&] { return frame.color_bgr; });
  if (!frame.depth_m.empty()) {
    images.emplace_back(dir / "depth" / ImageName(im_id), [&] {
      return DepthToPng16(frame.depth_m, options_.depth_scale_mm);
    });
  }
  for (const auto& [masks, folder] : {std::pair{&frame.masks, "mask"},
                                      std::pair{&frame.masks_visib, "mask_visib"}}) {
    for (size_t gt_id = 0; gt_id < masks->size(); ++gt_id) {
      const cv::Mat& mask = (*masks)[gt_id];
      images.emplace_back(dir / folder / MaskName(im_id, int(gt_id)), [&mask] {
        cv::Mat binary;
        cv::compare(mask, 0, binary, cv::CMP_GT);  // 0/255 whatever the caller used
        return binary;
      });
    }
  }
  std::set<fs::path> folders;  // created here, not by racing tasks
  for (const auto& image : images) folders.insert(image.first.parent_path());
  for (const fs::path& folder : folders) {
    std::error_code ec;
    fs::create_directories(folder, ec);
    if (ec) throw InputError(folder, "cannot create folder: " + ec.message());
  }
  ParallelFor(static_cast<int>(images.size()), ResolveThreadCount(options_.threads), [&](int i) {
    WriteFileAtomically(images[i].first, EncodePng(images[i].second()));
  });

  // camera.json at the root, BOP's dataset-wide camera, from the first frame written.
  const fs::path camera_path = root_ / "camera.json";
  if (!fs::exists(camera_path)) {
    json camera;
    camera["fx"] = frame.intrinsics.fx;
    camera["fy"] = frame.intrinsics.fy;
    camera["cx"] = frame.intrinsics.cx;
    camera["cy"] = frame.intrinsics.cy;
    camera["width"] = frame.intrinsics.width_px;
    camera["height"] = frame.intrinsics.height_px;
    camera["depth_scale"] = options_.depth_scale_mm;
    std::vector<std::pair<std::string, json>> entries;
    for (const auto& [key, value] : camera.items()) entries.emplace_back(key, value);
    WriteFileAtomically(camera_path, DumpSaveJson(entries));
  }

  scene_->cameras[im_id] =
      BopSceneCamera{frame.intrinsics, options_.depth_scale_mm, frame.cam_from_world};
  scene_->gt[im_id] = frame.gt;
  scene_->gt_info[im_id] = frame.gt_info;
  if (++unflushed_frames_ >= options_.frames_per_flush) Flush();
  return im_id;
}

void BopWriter::Flush() {
  if (!scene_ || (unflushed_frames_ == 0 && !resumed_dirty_)) return;
  std::map<int, json> cameras, gts, infos;
  // A resumed frame's entry as it was read; any other from what AddFrame recorded.
  const auto entry = [](const std::map<int, std::string>& resumed, int im_id, auto make) {
    const auto it = resumed.find(im_id);
    return it == resumed.end() ? make() : json::parse(it->second);
  };
  for (const auto& [im_id, camera] : scene_->cameras)
    cameras[im_id] = entry(resumed_cameras_, im_id, [&] { return CameraJson(camera); });
  for (const auto& [im_id, gt] : scene_->gt)
    gts[im_id] = entry(resumed_gts_, im_id, [&] { return GroundTruthJson(gt); });
  for (const auto& [im_id, info] : scene_->gt_info)
    infos[im_id] = entry(resumed_infos_, im_id, [&] { return GroundTruthInfoJson(info); });
  const fs::path dir = SceneDir();
  // scene_camera.json last: its keys are the frames a reader takes (see the header).
  WriteFilesAtomically({{dir / "scene_gt_info.json", DumpBopJson(infos)},
                        {dir / "scene_gt.json", DumpBopJson(gts)},
                        {dir / "scene_camera.json", DumpBopJson(cameras)}});
  unflushed_frames_ = 0;
  resumed_dirty_ = false;
}

// ---------------------------------------------------------------------------------------------
// BopReader.

BopReader::BopReader(fs::path root) : root_(std::move(root)) {
  std::error_code ec;
  if (!fs::is_directory(root_, ec)) throw InputError(root_, "not a dataset folder");
}

fs::path BopReader::SceneDir(const std::string& split, int scene_id) const {
  return root_ / split / Id06(scene_id);
}

fs::path BopReader::ModelPath(int obj_id) const {
  return root_ / "models" / ("obj_" + Id06(obj_id) + ".ply");
}

std::map<int, BopModelInfo> BopReader::ReadModelsInfo() const {
  return ParseModelsInfo(root_ / "models" / "models_info.json");
}

std::vector<int> BopReader::ObjectIds() const {
  std::vector<int> ids;
  for (const auto& [obj_id, info] : ReadModelsInfo()) ids.push_back(obj_id);
  return ids;
}

Mesh BopReader::ReadModel(int obj_id) const {
  const fs::path path = ModelPath(obj_id);
  if (!fs::exists(path)) throw InputError(path, "missing");
  return ReadBopPly(path, 1.0 / kMmPerM);
}

std::map<int, BopModelSource> BopReader::ReadModelSources() const {
  const fs::path path = root_ / "posebench.json";
  if (!fs::exists(path)) return {};
  return ParseModelSources(ParseJsonFile(path), path);
}

std::string BopReader::ReadPosebenchJson() const {
  const fs::path path = root_ / "posebench.json";
  return fs::exists(path) ? ReadFileContents(path) : std::string();
}

std::vector<int> BopReader::SceneIds(const std::string& split) const {
  std::vector<int> ids;
  std::error_code ec;
  if (!fs::is_directory(root_ / split, ec)) return ids;
  for (const auto& entry : fs::directory_iterator(root_ / split, ec)) {
    if (!entry.is_directory(ec)) continue;
    const std::string name = entry.path().filename().string();
    if (name.empty() || !std::all_of(name.begin(), name.end(),
                                     [](unsigned char c) { return std::isdigit(c); }))
      continue;
    ids.push_back(std::atoi(name.c_str()));
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

BopScene BopReader::ReadScene(const std::string& split, int scene_id) const {
  const fs::path dir = SceneDir(split, scene_id);
  BopScene scene = ParseSceneJsons(dir, scene_id);
  std::optional<cv::Size> dataset_size;
  bool dataset_size_read = false;
  for (auto& [im_id, camera] : scene.cameras) {
    std::optional<cv::Size> size = PngSize(dir / "rgb" / ImageName(im_id));
    if (!size) size = PngSize(dir / "depth" / ImageName(im_id));
    if (!size && fs::exists(dir / "rgb" / (Id06(im_id) + ".jpg")))
      size = ReadImage(dir / "rgb" / (Id06(im_id) + ".jpg"), cv::IMREAD_UNCHANGED).size();
    if (!size) {
      if (!dataset_size_read) {
        dataset_size_read = true;
        const fs::path camera_path = root_ / "camera.json";
        if (fs::exists(camera_path)) {
          const json content = ParseJsonFile(camera_path);
          const JsonField top(content, camera_path, "");
          dataset_size = cv::Size(top.Get("width").Int(), top.Get("height").Int());
        }
      }
      size = dataset_size;
    }
    if (!size)
      throw InputError(dir / "scene_camera.json",
                       "key '" + std::to_string(im_id) +
                           "': no rgb or depth PNG and no camera.json to give the image size");
    camera.intrinsics.width_px = size->width;
    camera.intrinsics.height_px = size->height;
  }
  return scene;
}

BopFrame BopReader::ReadFrame(const std::string& split, const BopScene& scene, int im_id,
                              const BopFrameParts& parts) const {
  const fs::path dir = SceneDir(split, scene.scene_id);
  const auto camera = scene.cameras.find(im_id);
  if (camera == scene.cameras.end())
    throw InputError(dir / "scene_camera.json", "no image " + std::to_string(im_id));
  BopFrame frame;
  frame.im_id = im_id;
  frame.intrinsics = camera->second.intrinsics;
  frame.cam_from_world = camera->second.cam_from_world;
  if (scene.gt.count(im_id)) frame.gt = scene.gt.at(im_id);
  if (scene.gt_info.count(im_id)) frame.gt_info = scene.gt_info.at(im_id);
  const cv::Size size(frame.intrinsics.width_px, frame.intrinsics.height_px);
  auto check_size = [&](const cv::Mat& image, const fs::path& path) {
    if (image.size() != size)
      throw InputError(path, "is " + std::to_string(image.cols) + "x" +
                                 std::to_string(image.rows) + ", the frame " +
                                 std::to_string(size.width) + "x" + std::to_string(size.height));
  };
  if (parts.color) {
    fs::path path = dir / "rgb" / ImageName(im_id);
    if (!fs::exists(path)) path = dir / "rgb" / (Id06(im_id) + ".jpg");
    if (fs::exists(path)) {
      frame.color_bgr = ReadImage(path, cv::IMREAD_COLOR);
      check_size(frame.color_bgr, path);
    }
  }
  if (parts.depth) {
    const fs::path path = dir / "depth" / ImageName(im_id);
    if (fs::exists(path)) {
      const cv::Mat units = ReadImage(path, cv::IMREAD_ANYDEPTH);
      check_size(units, path);
      if (units.type() != CV_16UC1 && units.type() != CV_8UC1)
        throw InputError(path, "expected a 16-bit single-channel depth image");
      units.convertTo(frame.depth_m, CV_32F, camera->second.depth_scale_mm / kMmPerM);
    }
  }
  if (parts.masks) {
    for (const auto& [folder, masks] :
         {std::pair{"mask", &frame.masks}, std::pair{"mask_visib", &frame.masks_visib}}) {
      for (size_t gt_id = 0; gt_id < frame.gt.size(); ++gt_id) {
        const fs::path path = dir / folder / MaskName(im_id, int(gt_id));
        if (!fs::exists(path)) {
          if (gt_id == 0) break;  // this dataset has no such masks
          throw InputError(path, "missing (the other masks of the image exist)");
        }
        cv::Mat mask = ReadImage(path, cv::IMREAD_GRAYSCALE);
        check_size(mask, path);
        masks->push_back(mask);
      }
    }
  }
  return frame;
}

}  // namespace posebench
