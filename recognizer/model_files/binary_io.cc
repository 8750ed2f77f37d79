#include "recognizer/model_files/binary_io.h"

#include <bit>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"

namespace posebench::recognizer {
namespace {

constexpr std::string_view kMagic("posebench\0", 10);
// A kind name longer than this is not ours; guards against huge allocations on garbage input.
constexpr std::uint32_t kMaxKindLength = 64;

std::uint64_t LoadLittleEndian(std::string_view bytes) {
  std::uint64_t value = 0;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    value |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i])) << (8 * i);
  }
  return value;
}

void StoreLittleEndian(std::uint64_t value, int count, std::string* out) {
  for (int i = 0; i < count; ++i) out->push_back(static_cast<char>((value >> (8 * i)) & 0xff));
}

}  // namespace

std::uint64_t Fnv1a64(std::string_view bytes) {
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  for (const char c : bytes) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

void BinaryWriter::U32(std::uint32_t value) { StoreLittleEndian(value, 4, &bytes_); }
void BinaryWriter::U64(std::uint64_t value) { StoreLittleEndian(value, 8, &bytes_); }
void BinaryWriter::F32(float value) { U32(std::bit_cast<std::uint32_t>(value)); }
void BinaryWriter::F64(double value) { U64(std::bit_cast<std::uint64_t>(value)); }
void BinaryWriter::F32s(std::span<const float> values) {
  bytes_.reserve(bytes_.size() + 4 * values.size());
  for (const float v : values) F32(v);
}
void BinaryWriter::String(std::string_view value) {
  U32(static_cast<std::uint32_t>(value.size()));
  bytes_.append(value);
}

std::string_view BinaryReader::Take(std::size_t count, const char* what) {
  if (count > remaining()) {
    throw InputError(path_, std::string("truncated (") + what + " needs " + std::to_string(count) +
                                " bytes, " + std::to_string(remaining()) + " left)");
  }
  const std::string_view out = bytes_.substr(offset_, count);
  offset_ += count;
  return out;
}

std::uint32_t BinaryReader::U32() {
  return static_cast<std::uint32_t>(LoadLittleEndian(Take(4, "u32")));
}
std::uint64_t BinaryReader::U64() { return LoadLittleEndian(Take(8, "u64")); }
float BinaryReader::F32() { return std::bit_cast<float>(U32()); }
double BinaryReader::F64() { return std::bit_cast<double>(U64()); }
void BinaryReader::F32s(std::span<float> values) {
  const std::string_view raw = Take(4 * values.size(), "float array");
  for (std::size_t i = 0; i < values.size(); ++i) {
    values[i] =
        std::bit_cast<float>(static_cast<std::uint32_t>(LoadLittleEndian(raw.substr(4 * i, 4))));
  }
}
std::string BinaryReader::String() {
  const std::uint32_t length = U32();
  return std::string(Take(length, "string"));
}
void BinaryReader::ExpectEnd() const {
  if (remaining() != 0) {
    throw InputError(path_, "corrupt: " + std::to_string(remaining()) + " unread bytes at the end");
  }
}

void WriteBinaryFile(const std::filesystem::path& path, std::string_view kind,
                     std::uint32_t format_version, std::string_view payload) {
  POSEBENCH_CHECK(!kind.empty() && kind.size() <= kMaxKindLength) << "kind '" << kind << "'";
  std::string out;
  out.reserve(payload.size() + 64);
  out.append(kMagic);
  StoreLittleEndian(kind.size(), 4, &out);
  out.append(kind);
  StoreLittleEndian(format_version, 4, &out);
  StoreLittleEndian(payload.size(), 8, &out);
  out.append(payload);
  StoreLittleEndian(Fnv1a64(payload), 8, &out);
  WriteFileAtomically(path, out);
}

std::string ReadBinaryFile(const std::filesystem::path& path, std::string_view kind,
                           std::uint32_t format_version) {
  const std::string contents = ReadFileContents(path);
  const std::string not_ours = "not a posebench " + std::string(kind) + " file";
  if (contents.size() < kMagic.size() + 4 ||
      std::string_view(contents).substr(0, kMagic.size()) != kMagic) {
    throw InputError(path, not_ours);
  }
  // The kind's length is checked before reading it, so garbage cannot ask for a huge string.
  BinaryReader kind_reader(std::string_view(contents).substr(kMagic.size()), path);
  const auto kind_length = static_cast<std::uint32_t>(
      LoadLittleEndian(std::string_view(contents).substr(kMagic.size(), 4)));
  if (kind_length == 0 || kind_length > kMaxKindLength ||
      kind_length + 4 > kind_reader.remaining()) {
    throw InputError(path, not_ours);
  }
  const std::string found_kind = kind_reader.String();
  if (found_kind != kind) {
    throw InputError(path, not_ours + " (it is a posebench '" + found_kind + "' file)");
  }
  const std::uint32_t version = kind_reader.U32();
  if (version != format_version) {
    throw InputError(path, "format version " + std::to_string(version) + ", this build reads " +
                               std::to_string(format_version));
  }
  const std::uint64_t payload_size = kind_reader.U64();
  if (payload_size > kind_reader.remaining() || kind_reader.remaining() - payload_size < 8) {
    throw InputError(path, "truncated (payload of " + std::to_string(payload_size) +
                               " bytes and checksum, " + std::to_string(kind_reader.remaining()) +
                               " bytes left)");
  }
  const std::size_t payload_offset = contents.size() - kind_reader.remaining();
  std::string payload = contents.substr(payload_offset, payload_size);
  BinaryReader tail(std::string_view(contents).substr(payload_offset + payload_size), path);
  const std::uint64_t checksum = tail.U64();
  if (tail.remaining() != 0) {
    throw InputError(path,
                     "corrupt (" + std::to_string(tail.remaining()) + " bytes after the checksum)");
  }
  if (checksum != Fnv1a64(payload)) throw InputError(path, "corrupt (checksum mismatch)");
  return payload;
}

}  // namespace posebench::recognizer
