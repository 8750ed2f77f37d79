#include "core/io/mesh_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/mesh_loaders.h"
#include "core/io/ply.h"
#include "core/pose.h"
#include "core/util.h"

namespace posebench {
namespace {

std::string LowerSuffix(const std::filesystem::path& path) {
  std::string suffix = path.extension().string();
  std::transform(suffix.begin(), suffix.end(), suffix.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return suffix;
}

bool StartsWith(const std::string& text, const std::string& prefix) {
  return text.size() >= prefix.size() && text.compare(0, prefix.size(), prefix) == 0;
}

// What the first bytes say the content is; empty when they do not say.
std::string SniffContent(const std::string& head, std::uintmax_t file_size) {
  if (StartsWith(head, "glTF")) return "GLB";
  if (StartsWith(head, "ply\n") || StartsWith(head, "ply\r\n")) return "PLY";
  if (StartsWith(head, "Kaydara FBX Binary")) return "FBX";
  if (StartsWith(head, "\x89PNG") || StartsWith(head, "\xFF\xD8\xFF")) return "image";
  if (StartsWith(head, "\x28\xB5\x2F\xFD") || StartsWith(head, "PK\x03\x04") ||
      StartsWith(head, "\x1F\x8B"))
    return "archive";
  size_t i = 0;
  if (StartsWith(head, "\xEF\xBB\xBF")) i = 3;  // UTF-8 byte order mark
  while (i < head.size() && std::isspace(static_cast<unsigned char>(head[i]))) ++i;
  const std::string text = head.substr(i);
  if (StartsWith(text, "{")) return "glTF";
  if (StartsWith(text, "<?xml") || StartsWith(text, "<COLLADA")) return "DAE";
  if (StartsWith(text, "solid")) return "STL";
  if (StartsWith(text, "; FBX")) return "FBX";  // ASCII FBX opens with a comment naming itself
  const bool binary = std::any_of(head.begin(), head.end(), [](char c) { return c == '\0'; });
  // Binary STL: an 80-byte header, a triangle count, 50 bytes per triangle.
  if (binary && head.size() >= 84) {
    std::uint32_t count;
    std::copy_n(head.data() + 80, 4, reinterpret_cast<char*>(&count));
    if (file_size == 84 + 50ull * count) return "STL";
  }
  if (!binary) {
    // OBJ: lines of statements it knows (v, vt, vn, f, o, g, s, usemtl, mtllib, #).
    static const std::array<const char*, 10> kObjStarts = {"v ", "vt ", "vn ",     "f ",      "o ",
                                                           "g ", "s ",  "usemtl ", "mtllib ", "#"};
    if (std::any_of(kObjStarts.begin(), kObjStarts.end(),
                    [&](const char* s) { return StartsWith(text, s); }))
      return "OBJ";
  }
  return binary ? "binary" : "";
}

// OFF: a header line (OFF, COFF, NOFF, ...), then "vertices faces edges" (on the same line or the
// next); a vertex takes at least "0 0 0\n", a face "3 0 1 2\n". assimp believes the counts.
void CheckOffDeclaredSize(const std::filesystem::path& path) {
  std::error_code ec;
  const std::uintmax_t file_size = std::filesystem::file_size(path, ec);
  std::ifstream in(path, std::ios::binary);
  if (ec || !in) throw InputError(path, "cannot open for reading");
  std::vector<std::string> words;
  std::string line;
  for (int lines = 0; words.size() < 3 && lines < 64 && std::getline(in, line); ++lines) {
    line = line.substr(0, line.find('#'));
    std::istringstream tokens(line);
    for (std::string word; tokens >> word;) words.push_back(word);
    if (!words.empty() && words[0].find("OFF") != std::string::npos) words.erase(words.begin());
  }
  if (words.size() < 2) return;  // no counts: assimp will say what is wrong
  auto count = [&](const std::string& word, const char* what) {
    if (word.empty() || word.find_first_not_of("0123456789") != std::string::npos ||
        word.size() > 18)
      throw InputError(
          path, std::string("the OFF header's ") + what + " count '" + word + "' is not a number");
    return std::stoull(word);
  };
  const std::uintmax_t vertices = count(words[0], "vertex");
  const std::uintmax_t faces = count(words[1], "face");
  if (vertices > (file_size + 1) / 6 || faces > (file_size + 1) / 8 ||
      vertices * 6 + faces * 8 > file_size + 1)
    throw InputError(path, "the OFF header declares " + std::to_string(vertices) +
                               " vertices and " + std::to_string(faces) +
                               " faces, more than the file's " + std::to_string(file_size) +
                               " bytes can hold");
}

// The MTL files an OBJ names: assimp crashes (SIGSEGV) on one whose statements come before any
// newmtl, so each is read first.
void CheckObjMaterialFiles(const std::filesystem::path& path) {
  std::ifstream obj(path, std::ios::binary);
  std::string line;
  while (std::getline(obj, line)) {
    if (!StartsWith(line, "mtllib")) continue;
    std::istringstream names(line.substr(6));
    for (std::string name; names >> name;) {
      const std::filesystem::path mtl = path.parent_path() / name;
      std::ifstream in(mtl, std::ios::binary);
      if (!in) continue;  // assimp goes on without it, as viewers do
      std::string statement;
      for (int number = 1; std::getline(in, statement); ++number) {
        std::istringstream words(statement);
        std::string keyword;
        if (!(words >> keyword) || keyword[0] == '#') continue;
        if (keyword == "newmtl") break;
        throw InputError(mtl, "line " + std::to_string(number) + ": '" + keyword +
                                  "' before any newmtl (named by " + path.string() + ")");
      }
    }
  }
}

}  // namespace

namespace internal {

void CheckVertexPositions(const std::filesystem::path& path, const Mesh& mesh_in_file_units,
                          double scale) {
  for (size_t i = 0; i < mesh_in_file_units.positions_m.size(); ++i) {
    const Eigen::Vector3f& p = mesh_in_file_units.positions_m[i];
    if (!p.allFinite())
      throw InputError(path, "vertex " + std::to_string(i) + " has a NaN or infinite coordinate");
    // In double: the scaled coordinate may overflow float.
    const std::string reason = ImplausiblePositionReason(p.cast<double>() * scale);
    if (!reason.empty())
      throw InputError(path, "vertex " + std::to_string(i) +
                                 (scale != 1.0 ? " (scaled by " + FormatNumber(scale) + ")" : "") +
                                 " " + reason + ": no object is that large");
  }
}

}  // namespace internal

void MeshLoadOptions::Check() const {
  if (!std::isfinite(scale) || scale <= 0)
    throw InputError("--scale: must be a positive finite number, got " + std::to_string(scale));
  if (scale > 1e6 || scale < 1e-9)
    throw InputError("--scale: " + std::to_string(scale) + " is not a plausible unit scale");
}

std::string DetectMeshFormat(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (!std::filesystem::exists(status)) throw InputError(path, "no such file");
  if (std::filesystem::is_directory(status))
    throw InputError(path, "is a directory, not a mesh file");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw InputError(path, "cannot read its size: " + ec.message());
  if (size == 0) throw InputError(path, "file is empty");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open for reading");
  std::string head(512, '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(in.gcount()));

  static const std::map<std::string, std::string> kSuffixFormats = {
      {".glb", "GLB"}, {".gltf", "glTF"}, {".ply", "PLY"}, {".obj", "OBJ"},
      {".stl", "STL"}, {".dae", "DAE"},   {".fbx", "FBX"}};
  const std::string suffix = LowerSuffix(path);
  const std::string content = SniffContent(head, size);
  if (content == "image" || content == "archive")
    throw InputError(path, "content is " +
                               std::string(content == "image" ? "an image" : "an archive") +
                               ", not a mesh");
  const auto it = kSuffixFormats.find(suffix);
  if (it == kSuffixFormats.end()) {
    if (!content.empty() && content != "binary") return content;
    return "assimp" + suffix;  // a format only assimp knows (3ds, off, x, ...): let it try
  }
  const std::string& claimed = it->second;
  if (content.empty()) {
    // Text that no sniffer recognizes; only OBJ is loose enough to be one.
    if (claimed == "OBJ") return claimed;
    throw InputError(path, "content is not " + claimed + " (the suffix " + suffix + " says it is)");
  }
  if (content == "binary") {
    if (claimed == "FBX" || claimed == "STL") return claimed;  // assimp will tell if not
    throw InputError(path, "content is not " + claimed + " (the suffix " + suffix + " says it is)");
  }
  if (content != claimed)
    throw InputError(
        path, "content is " + content + ", not " + claimed + " as the suffix " + suffix + " says");
  return claimed;
}

Mesh LoadMesh(const std::filesystem::path& path, const MeshLoadOptions& options) {
  options.Check();
  const std::string format = DetectMeshFormat(path);
  // A PLY is read by posebench's own strict reader first (its header's counts checked against
  // the file's size): assimp believes lying counts and allocates or loops for ever, and aborts on
  // some broken bodies. assimp then loads it (the meshes stay what they were).
  if (format == "PLY") ReadBopPly(path, 1.0);
  if (format == "assimp.off") CheckOffDeclaredSize(path);
  if (format == "OBJ") CheckObjMaterialFiles(path);
  Mesh mesh = (format == "GLB" || format == "glTF") ? internal::LoadGltfMesh(path, format == "GLB")
                                                    : internal::LoadAssimpMesh(path);
  mesh.source_path = path;
  mesh.format = format;
  if (mesh.triangles.empty()) throw InputError(path, "has no triangles");
  internal::CheckVertexPositions(path, mesh, options.scale);
  for (const auto& uv : mesh.uvs)
    if (!uv.allFinite()) throw InputError(path, "has a NaN or infinite texture coordinate");
  if (options.scale != 1.0)
    for (auto& p : mesh.positions_m) p *= static_cast<float>(options.scale);
  if (mesh.normals.size() != mesh.positions_m.size()) mesh.ComputeVertexNormals();
  for (auto& n : mesh.normals)
    if (!n.allFinite() || n.squaredNorm() < 0.5f) n = Eigen::Vector3f::UnitZ();
  try {
    mesh.CheckConsistent();
  } catch (const CheckError& e) {
    throw InputError(path, std::string("inconsistent mesh data: ") + e.what());
  }
  return mesh;
}

}  // namespace posebench
