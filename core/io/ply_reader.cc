#include "core/io/ply.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <system_error>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/io/image_file.h"
#include "core/io/mesh_loaders.h"

namespace posebench {

namespace fs = std::filesystem;

namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<PlyType> ParsePlyType(const std::string& name) {
  static const std::map<std::string, PlyType> kTypes = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  const auto it = kTypes.find(name);
  if (it == kTypes.end()) return std::nullopt;
  return it->second;
}

int PlyTypeSize(PlyType type) {
  switch (type) {
    case PlyType::kInt8:
    case PlyType::kUint8:
      return 1;
    case PlyType::kInt16:
    case PlyType::kUint16:
      return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32:
      return 4;
    case PlyType::kFloat64:
      return 8;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

// Reads values of a PLY body, ascii or binary, from a byte buffer.
class PlyBodyReader {
 public:
  PlyBodyReader(const std::string& bytes, size_t offset, int format, const fs::path& path)
      : bytes_(bytes), offset_(offset), format_(format), path_(path) {}

  double Read(PlyType type, const std::string& where) {
    if (format_ == 0) return ReadAscii(where);
    const int size = PlyTypeSize(type);
    if (offset_ + size > bytes_.size()) throw InputError(path_, where + ": the file ends early");
    unsigned char raw[8];
    std::memcpy(raw, bytes_.data() + offset_, size);
    offset_ += size;
    if (format_ == 2) std::reverse(raw, raw + size);
    switch (type) {
      case PlyType::kInt8:
        return Cast<std::int8_t>(raw);
      case PlyType::kUint8:
        return Cast<std::uint8_t>(raw);
      case PlyType::kInt16:
        return Cast<std::int16_t>(raw);
      case PlyType::kUint16:
        return Cast<std::uint16_t>(raw);
      case PlyType::kInt32:
        return Cast<std::int32_t>(raw);
      case PlyType::kUint32:
        return Cast<std::uint32_t>(raw);
      case PlyType::kFloat32:
        return Cast<float>(raw);
      case PlyType::kFloat64:
        return Cast<double>(raw);
    }
    return 0;
  }

 private:
  template <typename T>
  static double Cast(const unsigned char* raw) {
    T value;
    std::memcpy(&value, raw, sizeof(T));
    return static_cast<double>(value);
  }

  double ReadAscii(const std::string& where) {
    while (offset_ < bytes_.size() && std::isspace(static_cast<unsigned char>(bytes_[offset_])))
      ++offset_;
    const size_t begin = offset_;
    while (offset_ < bytes_.size() && !std::isspace(static_cast<unsigned char>(bytes_[offset_])))
      ++offset_;
    if (begin == offset_) throw InputError(path_, where + ": the file ends early");
    double value = 0;
    const auto result = std::from_chars(bytes_.data() + begin, bytes_.data() + offset_, value);
    if (result.ec != std::errc() || result.ptr != bytes_.data() + offset_)
      throw InputError(path_,
                       where + ": '" + bytes_.substr(begin, offset_ - begin) + "' is not a number");
    return value;
  }

  const std::string& bytes_;
  size_t offset_;
  int format_;  // 0 ascii, 1 binary little endian, 2 binary big endian
  const fs::path& path_;
};

// What a PLY header declares; body_offset is where the body starts in the bytes parsed.
struct PlyHeader {
  int format = -1;  // 0 ascii, 1 binary little endian, 2 binary big endian
  std::string texture_file;
  std::vector<PlyElement> elements;
  size_t body_offset = 0;
};

// Parses the header at the start of bytes (which hold at least the header).
PlyHeader ParsePlyHeader(const std::string& bytes, const fs::path& path) {
  size_t offset = 0;
  auto next_line = [&]() -> std::optional<std::string> {
    if (offset >= bytes.size()) return std::nullopt;
    size_t end = bytes.find('\n', offset);
    if (end == std::string::npos) end = bytes.size();
    std::string line = bytes.substr(offset, end - offset);
    offset = end + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  };
  if (next_line() != "ply") throw InputError(path, "not a PLY file (no 'ply' magic)");
  PlyHeader header;
  int& format = header.format;
  std::string& texture_file = header.texture_file;
  std::vector<PlyElement>& elements = header.elements;
  for (;;) {
    const std::optional<std::string> line = next_line();
    if (!line) throw InputError(path, "the header has no end_header");
    std::istringstream words(*line);
    std::string keyword;
    words >> keyword;
    if (keyword == "end_header") break;
    if (keyword == "format") {
      std::string name;
      words >> name;
      if (name == "ascii")
        format = 0;
      else if (name == "binary_little_endian")
        format = 1;
      else if (name == "binary_big_endian")
        format = 2;
      else
        throw InputError(path, "unknown PLY format '" + name + "'");
    } else if (keyword == "comment") {
      std::string word;
      words >> word;
      if (word == "TextureFile") words >> texture_file;  // as load_ply: the last word
    } else if (keyword == "element") {
      PlyElement element;
      long long count = -1;
      words >> element.name >> count;
      if (!words || count < 0) throw InputError(path, "bad header line '" + *line + "'");
      element.count = static_cast<size_t>(count);
      elements.push_back(element);
    } else if (keyword == "property") {
      if (elements.empty()) throw InputError(path, "property before any element");
      PlyProperty property;
      std::string type;
      words >> type;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type >> property.name;
        const auto count_parsed = ParsePlyType(count_type);
        const auto item_parsed = ParsePlyType(item_type);
        if (!count_parsed || !item_parsed)
          throw InputError(path, "unknown property type in '" + *line + "'");
        property.is_list = true;
        property.count_type = *count_parsed;
        property.type = *item_parsed;
      } else {
        words >> property.name;
        const auto parsed = ParsePlyType(type);
        if (!parsed) throw InputError(path, "unknown property type in '" + *line + "'");
        property.type = *parsed;
      }
      if (property.name.empty()) throw InputError(path, "bad header line '" + *line + "'");
      elements.back().properties.push_back(property);
    } else if (keyword != "obj_info" && !keyword.empty()) {
      throw InputError(path, "unknown header line '" + *line + "'");
    }
  }
  if (format < 0) throw InputError(path, "the header has no format line");
  header.body_offset = std::min(offset, bytes.size());
  return header;
}

// The fewest body bytes an element's items can take: each property one byte (binary: its size;
// a list its count) and, in ascii, a separator after each value (the last may be missing).
void CheckDeclaredCounts(const PlyHeader& header, std::uintmax_t body_bytes, const fs::path& path) {
  std::uintmax_t budget = body_bytes + 1;
  for (const PlyElement& element : header.elements) {
    std::uintmax_t item_bytes = 0;
    for (const PlyProperty& property : element.properties)
      item_bytes += header.format == 0
                        ? 2
                        : PlyTypeSize(property.is_list ? property.count_type : property.type);
    if (element.count == 0) continue;
    // Items without properties take no bytes: any count would fit, and a reader would loop over
    // them for ever (4294967295 of them took minutes).
    if (item_bytes == 0)
      throw InputError(path, "the header declares " + std::to_string(element.count) + " " +
                                 element.name + " items without any property");
    if (element.count > budget / item_bytes)
      throw InputError(path, "the header declares " + std::to_string(element.count) + " " +
                                 element.name + " items, more than the file's " +
                                 std::to_string(body_bytes) + " body bytes can hold");
    budget -= element.count * item_bytes;
  }
}

}  // namespace

void CheckPlyDeclaredSize(const fs::path& path) {
  std::error_code ec;
  const std::uintmax_t file_size = fs::file_size(path, ec);
  if (ec) throw InputError(path, "cannot read its size: " + ec.message());
  // A header is a few hundred bytes; one longer than this is not a mesh's.
  constexpr size_t kMaxHeaderBytes = 1 << 20;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open for reading");
  std::string head(std::min<std::uintmax_t>(file_size, kMaxHeaderBytes), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));
  const PlyHeader header = ParsePlyHeader(head, path);
  CheckDeclaredCounts(header, file_size - header.body_offset, path);
}

Mesh ReadBopPly(const fs::path& path, double meters_per_unit) {
  const std::string bytes = ReadFileContents(path);
  const PlyHeader header = ParsePlyHeader(bytes, path);
  CheckDeclaredCounts(header, bytes.size() - header.body_offset, path);
  const int format = header.format;
  const std::string& texture_file = header.texture_file;
  const std::vector<PlyElement>& elements = header.elements;
  const size_t offset = header.body_offset;

  Mesh mesh;
  mesh.source_path = path;
  mesh.format = "PLY";
  bool has_normals = false, has_colors = false, has_uvs = false;
  PlyBodyReader reader(bytes, offset, format, path);
  for (const PlyElement& element : elements) {
    const bool is_vertex = element.name == "vertex";
    const bool is_face = element.name == "face";
    std::map<std::string, int> slot;  // property name -> index
    for (size_t i = 0; i < element.properties.size(); ++i)
      slot[element.properties[i].name] = static_cast<int>(i);
    auto has = [&](std::initializer_list<const char*> names) {
      for (const char* name : names)
        if (!slot.count(name)) return false;
      return true;
    };
    if (is_vertex) {
      if (!has({"x", "y", "z"})) throw InputError(path, "the vertex element has no x, y, z");
      has_normals = has({"nx", "ny", "nz"});
      has_colors = has({"red", "green", "blue"});
      has_uvs = has({"texture_u", "texture_v"}) || has({"s", "t"});
    }
    const std::string uv_u = slot.count("texture_u") ? "texture_u" : "s";
    const std::string uv_v = slot.count("texture_v") ? "texture_v" : "t";
    std::vector<double> values(element.properties.size());
    std::vector<double> indices;
    for (size_t item = 0; item < element.count; ++item) {
      const std::string where = element.name + " " + std::to_string(item);
      indices.clear();
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (!property.is_list) {
          values[p] = reader.Read(property.type, where);
          continue;
        }
        const double count = reader.Read(property.count_type, where);
        if (count < 0 || count != std::floor(count) || count > 1e6)
          throw InputError(path, where + ": bad list length");
        const bool keep =
            is_face && (property.name == "vertex_indices" || property.name == "vertex_index");
        for (int k = 0; k < int(count); ++k) {
          const double value = reader.Read(property.type, where);
          if (keep) indices.push_back(value);
        }
      }
      if (is_vertex) {
        auto get = [&](const std::string& name) { return values[slot.at(name)]; };
        mesh.positions_m.emplace_back(float(get("x") * meters_per_unit),
                                      float(get("y") * meters_per_unit),
                                      float(get("z") * meters_per_unit));
        if (has_normals) {
          Eigen::Vector3f normal(float(get("nx")), float(get("ny")), float(get("nz")));
          if (normal.norm() > 0) normal.normalize();
          mesh.normals.push_back(normal);
        }
        if (has_colors) {
          // Integer color types are 0..255; float ones are taken as 0..1.
          const bool bytes01 = element.properties[slot.at("red")].type != PlyType::kFloat32 &&
                               element.properties[slot.at("red")].type != PlyType::kFloat64;
          const float scale = bytes01 ? 1.0f / 255.0f : 1.0f;
          mesh.vertex_colors.emplace_back(float(get("red")) * scale, float(get("green")) * scale,
                                          float(get("blue")) * scale);
        }
        if (has_uvs) mesh.uvs.emplace_back(float(get(uv_u)), float(1.0 - get(uv_v)));
      } else if (is_face) {
        // assimp's triangulation asserts on faces of fewer than 3 vertices (SIGABRT).
        if (indices.size() < 3)
          throw InputError(path, where + ": a face of " + std::to_string(indices.size()) +
                                     " vertices (at least 3 are needed)");
        for (double index : indices)
          if (index < 0 || index >= double(mesh.positions_m.size()) || index != std::floor(index))
            throw InputError(path,
                             where + ": vertex index " + std::to_string(index) + " out of range");
        // Polygons are fanned into triangles (BOP's models are all triangles already).
        for (size_t k = 1; k + 1 < indices.size(); ++k)
          mesh.triangles.push_back({std::uint32_t(indices[0]), std::uint32_t(indices[k]),
                                    std::uint32_t(indices[k + 1])});
      }
    }
  }
  if (mesh.positions_m.empty()) throw InputError(path, "no vertices");
  internal::CheckVertexPositions(path, mesh, 1.0);  // already in meters
  if (!has_normals) mesh.ComputeVertexNormals();
  mesh.triangle_materials.assign(mesh.triangles.size(), 0);
  Material material;
  material.name = "ply";
  if (!texture_file.empty()) {
    const fs::path texture_path = path.parent_path() / texture_file;
    if (!fs::exists(texture_path))
      throw InputError(texture_path, "texture image named by " + path.string() + " is missing");
    material.base_color_bgr = ReadImage(texture_path, cv::IMREAD_COLOR);
    material.texture_source = texture_path.string();
  }
  mesh.materials.push_back(material);
  mesh.CheckConsistent();
  return mesh;
}

}  // namespace posebench
