#include "tests/fuzz/mutator.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <sstream>

#include <nlohmann/json.hpp>

namespace posebench::fuzz {
namespace {

using Json = nlohmann::ordered_json;

// Stand-ins put into a JSON tree and replaced in its dump: nlohmann cannot hold 1e999, a
// duplicated key or 100000 nested brackets, so those are spliced into the text.
constexpr const char* kNumberMark = "@@FUZZ_NUMBER@@";
constexpr const char* kDuplicateMark = "@@FUZZ_DUPLICATE@@";
constexpr const char* kNestingMark = "@@FUZZ_NESTING@@";

std::uint64_t LoadLe(const std::string& bytes, std::size_t at, int size) {
  std::uint64_t value = 0;
  for (int i = size - 1; i >= 0; --i)
    value = value << 8 | static_cast<unsigned char>(bytes[at + i]);
  return value;
}

void StoreLe(std::string& bytes, std::size_t at, int size, std::uint64_t value) {
  for (int i = 0; i < size; ++i) bytes[at + i] = static_cast<char>(value >> (8 * i) & 0xFF);
}

std::uint32_t LoadBe32(const std::string& bytes, std::size_t at) {
  std::uint32_t value = 0;
  for (int i = 0; i < 4; ++i) value = value << 8 | static_cast<unsigned char>(bytes[at + i]);
  return value;
}

void StoreBe32(std::string& bytes, std::size_t at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) bytes[at + i] = static_cast<char>(value >> (8 * (3 - i)) & 0xFF);
}

void ReplaceFirst(std::string& text, const std::string& what, const std::string& with) {
  const std::size_t at = text.find(what);
  if (at != std::string::npos) text.replace(at, what.size(), with);
}

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    lines.push_back(text.substr(begin, end - begin));
    begin = end + 1;
  }
  return lines;
}

std::string JoinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const std::string& line : lines) text.append(line).append("\n");
  return text;
}

std::vector<std::string> SplitWords(const std::string& line) {
  std::istringstream in(line);
  std::vector<std::string> words;
  for (std::string word; in >> word;) words.push_back(word);
  return words;
}

std::string JoinWords(const std::vector<std::string>& words) {
  std::string line;
  for (const std::string& word : words) line.append(line.empty() ? "" : " ").append(word);
  return line;
}

bool StartsWith(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

// Number tokens of a text as (begin, length); with json_strings, none inside "...".
std::vector<std::pair<std::size_t, std::size_t>> NumberTokens(const std::string& text,
                                                              bool json_strings) {
  std::vector<std::pair<std::size_t, std::size_t>> tokens;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (json_strings && c == '"' && (i == 0 || text[i - 1] != '\\')) in_string = !in_string;
    if (in_string) continue;
    const bool starts =
        std::isdigit(static_cast<unsigned char>(c)) ||
        (c == '-' && i + 1 < text.size() && std::isdigit(static_cast<unsigned char>(text[i + 1])));
    const bool after_word = i > 0 && (std::isalnum(static_cast<unsigned char>(text[i - 1])) ||
                                      text[i - 1] == '_' || text[i - 1] == '.');
    if (!starts || after_word) continue;
    std::size_t end = i + 1;
    while (end < text.size() &&
           (std::isdigit(static_cast<unsigned char>(text[end])) || std::strchr(".eE+-", text[end])))
      ++end;
    tokens.emplace_back(i, end - i);
    i = end - 1;
  }
  return tokens;
}

// The key of the JSON member whose value starts at or before `at` ("" when none is near).
std::string PrecedingJsonKey(const std::string& text, std::size_t at) {
  const std::size_t colon = text.rfind("\":", at);
  if (colon == std::string::npos) return "";
  const std::size_t open = text.rfind('"', colon - 1);
  if (open == std::string::npos) return "";
  return text.substr(open + 1, colon - open - 1);
}

// A key an error message would name; ids ("0", "12") and one-letter keys would match anything.
std::string NameableKey(const std::string& key) {
  if (key.size() < 2) return "";
  if (std::all_of(key.begin(), key.end(), [](char c) { return std::isdigit(c); })) return "";
  return key;
}

// The last object key of a JSON pointer that an error could name.
std::string LastKey(const Json::json_pointer& pointer) {
  Json::json_pointer at = pointer;
  while (!at.empty()) {
    const std::string key = NameableKey(at.back());
    if (!key.empty()) return key;
    at.pop_back();
  }
  return "";
}

void CollectPointers(const Json& value, const Json::json_pointer& at,
                     std::vector<Json::json_pointer>& out) {
  // A huge file: its first nodes are enough. A deep one (an earlier mutation nested 100000
  // arrays): a pointer per level would take memory quadratic in the depth.
  if (out.size() > 200000 || at.to_string().size() > 2000) return;
  out.push_back(at);
  if (value.is_object()) {
    for (const auto& item : value.items()) CollectPointers(item.value(), at / item.key(), out);
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) CollectPointers(value[i], at / i, out);
  }
}

// Brackets open at the deepest point of a JSON text (strings ignored).
std::size_t NestingDepth(const std::string& text) {
  std::size_t depth = 0, deepest = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '"' && (i == 0 || text[i - 1] != '\\')) in_string = !in_string;
    if (in_string) continue;
    if (c == '[' || c == '{') deepest = std::max(deepest, ++depth);
    if ((c == ']' || c == '}') && depth > 0) --depth;
  }
  return deepest;
}

// The JSON tree of a text, discarded when it is not JSON or too deep for a tree walk (nlohmann's
// dump recurses: an earlier mutation's 100000 levels would overflow this thread's stack).
Json ParseOrDiscarded(const std::string& text) {
  if (NestingDepth(text) > 200) return Json(Json::value_t::discarded);
  try {
    return Json::parse(text, nullptr, /*allow_exceptions=*/false);
  } catch (...) {
    return Json(Json::value_t::discarded);
  }
}

// PLY: header fields the binary operators need.
struct PlyLayout {
  std::size_t body_offset = 0;
  long long vertices = 0, faces = 0;
  std::size_t vertex_bytes = 0;  // 0 when the vertex element is not all scalars
  int face_count_bytes = 0, face_index_bytes = 0;
  bool valid = false;
};

int PlyTypeBytes(const std::string& type) {
  static const std::array<std::pair<const char*, int>, 16> kSizes = {{{"char", 1},
                                                                      {"uchar", 1},
                                                                      {"int8", 1},
                                                                      {"uint8", 1},
                                                                      {"short", 2},
                                                                      {"ushort", 2},
                                                                      {"int16", 2},
                                                                      {"uint16", 2},
                                                                      {"int", 4},
                                                                      {"uint", 4},
                                                                      {"int32", 4},
                                                                      {"uint32", 4},
                                                                      {"float", 4},
                                                                      {"float32", 4},
                                                                      {"double", 8},
                                                                      {"float64", 8}}};
  for (const auto& [name, bytes] : kSizes)
    if (type == name) return bytes;
  return 0;
}

PlyLayout ParsePlyHeader(const std::string& bytes) {
  PlyLayout layout;
  const std::size_t end = bytes.find("end_header\n");
  if (end == std::string::npos) return layout;
  layout.body_offset = end + std::strlen("end_header\n");
  std::string element;
  bool vertex_scalars = true;
  for (const std::string& line : SplitLines(bytes.substr(0, end))) {
    const auto words = SplitWords(line);
    if (words.size() == 3 && words[0] == "element") {
      element = words[1];
      const long long count = std::atoll(words[2].c_str());
      (element == "vertex" ? layout.vertices : layout.faces) = count;
    } else if (words.size() >= 3 && words[0] == "property") {
      if (element == "vertex") {
        const int size = PlyTypeBytes(words[1]);
        if (words[1] == "list" || size == 0) vertex_scalars = false;
        layout.vertex_bytes += size;
      } else if (element == "face" && words[1] == "list" && words.size() >= 5 &&
                 layout.face_count_bytes == 0) {
        layout.face_count_bytes = PlyTypeBytes(words[2]);
        layout.face_index_bytes = PlyTypeBytes(words[3]);
      }
    }
  }
  if (!vertex_scalars) layout.vertex_bytes = 0;
  layout.valid = layout.vertex_bytes > 0 && layout.face_count_bytes > 0 &&
                 layout.face_index_bytes > 0 && layout.vertices >= 0;
  return layout;
}

struct PngChunk {
  std::size_t offset;  // of the length field
  std::uint32_t length;
  std::string type;
};

std::vector<PngChunk> PngChunks(const std::string& bytes) {
  std::vector<PngChunk> chunks;
  std::size_t at = 8;
  while (at + 12 <= bytes.size()) {
    const std::uint32_t length = LoadBe32(bytes, at);
    if (at + 12 + length > bytes.size()) break;
    chunks.push_back({at, length, bytes.substr(at + 4, 4)});
    at += 12 + length;
  }
  return chunks;
}

void FixPngCrc(std::string& bytes, const PngChunk& chunk) {
  const std::size_t data_end = chunk.offset + 8 + chunk.length;
  StoreBe32(bytes, data_end, Crc32(bytes, chunk.offset + 4, data_end));
}

}  // namespace

std::uint32_t Crc32(const std::string& bytes, std::size_t begin, std::size_t end) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (std::size_t i = begin; i < end; ++i) {
    crc ^= static_cast<unsigned char>(bytes[i]);
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

std::uint64_t Fnv1a64(const std::string& bytes, std::size_t begin, std::size_t end) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  for (std::size_t i = begin; i < end; ++i) {
    hash ^= static_cast<unsigned char>(bytes[i]);
    hash *= 0x100000001b3ull;
  }
  return hash;
}

const std::vector<std::string>& Mutator::WeirdNumbers() {
  static const std::vector<std::string> kNumbers = {
      "1e999",      "-1e999",     "1e308",      "-1e308",     "1e-320",      "-1e-320",
      "4.9e-324",   "0",          "-0",         "-1",         "-1e-9",       "99999999999",
      "4294967295", "4294967296", "2147483647", "2147483648", "-2147483649", "18446744073709551616",
      "1e19",       "3.5e38",     "nan",        "NaN",        "inf",         "-inf",
      "1e",         "0.5",        "1.5",        "--1",        "0x10",        "1e400000000000"};
  return kNumbers;
}

std::string Mutator::WeirdNumber() { return Pick(WeirdNumbers()); }

std::string Mutator::LyingCount(long long count) {
  std::vector<long long> lies;
  for (const long long lie : {0ll, count + 1, count - 1, count * 1000 + 7, 99999999999ll,
                              4294967295ll, 2147483647ll, -1ll})
    if (lie != count) lies.push_back(lie);  // a lie, never the truth
  return std::to_string(Pick(lies));
}

Mutation Mutator::FlipBytes(std::string& bytes) {
  if (bytes.empty()) return InsertBytes(bytes);
  const std::size_t flips = 1 + Below(8);
  for (std::size_t i = 0; i < flips; ++i)
    bytes[Below(bytes.size())] ^= static_cast<char>(1 << Below(8));
  return {"flipped " + std::to_string(flips) + " random bits", ""};
}

Mutation Mutator::InsertBytes(std::string& bytes) {
  const std::size_t at = Below(bytes.size() + 1);
  const std::size_t count = 1 + Below(Chance(0.1) ? 4096 : 16);
  std::string inserted(count, '\0');
  for (char& c : inserted) c = static_cast<char>(Below(256));
  bytes.insert(at, inserted);
  return {"inserted " + std::to_string(count) + " random bytes at " + std::to_string(at), ""};
}

Mutation Mutator::DeleteBytes(std::string& bytes) {
  if (bytes.empty()) return InsertBytes(bytes);
  const std::size_t at = Below(bytes.size());
  const std::size_t count = std::min(bytes.size() - at, 1 + Below(Chance(0.2) ? 1024 : 16));
  bytes.erase(at, count);
  return {"deleted " + std::to_string(count) + " bytes at " + std::to_string(at), ""};
}

Mutation Mutator::Truncate(std::string& bytes) {
  const std::size_t before = bytes.size();
  const std::size_t size = Chance(0.25) || bytes.empty() ? 0 : Below(bytes.size());
  bytes.resize(size);
  return {"truncated from " + std::to_string(before) + " to " + std::to_string(size) + " bytes",
          ""};
}

Mutation Mutator::ByteLevel(std::string& bytes) {
  switch (Below(4)) {
    case 0:
      return FlipBytes(bytes);
    case 1:
      return InsertBytes(bytes);
    case 2:
      return DeleteBytes(bytes);
    default:
      return Truncate(bytes);
  }
}

Mutation Mutator::ReplaceNumber(std::string& text, bool json_strings) {
  const auto tokens = NumberTokens(text, json_strings);
  if (tokens.empty()) return ByteLevel(text);
  const auto [at, length] = Pick(tokens);
  const std::string old_number = text.substr(at, length);
  const std::string number = WeirdNumber();
  text.replace(at, length, number);
  const std::string key = json_strings ? NameableKey(PrecedingJsonKey(text, at)) : "";
  return {"number '" + old_number + "' at byte " + std::to_string(at) + " -> " + number +
              (key.empty() ? "" : " (key " + key + ")"),
          key};
}

Mutation Mutator::MutateLines(std::string& text) {
  auto lines = SplitLines(text);
  if (lines.empty()) return ByteLevel(text);
  const std::size_t i = Below(lines.size());
  const std::string line = lines[i].substr(0, 60);
  std::string what;
  switch (Below(4)) {
    case 0:
      lines.erase(lines.begin() + i);
      what = "deleted line ";
      break;
    case 1:
      lines.insert(lines.begin() + i, lines[i]);
      what = "duplicated line ";
      break;
    case 2: {
      const std::size_t copies = 1000 + Below(20000);
      lines.insert(lines.begin() + i, copies, lines[i]);
      what = "repeated " + std::to_string(copies) + " times line ";
      break;
    }
    default:
      lines[i] = lines[i].substr(0, Below(lines[i].size() + 1));
      what = "cut line ";
      break;
  }
  text = JoinLines(lines);
  return {what + std::to_string(i + 1) + " '" + line + "'", ""};
}

Mutation Mutator::MutateJson(std::string& text) {
  if (Chance(0.25)) return ReplaceNumber(text, /*json_strings=*/true);
  if (Chance(0.1)) return Chance(0.5) ? Truncate(text) : FlipBytes(text);
  Json root = ParseOrDiscarded(text);
  if (root.is_discarded()) return ReplaceNumber(text, true);
  std::vector<Json::json_pointer> pointers;
  CollectPointers(root, Json::json_pointer(), pointers);
  const Json::json_pointer at = Pick(pointers);
  Json& node = root[at];
  const std::string where = at.to_string().empty() ? "(root)" : at.to_string();
  const std::string key = LastKey(at);
  std::string what;
  std::string number, nesting;
  bool duplicate = false;
  std::string duplicate_key;
  switch (Below(8)) {
    case 0:
      number = WeirdNumber();
      node = kNumberMark;
      what = "value -> " + number;
      break;
    case 1: {
      static const std::vector<std::string> kValues = {
          "\"fuzz\"", "null", "true", "[]", "{}", "-1", "0.5", "[1, 2]", "{\"x\": 1}", "\"\""};
      const std::string value = Pick(kValues);
      node = Json::parse(value);
      what = "value -> " + value + " (wrong type)";
      break;
    }
    case 2:
      if (!at.empty()) {
        Json& parent = root[at.parent_pointer()];
        if (parent.is_object()) {
          parent.erase(at.back());
        } else {
          parent.erase(static_cast<std::size_t>(std::stoull(at.back())));
        }
        what = "removed";
        break;
      }
      [[fallthrough]];
    case 3:
      if (node.is_object()) {
        node["fuzz_unknown_key"] = 1;
        what = "added unknown key fuzz_unknown_key";
        break;
      }
      if (!at.empty() && root[at.parent_pointer()].is_object()) {
        duplicate = true;
        duplicate_key = at.back();
        root[at.parent_pointer()][kDuplicateMark] = Chance(0.5) ? Json("fuzz") : Json(-1);
        what = "key duplicated with another value";
        break;
      }
      [[fallthrough]];
    case 4: {
      const std::size_t depth = Chance(0.5) ? 100000 : 5000;
      nesting =
          Chance(0.5) ? std::string(depth, '[') : std::string(depth, '[') + std::string(depth, ']');
      node = kNestingMark;
      what = "value -> " + std::to_string(depth) + " nested '['" +
             (nesting.back() == ']' ? " (closed)" : " (unclosed)");
      break;
    }
    case 5:
      if (node.is_array() && !node.empty()) {
        switch (Below(3)) {
          case 0:
            node.erase(node.size() - 1);
            what = "array lost its last element";
            break;
          case 1: {
            const Json first = node[0];  // a copy: push_back may move the array's storage
            node.push_back(first);
            what = "array got one more element";
            break;
          }
          default:
            node = Json::array();
            what = "array emptied";
        }
        break;
      }
      [[fallthrough]];
    case 6:
      if (node.is_string()) {
        static const std::vector<std::string> kStrings = {
            "",     "missing_file.png",   "../../../no/such/dir",
            "fuzz", std::string(1, '\0'), std::string(100000, 'a')};
        node = Pick(kStrings);
        what = "string -> '" + node.get<std::string>().substr(0, 24) + "'";
        break;
      }
      [[fallthrough]];
    default:
      if (!at.empty() && root[at.parent_pointer()].is_array()) {
        const Json element = node;  // a copy: push_back may move the array's storage
        Json& parent = root[at.parent_pointer()];
        // Up to about 4 MB more: enough to find quadratic readers, not enough to fill the disk.
        const std::size_t element_bytes = element.dump().size() + 2;
        const std::size_t copies =
            std::min<std::size_t>(1000 + Below(100000), 4000000 / element_bytes + 1);
        for (std::size_t i = 0; i < copies; ++i) parent.push_back(element);
        what = "array element repeated " + std::to_string(copies) + " times";
        break;
      }
      number = WeirdNumber();
      node = kNumberMark;
      what = "value -> " + number;
  }
  text = root.dump(1);
  if (!number.empty()) ReplaceFirst(text, std::string("\"") + kNumberMark + "\"", number);
  if (!nesting.empty()) ReplaceFirst(text, std::string("\"") + kNestingMark + "\"", nesting);
  if (duplicate)
    ReplaceFirst(text, std::string("\"") + kDuplicateMark + "\"", Json(duplicate_key).dump());
  return {"json " + where + ": " + what, key};
}

Mutation Mutator::MutateGltf(std::string& text) {
  Json root = ParseOrDiscarded(text);
  if (root.is_discarded() || !root.is_object() || Chance(0.35)) return MutateJson(text);
  // The members whose lies a glTF loader must catch: counts, lengths, offsets, references.
  struct Target {
    Json::json_pointer at;
    enum Kind { kCount, kReference, kUri, kEnum } kind;
  };
  std::vector<Target> targets;
  const auto add = [&](const std::string& array, const std::vector<std::string>& keys,
                       Target::Kind kind) {
    if (!root.contains(array) || !root[array].is_array()) return;
    for (std::size_t i = 0; i < root[array].size(); ++i)
      for (const std::string& key : keys)
        if (root[array][i].is_object() && root[array][i].contains(key))
          targets.push_back({Json::json_pointer("/" + array) / i / key, kind});
  };
  add("accessors", {"count", "byteOffset"}, Target::kCount);
  add("accessors", {"bufferView"}, Target::kReference);
  add("accessors", {"componentType", "type"}, Target::kEnum);
  add("bufferViews", {"byteLength", "byteOffset", "byteStride"}, Target::kCount);
  add("bufferViews", {"buffer"}, Target::kReference);
  add("buffers", {"byteLength"}, Target::kCount);
  add("buffers", {"uri"}, Target::kUri);
  add("images", {"uri"}, Target::kUri);
  add("images", {"bufferView"}, Target::kReference);
  add("textures", {"source"}, Target::kReference);
  add("nodes", {"mesh"}, Target::kReference);
  if (root.contains("meshes") && root["meshes"].is_array()) {
    for (std::size_t m = 0; m < root["meshes"].size(); ++m) {
      const Json& mesh = root["meshes"][m];
      if (!mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
      for (std::size_t p = 0; p < mesh["primitives"].size(); ++p) {
        const auto prim = Json::json_pointer("/meshes") / m / "primitives" / p;
        if (root[prim].contains("indices"))
          targets.push_back({prim / "indices", Target::kReference});
        if (root[prim].contains("mode")) targets.push_back({prim / "mode", Target::kEnum});
        if (root[prim].contains("attributes") && root[prim]["attributes"].is_object())
          for (const auto& item : root[prim]["attributes"].items())
            targets.push_back({prim / "attributes" / item.key(), Target::kReference});
      }
    }
  }
  if (targets.empty()) return MutateJson(text);
  if (Chance(0.1)) {
    root["extensionsRequired"] =
        Json::array({Chance(0.5) ? "KHR_draco_mesh_compression" : "EXT_meshopt_compression"});
    text = root.dump(1);
    return {"gltf: extensionsRequired a compression extension", "extensionsRequired"};
  }
  const Target& target = Pick(targets);
  Json& node = root[target.at];
  std::string value;
  switch (target.kind) {
    case Target::kCount:
      value = node.is_number_integer() ? LyingCount(node.get<long long>()) : WeirdNumber();
      if (Chance(0.2)) value = WeirdNumber();
      break;
    case Target::kReference:
      value = Pick(std::vector<std::string>{"99", "-1", "4294967295", "1e999", "\"0\"", "0"});
      break;
    case Target::kUri:
      value = Pick(std::vector<std::string>{"\"missing.bin\"", "\"missing.png\"", "\"\"",
                                            "\"data:application/octet-stream;base64,!!!\"",
                                            "\"data:image/png;base64,iVBORw0KGgo=\"", "\"/\"",
                                            "\"%ZZ\"", "\"../../../../no_file\""});
      break;
    case Target::kEnum:
      value = Pick(std::vector<std::string>{"5120", "5126", "5125", "1", "7", "\"VEC7\"",
                                            "\"MAT4\"", "\"SCALAR\"", "-1"});
      break;
  }
  node = kNumberMark;
  text = root.dump(1);
  ReplaceFirst(text, std::string("\"") + kNumberMark + "\"", value);
  return {"gltf " + target.at.to_string() + " -> " + value, NameableKey(target.at.back())};
}

Mutation Mutator::MutateGlb(std::string& bytes) {
  // Header: "glTF", u32 version, u32 length; chunks: u32 length, u32 type, data (4-aligned).
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) return ByteLevel(bytes);
  const std::size_t json_length = LoadLe(bytes, 12, 4);
  if (20 + json_length > bytes.size()) return ByteLevel(bytes);
  const std::size_t bin_chunk = 20 + json_length;
  switch (Below(7)) {
    case 0:
    case 1: {  // the JSON chunk through the glTF operators, lengths kept right
      std::string json = bytes.substr(20, json_length);
      Mutation inner = MutateGltf(json);
      while (json.size() % 4) json.push_back(' ');
      std::string out = bytes.substr(0, 12);
      out.resize(20);
      StoreLe(out, 12, 4, json.size());
      out.replace(16, 4, "JSON");
      out += json;
      out += bytes.substr(bin_chunk);
      StoreLe(out, 8, 4, out.size());
      bytes = out;
      inner.description = "glb JSON chunk: " + inner.description;
      return inner;
    }
    case 2: {
      const std::string lie = LyingCount(static_cast<long long>(LoadLe(bytes, 8, 4)));
      StoreLe(bytes, 8, 4, static_cast<std::uint32_t>(std::stoll(lie)));
      return {"glb header length -> " + lie, ""};
    }
    case 3: {
      const std::string lie = LyingCount(static_cast<long long>(json_length));
      StoreLe(bytes, 12, 4, static_cast<std::uint32_t>(std::stoll(lie)));
      return {"glb JSON chunk length -> " + lie, ""};
    }
    case 4:
      if (bin_chunk + 8 <= bytes.size()) {
        const std::string lie = LyingCount(static_cast<long long>(LoadLe(bytes, bin_chunk, 4)));
        StoreLe(bytes, bin_chunk, 4, static_cast<std::uint32_t>(std::stoll(lie)));
        return {"glb BIN chunk length -> " + lie, ""};
      }
      [[fallthrough]];
    case 5: {
      const std::uint32_t version = Pick(std::vector<std::uint32_t>{0, 1, 3, 0xFFFFFFFF});
      StoreLe(bytes, 4, 4, version);
      return {"glb version -> " + std::to_string(version), ""};
    }
    default:
      if (bin_chunk + 8 < bytes.size() && Chance(0.6)) {
        // Bytes of the BIN chunk (vertices, indices, an embedded image).
        const std::size_t flips = 1 + Below(16);
        for (std::size_t i = 0; i < flips; ++i)
          bytes[bin_chunk + 8 + Below(bytes.size() - bin_chunk - 8)] =
              static_cast<char>(Below(256));
        return {"glb BIN chunk: " + std::to_string(flips) + " random bytes", ""};
      }
      return ByteLevel(bytes);
  }
}

Mutation Mutator::MutatePly(std::string& bytes, bool binary) {
  const std::size_t header_end = bytes.find("end_header");
  if (header_end == std::string::npos || Chance(0.1)) return ByteLevel(bytes);
  std::string header = bytes.substr(0, header_end);
  std::vector<std::string> lines = SplitLines(header);
  std::string body = bytes.substr(header_end);
  const auto rebuild = [&] {
    bytes = JoinLines(lines);
    bytes += body;
  };
  switch (Below(6)) {
    case 0:
    case 1: {  // the classic: element counts that lie
      std::vector<std::size_t> elements;
      for (std::size_t i = 0; i < lines.size(); ++i)
        if (StartsWith(lines[i], "element ")) elements.push_back(i);
      if (elements.empty()) break;
      const std::size_t i = Pick(elements);
      auto words = SplitWords(lines[i]);
      if (words.size() != 3) break;
      const std::string lie =
          Chance(0.3) ? "99999999999" : LyingCount(std::atoll(words[2].c_str()));
      const std::string before = lines[i];
      words[2] = lie;
      lines[i] = JoinWords(words);
      rebuild();
      return {"ply header '" + before + "' -> '" + lines[i] + "'", ""};
    }
    case 2: {
      std::vector<std::size_t> properties;
      for (std::size_t i = 0; i < lines.size(); ++i)
        if (StartsWith(lines[i], "property ")) properties.push_back(i);
      if (properties.empty()) break;
      const std::size_t i = Pick(properties);
      const std::string before = lines[i];
      switch (Below(3)) {
        case 0: {
          auto words = SplitWords(lines[i]);
          words[1] = Pick(std::vector<std::string>{"double", "uchar", "char", "int64", "float128",
                                                   "list uchar float", "list int int"});
          lines[i] = JoinWords(words);
          break;
        }
        case 1:
          lines.erase(lines.begin() + i);
          break;
        default:
          lines.insert(lines.begin() + i, lines[i]);
      }
      rebuild();
      return {"ply header property '" + before + "' changed, removed or duplicated", ""};
    }
    case 3: {
      for (std::string& line : lines) {
        if (!StartsWith(line, "format ")) continue;
        const std::string before = line;
        line = Pick(std::vector<std::string>{"format ascii 1.0", "format binary_little_endian 1.0",
                                             "format binary_big_endian 1.0", "format ascii 2.0",
                                             "format fuzz 1.0", "format"});
        rebuild();
        return {"ply '" + before + "' -> '" + line + "'", ""};
      }
      break;
    }
    default:
      break;
  }
  // The body: face indices and vertex values.
  const PlyLayout layout = ParsePlyHeader(bytes);
  if (!binary) {
    auto body_lines = SplitLines(bytes.substr(layout.body_offset));
    const std::size_t first_face = static_cast<std::size_t>(std::max(0ll, layout.vertices));
    if (layout.body_offset > 0 && first_face < body_lines.size() && Chance(0.6)) {
      const std::size_t i = first_face + Below(body_lines.size() - first_face);
      auto words = SplitWords(body_lines[i]);
      if (words.size() >= 2) {
        const std::string before = body_lines[i];
        const std::size_t w = Below(words.size());
        words[w] = w == 0 ? Pick(std::vector<std::string>{"0", "2", "255", "-1", "99999999999"})
                          : LyingCount(layout.vertices);
        body_lines[i] = JoinWords(words);
        bytes = bytes.substr(0, layout.body_offset) + JoinLines(body_lines);
        return {"ply face line " + std::to_string(i - first_face) + " '" + before + "' -> '" +
                    body_lines[i] + "'",
                ""};
      }
    }
    std::string tail = bytes.substr(layout.body_offset);
    Mutation m = ReplaceNumber(tail, false);
    bytes = bytes.substr(0, layout.body_offset) + tail;
    m.description = "ply body: " + m.description;
    return m;
  }
  if (!layout.valid) return ByteLevel(bytes);
  const std::size_t face_offset = layout.body_offset + layout.vertices * layout.vertex_bytes;
  const std::size_t face_bytes = layout.face_count_bytes + 3 * layout.face_index_bytes;
  if (face_offset + face_bytes <= bytes.size() && Chance(0.6)) {
    // Faces are assumed triangles (what every seed holds); face f starts at f * face_bytes.
    const std::size_t faces = (bytes.size() - face_offset) / face_bytes;
    const std::size_t f = Below(faces);
    const std::size_t at = face_offset + f * face_bytes;
    if (Chance(0.3)) {
      const std::uint64_t count = Pick(std::vector<std::uint64_t>{0, 1, 2, 4, 255});
      StoreLe(bytes, at, layout.face_count_bytes, count);
      return {"ply binary face " + std::to_string(f) + ": vertex count -> " + std::to_string(count),
              ""};
    }
    const std::size_t corner = Below(3);
    const std::uint64_t index = Pick(std::vector<std::uint64_t>{
        static_cast<std::uint64_t>(layout.vertices),
        static_cast<std::uint64_t>(layout.vertices) + 1, 0x7FFFFFFF, 0xFFFFFFFF, 0x80000000});
    StoreLe(bytes, at + layout.face_count_bytes + corner * layout.face_index_bytes,
            layout.face_index_bytes, index);
    return {"ply binary face " + std::to_string(f) + ": index -> " + std::to_string(index) +
                " (of " + std::to_string(layout.vertices) + " vertices)",
            ""};
  }
  if (layout.vertices > 0 && face_offset <= bytes.size()) {
    const std::size_t v = Below(static_cast<std::size_t>(layout.vertices));
    const std::size_t at = layout.body_offset + v * layout.vertex_bytes;
    const std::uint32_t bits = Pick(
        std::vector<std::uint32_t>{0x7FC00000, 0x7F800000, 0xFF800000, 0x7F7FFFFF, 0x00000001});
    StoreLe(bytes, at, 4, bits);
    return {
        "ply binary vertex " + std::to_string(v) + ": first float bits -> " + std::to_string(bits),
        ""};
  }
  return ByteLevel(bytes);
}

Mutation Mutator::MutateObj(std::string& text) {
  auto lines = SplitLines(text);
  long long vertices = 0;
  std::vector<std::size_t> faces, materials;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (StartsWith(lines[i], "v ")) ++vertices;
    if (StartsWith(lines[i], "f ")) faces.push_back(i);
    if (StartsWith(lines[i], "mtllib ") || StartsWith(lines[i], "usemtl ")) materials.push_back(i);
  }
  const std::size_t choice = Below(10);
  if (choice < 4 && !faces.empty()) {
    const std::size_t i = Pick(faces);
    const std::string before = lines[i];
    auto words = SplitWords(lines[i]);
    if (Chance(0.15)) {
      words.resize(Chance(0.5) ? 2 : 3);  // a face of one or two corners
    } else {
      const std::size_t w = 1 + Below(words.size() - 1);
      // v/vt/vn: lie in one of the parts.
      std::string& word = words[w];
      std::vector<std::size_t> starts = {0};
      for (std::size_t c = 0; c < word.size(); ++c)
        if (word[c] == '/' && c + 1 < word.size() && word[c + 1] != '/') starts.push_back(c + 1);
      const std::size_t start = Pick(starts);
      std::size_t end = word.find('/', start);
      if (end == std::string::npos) end = word.size();
      word.replace(start, end - start,
                   Pick(std::vector<std::string>{std::to_string(vertices + 1), "0",
                                                 std::to_string(-vertices - 1), "99999999999",
                                                 "-99999999999", "2147483648", "x"}));
    }
    lines[i] = JoinWords(words);
    text = JoinLines(lines);
    return {"obj line " + std::to_string(i + 1) + " '" + before + "' -> '" + lines[i] + "'", ""};
  }
  if (choice < 5 && !materials.empty()) {
    const std::size_t i = Pick(materials);
    const std::string before = lines[i];
    const std::string name =
        Pick(std::vector<std::string>{"missing.mtl", "no_such_material", "", "/", "mesh.obj"});
    lines[i] = lines[i].substr(0, lines[i].find(' ') + 1) + name;
    text = JoinLines(lines);
    return {"obj line '" + before + "' -> '" + lines[i] + "'", NameableKey(name)};
  }
  if (choice < 8) return ReplaceNumber(text, false);
  if (choice < 9) return MutateLines(text);
  return ByteLevel(text);
}

Mutation Mutator::MutateMtl(std::string& text) {
  auto lines = SplitLines(text);
  std::vector<std::size_t> maps;
  for (std::size_t i = 0; i < lines.size(); ++i)
    if (StartsWith(lines[i], "map_")) maps.push_back(i);
  if (!maps.empty() && Chance(0.4)) {
    const std::size_t i = Pick(maps);
    const std::string before = lines[i];
    const std::string path =
        Pick(std::vector<std::string>{"missing.png", "mesh.obj", "", "/", "-bm 1e999"});
    lines[i] = lines[i].substr(0, lines[i].find(' ') + 1) + path;
    text = JoinLines(lines);
    // The image path is what a message about it names (with the OBJ that uses the material).
    return {"mtl line '" + before + "' -> '" + lines[i] + "'", NameableKey(path)};
  }
  if (Chance(0.5)) return ReplaceNumber(text, false);
  return Chance(0.5) ? MutateLines(text) : ByteLevel(text);
}

Mutation Mutator::MutateStlBinary(std::string& bytes) {
  if (bytes.size() < 84 || Chance(0.2)) return ByteLevel(bytes);
  const std::size_t triangles = (bytes.size() - 84) / 50;
  if (Chance(0.5) || triangles == 0) {
    const std::string lie = LyingCount(static_cast<long long>(LoadLe(bytes, 80, 4)));
    StoreLe(bytes, 80, 4, static_cast<std::uint32_t>(std::stoll(lie)));
    return {"stl triangle count -> " + lie, ""};
  }
  const std::size_t t = Below(triangles);
  // 12 bytes of normal, then 3 vertices of 3 floats.
  const std::size_t at = 84 + 50 * t + 12 + 4 * Below(9);
  const std::uint32_t bits =
      Pick(std::vector<std::uint32_t>{0x7FC00000, 0x7F800000, 0xFF800000, 0x7F7FFFFF});
  StoreLe(bytes, at, 4, bits);
  return {"stl triangle " + std::to_string(t) + ": a coordinate's bits -> " + std::to_string(bits),
          ""};
}

Mutation Mutator::MutateOff(std::string& text) {
  auto lines = SplitLines(text);
  if (lines.size() < 2 || Chance(0.15)) return ByteLevel(text);
  const std::size_t choice = Below(5);
  if (choice < 2) {  // "NV NF NE" that lie
    auto words = SplitWords(lines[1]);
    if (words.size() >= 2) {
      const std::string before = lines[1];
      const std::size_t w = Below(2);
      words[w] = Chance(0.3) ? "99999999999" : LyingCount(std::atoll(words[w].c_str()));
      lines[1] = JoinWords(words);
      text = JoinLines(lines);
      return {"off counts '" + before + "' -> '" + lines[1] + "'", ""};
    }
  }
  if (choice < 4) {
    const long long vertices = std::atoll(lines[1].c_str());
    const std::size_t first_face = 2 + static_cast<std::size_t>(std::max(0ll, vertices));
    if (first_face < lines.size()) {
      const std::size_t i = first_face + Below(lines.size() - first_face);
      auto words = SplitWords(lines[i]);
      if (words.size() >= 2) {
        const std::string before = lines[i];
        const std::size_t w = Below(words.size());
        words[w] = w == 0 ? Pick(std::vector<std::string>{"0", "2", "255", "-1", "99999999999"})
                          : LyingCount(vertices);
        lines[i] = JoinWords(words);
        text = JoinLines(lines);
        return {"off face '" + before + "' -> '" + lines[i] + "'", ""};
      }
    }
  }
  return ReplaceNumber(text, false);
}

Mutation Mutator::MutatePng(std::string& bytes) {
  const auto chunks = PngChunks(bytes);
  if (bytes.size() < 8 || chunks.empty() || chunks[0].type != "IHDR" || chunks[0].length != 13)
    return ByteLevel(bytes);
  const auto chunk_of = [&](const std::string& type) -> const PngChunk* {
    std::vector<const PngChunk*> found;
    for (const PngChunk& chunk : chunks)
      if (chunk.type == type) found.push_back(&chunk);
    return found.empty() ? nullptr : Pick(found);
  };
  switch (Below(10)) {
    case 0:
      bytes.clear();
      return {"png emptied (0 bytes)", ""};
    case 1: {  // cut inside a chunk: libpng reads past the end
      const PngChunk* chunk = chunk_of(Chance(0.7) ? "IDAT" : "IHDR");
      if (!chunk) return Truncate(bytes);
      const std::size_t size = chunk->offset + Below(chunk->length + 12);
      bytes.resize(size);
      return {"png truncated inside its " + chunk->type + " chunk at byte " + std::to_string(size),
              ""};
    }
    case 2:
    case 3: {  // IHDR fields that lie, with a valid CRC so that libpng believes them
      static const std::vector<std::pair<std::size_t, const char*>> kFields = {
          {16, "width"},       {20, "height"}, {24, "bit depth"}, {25, "color type"},
          {26, "compression"}, {27, "filter"}, {28, "interlace"}};
      const auto& [offset, name] = Pick(kFields);
      std::uint32_t value;
      if (offset < 24) {
        value = Pick(std::vector<std::uint32_t>{0, 1, LoadBe32(bytes, offset) + 1,
                                                LoadBe32(bytes, offset) - 1, 65535, 0x7FFFFFFF,
                                                0x80000000, 100000});
        StoreBe32(bytes, offset, value);
      } else {
        value = Pick(std::vector<std::uint32_t>{0, 1, 2, 3, 4, 5, 6, 7, 8, 16, 255});
        bytes[offset] = static_cast<char>(value);
      }
      if (Chance(0.85)) FixPngCrc(bytes, chunks[0]);
      return {std::string("png IHDR ") + name + " -> " + std::to_string(value), ""};
    }
    case 4:
    case 5: {  // compressed data corrupted; with the CRC fixed it reaches zlib
      const PngChunk* idat = chunk_of("IDAT");
      if (!idat || idat->length == 0) return FlipBytes(bytes);
      const std::size_t flips = 1 + Below(8);
      for (std::size_t i = 0; i < flips; ++i)
        bytes[idat->offset + 8 + Below(idat->length)] = static_cast<char>(Below(256));
      const bool fixed = Chance(0.7);
      if (fixed) FixPngCrc(bytes, *idat);
      return {"png IDAT: " + std::to_string(flips) + " random bytes" +
                  (fixed ? " (CRC fixed)" : " (CRC left wrong)"),
              ""};
    }
    case 6: {
      const PngChunk& chunk = Pick(chunks);
      const std::uint32_t length =
          Pick(std::vector<std::uint32_t>{0, chunk.length + 1, 0x7FFFFFFF, 0xFFFFFFFF});
      StoreBe32(bytes, chunk.offset, length);
      return {"png " + chunk.type + " chunk length -> " + std::to_string(length), ""};
    }
    case 7: {
      const PngChunk& chunk = Pick(chunks);
      bytes.erase(chunk.offset, chunk.length + 12);
      return {"png " + chunk.type + " chunk removed", ""};
    }
    case 8: {  // an unknown critical chunk (upper-case first letter) before the data
      std::string chunk = std::string(4, '\0') + "FUZZ" + "data";
      StoreBe32(chunk, 0, 4);
      chunk += std::string(4, '\0');
      StoreBe32(chunk, 12, Crc32(chunk, 4, 12));
      bytes.insert(chunks[0].offset + 25, chunk);
      return {"png: unknown critical chunk FUZZ after IHDR", ""};
    }
    default:
      bytes[Below(8)] ^= 0x20;
      return {"png signature damaged", ""};
  }
}

Mutation Mutator::MutateCsv(std::string& text) {
  auto lines = SplitLines(text);
  if (lines.size() < 2 || Chance(0.1)) return ByteLevel(text);
  const std::size_t i = 1 + Below(lines.size() - 1);
  const std::string before = lines[i].substr(0, 60);
  std::vector<std::string> fields;
  for (std::size_t begin = 0;;) {
    const std::size_t end = lines[i].find(',', begin);
    fields.push_back(lines[i].substr(begin, end == std::string::npos ? end : end - begin));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  std::string what;
  switch (Below(8)) {
    case 0:
    case 1: {  // one field's number: a weird one (ids, score, R, t, time)
      const std::size_t f = Below(fields.size());
      auto numbers = SplitWords(fields[f]);
      if (numbers.empty()) numbers.push_back("");
      numbers[Below(numbers.size())] = WeirdNumber();
      fields[f] = JoinWords(numbers);
      what = "field " + std::to_string(f) + " got a weird number";
      break;
    }
    case 2:
      fields.erase(fields.begin() + Below(fields.size()));
      what = "a field removed";
      break;
    case 3:
      fields.insert(fields.begin() + Below(fields.size() + 1), "1");
      what = "a field added";
      break;
    case 4: {  // R of 8 or 10 numbers
      if (fields.size() < 5) return MutateLines(text);
      auto numbers = SplitWords(fields[4]);
      if (Chance(0.5) && !numbers.empty()) {
        numbers.pop_back();
      } else {
        numbers.push_back("0");
      }
      fields[4] = JoinWords(numbers);
      what = "R has " + std::to_string(numbers.size()) + " numbers";
      break;
    }
    case 5:
      fields[Below(fields.size())] = Pick(std::vector<std::string>{"", "abc", " ", "\"1\"", "1,2"});
      what = "a field is not a number";
      break;
    case 6:
      if (Chance(0.5)) {
        lines.erase(lines.begin());
        text = JoinLines(lines);
        return {"csv header removed", ""};
      }
      lines[0] = Pick(std::vector<std::string>{"scene_id,im_id,obj_id,score,R,t",
                                               "im_id,scene_id,obj_id,score,R,t,time", "", "#"});
      text = JoinLines(lines);
      return {"csv header -> '" + lines[0] + "'", ""};
    default:
      return MutateLines(text);
  }
  std::string line;
  for (std::size_t f = 0; f < fields.size(); ++f) line.append(f ? "," : "").append(fields[f]);
  lines[i] = line;
  text = JoinLines(lines);
  return {"csv line " + std::to_string(i + 1) + " '" + before + "...': " + what, ""};
}

Mutation Mutator::MutatePosebenchBinary(std::string& bytes) {
  // "posebench\0", u32 kind length, kind, u32 version, u64 payload size, payload, u64 checksum.
  constexpr std::size_t kMagic = 10;
  if (bytes.size() < kMagic + 4 || Chance(0.1)) return ByteLevel(bytes);
  const std::size_t kind_length = LoadLe(bytes, kMagic, 4);
  const std::size_t payload_offset = kMagic + 4 + kind_length + 4 + 8;
  if (kind_length > 64 || payload_offset > bytes.size()) return ByteLevel(bytes);
  const std::string kind = bytes.substr(kMagic + 4, kind_length);
  const std::size_t payload_size = LoadLe(bytes, payload_offset - 8, 8);
  if (payload_offset + payload_size + 8 != bytes.size()) return ByteLevel(bytes);
  const std::size_t choice = Below(10);
  if (choice < 3) {  // header fields, checksum untouched
    switch (Below(3)) {
      case 0: {
        const std::string lie = LyingCount(static_cast<long long>(kind_length));
        StoreLe(bytes, kMagic, 4, static_cast<std::uint32_t>(std::stoll(lie)));
        return {kind + " file: kind length -> " + lie, ""};
      }
      case 1: {
        const std::uint32_t version = LoadLe(bytes, payload_offset - 12, 4) + 1;
        StoreLe(bytes, payload_offset - 12, 4, version);
        return {kind + " file: format version -> " + std::to_string(version), ""};
      }
      default: {
        const std::uint64_t size = Pick(std::vector<std::uint64_t>{
            0, payload_size + 1, payload_size - 1, 0xFFFFFFFFFFFFFFFFull, 0x7FFFFFFFFFFFFFF0ull});
        StoreLe(bytes, payload_offset - 8, 8, size);
        return {kind + " file: payload size -> " + std::to_string(size), ""};
      }
    }
  }
  // Payload fields with the checksum recomputed, so that the payload's own reader meets them.
  struct Field {
    std::size_t offset;
    int size;  // 4: u32 count or f32, 8: f64
    bool count;
    std::string name;
  };
  std::vector<Field> fields;
  const std::size_t p = payload_offset;
  if (kind == "vocabulary" && payload_size >= 12) {
    fields = {{p, 4, true, "word count"},
              {p + 4, 4, true, "descriptor size"},
              {p + 8, 4, true, "provenance length"}};
    const std::size_t words_at = p + 12 + LoadLe(bytes, p + 8, 4);
    if (words_at + 4 <= p + payload_size)
      fields.push_back({words_at, 4, false, "first word value"});
  } else if (kind == "object model" && payload_size >= 8) {
    // obj_id, name, mixture kind, 3 f64 center, f64 extent, i32 frames, i32 votes, f64 alpha,
    // u64 vocabulary checksum, f64 word ratio, f64 contrast, u32 words, per word u32 count and
    // its Gaussians (f64 weight, 4 f64 quaternion, 3 f64 translation, 21 f32 covariance).
    std::size_t at = p;
    fields.push_back({at, 4, true, "obj_id"});
    at += 4;
    const auto string_at = [&](const char* name) {
      if (at + 4 > p + payload_size) return false;
      fields.push_back({at, 4, true, name});
      at += 4 + LoadLe(bytes, at, 4);
      return at <= p + payload_size;
    };
    if (string_at("name length") && string_at("mixture kind length") &&
        at + 84 <= p + payload_size) {
      for (const char* name : {"center x", "center y", "center z", "extent_m"})
        fields.push_back({at, 8, false, name}), at += 8;
      fields.push_back({at, 4, true, "training frames"}), at += 4;
      fields.push_back({at, 4, true, "training votes"}), at += 4;
      fields.push_back({at, 8, false, "alpha"}), at += 8;
      at += 8;  // the vocabulary checksum: changing it is "another vocabulary", tested elsewhere
      fields.push_back({at, 8, false, "max word ratio"}), at += 8;
      fields.push_back({at, 8, false, "sift contrast"}), at += 8;
      fields.push_back({at, 4, true, "word count"}), at += 4;
      // The first words' component counts and their first Gaussian.
      for (int word = 0; word < 64 && at + 4 <= p + payload_size; ++word) {
        const std::size_t count = LoadLe(bytes, at, 4);
        fields.push_back({at, 4, true, "component count of word " + std::to_string(word)});
        at += 4;
        if (count > 0 && at + 148 <= p + payload_size) {
          fields.push_back({at, 8, false, "weight"});
          fields.push_back({at + 8, 8, false, "quaternion w"});
          fields.push_back({at + 40, 8, false, "translation x"});
          fields.push_back({at + 64, 4, false, "covariance (0,0)"});
          fields.push_back({at + 64 + 4 * Below(21), 4, false, "a covariance entry"});
        }
        at += count * 148;
      }
    }
  }
  if (fields.empty() || choice == 9) {
    // Any aligned word of the payload.
    if (payload_size < 4) return ByteLevel(bytes);
    fields.push_back({p + 4 * Below(payload_size / 4), 4, false, "a payload word"});
  }
  const Field& field = Pick(fields);
  std::string value;
  if (field.count) {
    // Lies only: a value equal to the field's own would test nothing.
    const auto current = static_cast<std::uint32_t>(LoadLe(bytes, field.offset, 4));
    std::vector<std::uint32_t> lies;
    for (const std::uint32_t lie :
         {0u, 1u, 0xFFFFFFFFu, 0x7FFFFFFFu, 0x80000000u, current + 1, 1000001u, 100000u})
      if (lie != current) lies.push_back(lie);
    const std::uint32_t lie = Pick(lies);
    StoreLe(bytes, field.offset, 4, lie);
    value = std::to_string(lie);
  } else if (field.size == 4) {
    const std::uint32_t bits = Pick(std::vector<std::uint32_t>{0x7FC00000, 0x7F800000, 0xFF800000,
                                                               0xCE6E6B28 /* -1e9 */, 0x00000001});
    StoreLe(bytes, field.offset, 4, bits);
    value = "float bits " + std::to_string(bits);
  } else {
    const std::uint64_t bits = Pick(std::vector<std::uint64_t>{
        0x7FF8000000000000ull, 0x7FF0000000000000ull, 0xFFF0000000000000ull,
        0xBFF0000000000000ull /* -1 */, 0ull, 0x7FEFFFFFFFFFFFFFull, 1ull});
    StoreLe(bytes, field.offset, 8, bits);
    value = "double bits " + std::to_string(bits);
  }
  StoreLe(bytes, p + payload_size, 8, Fnv1a64(bytes, p, p + payload_size));
  return {kind + " file: " + field.name + " -> " + value + " (checksum fixed)", ""};
}

Mutation Mutator::MutateOnce(Format format, std::string& bytes) {
  if (Chance(0.08)) return ByteLevel(bytes);
  switch (format) {
    case Format::kJson:
      return MutateJson(bytes);
    case Format::kGltf:
      return MutateGltf(bytes);
    case Format::kGlb:
      return MutateGlb(bytes);
    case Format::kPlyAscii:
      return MutatePly(bytes, false);
    case Format::kPlyBinary:
      return MutatePly(bytes, true);
    case Format::kObj:
      return MutateObj(bytes);
    case Format::kMtl:
      return MutateMtl(bytes);
    case Format::kStlAscii:
      return Chance(0.6) ? ReplaceNumber(bytes, false) : MutateLines(bytes);
    case Format::kStlBinary:
      return MutateStlBinary(bytes);
    case Format::kOff:
      return MutateOff(bytes);
    case Format::kPng:
      return MutatePng(bytes);
    case Format::kCsv:
      return MutateCsv(bytes);
    case Format::kPosebenchBinary:
      return MutatePosebenchBinary(bytes);
    case Format::kBytes:
      break;
  }
  return ByteLevel(bytes);
}

std::vector<Mutation> Mutator::Mutate(Format format, std::string& bytes) {
  const double draw = std::uniform_real_distribution<double>(0, 1)(rng_);
  const int count = draw < 0.75 ? 1 : draw < 0.93 ? 2 : 3;
  std::vector<Mutation> applied;
  for (int i = 0; i < count; ++i) applied.push_back(MutateOnce(format, bytes));
  return applied;
}

}  // namespace posebench::fuzz
