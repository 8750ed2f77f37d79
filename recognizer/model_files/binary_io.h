#pragma once
// A tiny versioned binary container for the recognizer's files (vocabulary, object models).
//
// Layout, all integers little-endian:
//   "posebench\0"          10 bytes, the magic common to every kind
//   u32 kind_length, kind  which file this is ("vocabulary", "model", ...)
//   u32 format_version     of that kind's payload
//   u64 payload_size
//   payload                payload_size bytes (written with BinaryWriter, read with BinaryReader)
//   u64 checksum           FNV-1a 64 of the payload
// The reader checks each part in that order, so a file of another kind, another version, a
// truncated file and a corrupted one each get their own one-line InputError naming the path.

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>

namespace posebench::recognizer {

// FNV-1a, 64 bit (offset basis 0xcbf29ce484222325, prime 0x100000001b3).
std::uint64_t Fnv1a64(std::string_view bytes);

// Appends little-endian values to a byte string (the payload).
class BinaryWriter {
 public:
  void U32(std::uint32_t value);
  void U64(std::uint64_t value);
  void I32(std::int32_t value) { U32(static_cast<std::uint32_t>(value)); }
  void F32(float value);
  void F64(double value);
  void F32s(std::span<const float> values);
  // u32 length, then the bytes.
  void String(std::string_view value);
  const std::string& bytes() const { return bytes_; }

 private:
  std::string bytes_;
};

// Reads what BinaryWriter wrote; running past the end throws InputError(path, "truncated ...").
class BinaryReader {
 public:
  BinaryReader(std::string_view bytes, std::filesystem::path path)
      : bytes_(bytes), path_(std::move(path)) {}
  std::uint32_t U32();
  std::uint64_t U64();
  std::int32_t I32() { return static_cast<std::int32_t>(U32()); }
  float F32();
  double F64();
  void F32s(std::span<float> values);
  std::string String();
  std::size_t remaining() const { return bytes_.size() - offset_; }
  // Throws InputError(path, "corrupt: N unread bytes") unless everything was read.
  void ExpectEnd() const;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::string_view Take(std::size_t count, const char* what);

  std::string_view bytes_;
  std::size_t offset_ = 0;
  std::filesystem::path path_;
};

// Writes the container atomically (temporary + rename, core/atomic_file.h).
void WriteBinaryFile(const std::filesystem::path& path, std::string_view kind,
                     std::uint32_t format_version, std::string_view payload);

// The payload of a container of this kind and version. Throws InputError(path, reason) for an
// unreadable file, "not a posebench <kind> file" (wrong magic or another kind), "format version N,
// this build reads M", "truncated ..." and "corrupt (checksum mismatch)".
std::string ReadBinaryFile(const std::filesystem::path& path, std::string_view kind,
                           std::uint32_t format_version);

}  // namespace posebench::recognizer
