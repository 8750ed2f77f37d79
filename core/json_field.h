#pragma once
// Reading JSON input files with errors that name the file and the key path, e.g.
//   scenes/demo.json: objects[2].mass_kg: must be positive, got 0
// One reader for every JSON input (BOP files, scene files, suites), so every error looks alike.

#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace posebench {

class JsonField {
 public:
  // `value` must outlive the field (and every field taken from it).
  JsonField(const nlohmann::json& value, std::filesystem::path file, std::string key_path);

  // Throws InputError("<file>: <key path>: <reason>").
  [[noreturn]] void Fail(const std::string& reason) const;

  const nlohmann::json& value() const { return value_; }
  bool Has(const std::string& key) const { return value_.is_object() && value_.contains(key); }
  // The member `key`; fails when this is not an object or the key is missing.
  JsonField Get(const std::string& key) const;
  // Fails naming the first key of this object that is not in `allowed` (catches typos).
  void CheckKeys(std::initializer_list<const char*> allowed) const;

  size_t ArraySize() const;
  JsonField At(size_t index) const;

  double Number() const;  // finite
  int Int() const;
  bool Bool() const;
  std::string String() const;
  std::vector<double> Numbers(size_t count) const;  // an array of exactly `count` finite numbers
  // A rotation matrix saved row-wise; within 1e-3 of a rotation it is projected onto it.
  Eigen::Matrix3d Rotation() const;

  // Optional members with defaults: absent -> default; present with the wrong type -> Fail.
  double NumberOr(const std::string& key, double fallback) const;
  int IntOr(const std::string& key, int fallback) const;
  bool BoolOr(const std::string& key, bool fallback) const;
  std::string StringOr(const std::string& key, const std::string& fallback) const;

  const std::filesystem::path& file() const { return file_; }
  const std::string& key_path() const { return key_path_; }

 private:
  const nlohmann::json& value_;
  std::filesystem::path file_;
  std::string key_path_;
};

// Parses a JSON file; a missing file or a syntax error is an InputError naming the file (and
// nlohmann's line and column).
nlohmann::json ParseJsonFile(const std::filesystem::path& path);

// text without nlohmann's exception tags ("[json.exception.out_of_range.406] "), which say nothing
// to a user; wherever they stand in it (tinygltf passes them on inside its own messages).
std::string WithoutJsonExceptionTags(std::string text);

}  // namespace posebench
