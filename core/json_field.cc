#include "core/json_field.h"

#include <cmath>

#include <Eigen/LU>
#include <Eigen/SVD>

#include "core/atomic_file.h"
#include "core/error.h"

namespace posebench {

using nlohmann::json;

JsonField::JsonField(const json& value, std::filesystem::path file, std::string key_path)
    : value_(value), file_(std::move(file)), key_path_(std::move(key_path)) {}

void JsonField::Fail(const std::string& reason) const {
  throw InputError(file_, key_path_.empty() ? reason : key_path_ + ": " + reason);
}

JsonField JsonField::Get(const std::string& key) const {
  if (!value_.is_object()) Fail("expected an object");
  const auto it = value_.find(key);
  if (it == value_.end()) Fail("missing key '" + key + "'");
  return JsonField(*it, file_, key_path_.empty() ? key : key_path_ + "." + key);
}

void JsonField::CheckKeys(std::initializer_list<const char*> allowed) const {
  if (!value_.is_object()) Fail("expected an object");
  for (const auto& [key, unused] : value_.items()) {
    bool known = false;
    for (const char* a : allowed) known |= key == a;
    if (!known) {
      std::string list;
      for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      JsonField(value_, file_, key_path_.empty() ? key : key_path_ + "." + key)
          .Fail("unknown key (known here: " + list + ")");
    }
  }
}

size_t JsonField::ArraySize() const {
  if (!value_.is_array()) Fail("expected an array");
  return value_.size();
}

JsonField JsonField::At(size_t index) const {
  if (!value_.is_array() || index >= value_.size()) Fail("no element " + std::to_string(index));
  return JsonField(value_[index], file_, key_path_ + "[" + std::to_string(index) + "]");
}

double JsonField::Number() const {
  if (!value_.is_number()) Fail("expected a number");
  const double number = value_.get<double>();
  if (!std::isfinite(number)) Fail("expected a finite number");
  return number;
}

int JsonField::Int() const {
  const double number = Number();
  if (number != std::floor(number) || std::abs(number) > 2147483647.0) Fail("expected an integer");
  return static_cast<int>(number);
}

bool JsonField::Bool() const {
  if (!value_.is_boolean()) Fail("expected true or false");
  return value_.get<bool>();
}

std::string JsonField::String() const {
  if (!value_.is_string()) Fail("expected a string");
  return value_.get<std::string>();
}

std::vector<double> JsonField::Numbers(size_t count) const {
  const std::string expected = "expected " + std::to_string(count) + " numbers";
  if (!value_.is_array() || value_.size() != count) Fail(expected);
  std::vector<double> numbers;
  for (const auto& element : value_) {
    if (!element.is_number() || !std::isfinite(element.get<double>())) Fail(expected);
    numbers.push_back(element.get<double>());
  }
  return numbers;
}

Eigen::Matrix3d JsonField::Rotation() const {
  // Datasets round their matrices, so one within 1e-3 of a rotation is projected onto the
  // nearest rotation; anything farther is an error.
  const std::vector<double> numbers = Numbers(9);
  const Eigen::Matrix3d matrix =
      Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(numbers.data());
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(matrix, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d nearest = svd.matrixU() * svd.matrixV().transpose();
  if (nearest.determinant() < 0 || (nearest - matrix).cwiseAbs().maxCoeff() > 1e-3)
    Fail("not a rotation matrix");
  return nearest;
}

double JsonField::NumberOr(const std::string& key, double fallback) const {
  return Has(key) ? Get(key).Number() : fallback;
}
int JsonField::IntOr(const std::string& key, int fallback) const {
  return Has(key) ? Get(key).Int() : fallback;
}
bool JsonField::BoolOr(const std::string& key, bool fallback) const {
  return Has(key) ? Get(key).Bool() : fallback;
}
std::string JsonField::StringOr(const std::string& key, const std::string& fallback) const {
  return Has(key) ? Get(key).String() : fallback;
}

json ParseJsonFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, "missing");
  if (std::filesystem::is_directory(path, ec))
    throw InputError(path, "is a directory, not a JSON file");
  const std::string text = ReadFileContents(path);
  try {
    return json::parse(text);
  } catch (const json::exception& error) {
    // Syntax errors and numbers out of range (1e999) alike.
    throw InputError(path, "not valid JSON: " + WithoutJsonExceptionTags(error.what()));
  }
}

std::string WithoutJsonExceptionTags(std::string text) {
  for (size_t tag = text.find("[json.exception."); tag != std::string::npos;
       tag = text.find("[json.exception.", tag)) {
    const size_t end = text.find("] ", tag);
    text.erase(tag, end == std::string::npos ? std::string::npos : end + 2 - tag);
  }
  return text;
}

}  // namespace posebench
