#include "core/bop/results_csv.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>
#include <utility>

#include <Eigen/SVD>

#include "core/atomic_file.h"
#include "core/error.h"

namespace posebench {
namespace {

constexpr std::string_view kHeader = "scene_id,im_id,obj_id,score,R,t,time";
// Results files round R; farther than this from a rotation, R is a mistake, not rounding.
constexpr double kRotationTolerance = 1e-3;

std::string FormatNumber(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.12g", value);
  return buffer;
}

std::string_view Trim(std::string_view text) {
  const auto is_space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!text.empty() && is_space(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_space(text.back())) text.remove_suffix(1);
  return text;
}

// Parses one line; throws InputError with the line's location.
class LineParser {
 public:
  LineParser(const std::filesystem::path& path, int line_number)
      : location_(path.string() + ":line " + std::to_string(line_number)) {}

  [[noreturn]] void Fail(const std::string& reason) const { throw InputError(location_, reason); }

  int Id(std::string_view field, const char* name) const {
    field = Trim(field);
    int value = 0;
    const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
    if (field.empty() || ec != std::errc() || end != field.data() + field.size())
      Fail(std::string(name) + ": expected an integer, got '" + std::string(field) + "'");
    if (value < 0) Fail(std::string(name) + ": must not be negative, got " + std::to_string(value));
    return value;
  }

  double Number(std::string_view field, const std::string& name) const {
    field = Trim(field);
    // std::stod would accept "1.5abc" and "nan"; from_chars with a full-length check does not
    // accept trailing text, and NaN/inf are rejected below.
    double value = 0;
    const char* begin = field.data();
    if (!field.empty() && field.front() == '+') ++begin;  // from_chars refuses a leading '+'
    const auto [end, ec] = std::from_chars(begin, field.data() + field.size(), value);
    if (field.empty() || ec != std::errc() || end != field.data() + field.size())
      Fail(name + ": expected a number, got '" + std::string(field) + "'");
    if (!std::isfinite(value)) Fail(name + ": must be finite, got '" + std::string(field) + "'");
    return value;
  }

  std::vector<double> Numbers(std::string_view field, size_t count, const char* name) const {
    std::vector<double> values;
    size_t start = 0;
    while (true) {
      while (start < field.size() && (field[start] == ' ' || field[start] == '\t')) ++start;
      if (start >= field.size()) break;
      size_t end = start;
      while (end < field.size() && field[end] != ' ' && field[end] != '\t') ++end;
      values.push_back(Number(field.substr(start, end - start),
                              std::string(name) + "[" + std::to_string(values.size()) + "]"));
      start = end;
    }
    if (values.size() != count)
      Fail(std::string(name) + ": expected " + std::to_string(count) +
           " space-separated numbers, got " + std::to_string(values.size()));
    return values;
  }

 private:
  std::string location_;
};

}  // namespace

void WriteBopResults(const std::filesystem::path& path, std::span<const BopResult> results) {
  std::string text(kHeader);
  text += '\n';
  for (const BopResult& result : results) {
    const Eigen::Matrix3d rotation = result.cam_from_model.RotationMatrix();
    const Eigen::Vector3d t_mm = result.cam_from_model.translation() * 1000.0;
    text += std::to_string(result.scene_id) + ',' + std::to_string(result.im_id) + ',' +
            std::to_string(result.obj_id) + ',' + FormatNumber(result.score) + ',';
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) {
        if (row + col > 0) text += ' ';
        text += FormatNumber(rotation(row, col));
      }
    }
    text += ',';
    for (int i = 0; i < 3; ++i) {
      if (i > 0) text += ' ';
      text += FormatNumber(t_mm[i]);
    }
    text += ',' + FormatNumber(result.time_s) + '\n';
  }
  WriteFileAtomically(path, text);
}

std::vector<BopResult> ReadBopResults(const std::filesystem::path& path) {
  const std::string contents = ReadFileContents(path);
  std::vector<BopResult> results;
  size_t line_start = 0;
  int line_number = 0;
  while (line_start < contents.size()) {
    size_t line_end = contents.find('\n', line_start);
    if (line_end == std::string::npos) line_end = contents.size();
    const std::string_view line =
        Trim(std::string_view(contents).substr(line_start, line_end - line_start));
    line_start = line_end + 1;
    ++line_number;
    if (line.empty()) continue;
    // bop_toolkit skips the first line when it contains the header.
    if (line_number == 1 && line.find(kHeader) != std::string_view::npos) continue;

    const LineParser parser(path, line_number);
    std::vector<std::string_view> fields;
    size_t field_start = 0;
    while (true) {
      const size_t comma = line.find(',', field_start);
      if (comma == std::string_view::npos) {
        fields.push_back(line.substr(field_start));
        break;
      }
      fields.push_back(line.substr(field_start, comma - field_start));
      field_start = comma + 1;
    }
    if (fields.size() != 7)
      parser.Fail("expected 7 comma-separated fields (" + std::string(kHeader) + "), got " +
                  std::to_string(fields.size()));

    BopResult result;
    result.source_line = line_number;
    result.scene_id = parser.Id(fields[0], "scene_id");
    result.im_id = parser.Id(fields[1], "im_id");
    result.obj_id = parser.Id(fields[2], "obj_id");
    result.score = parser.Number(fields[3], "score");
    const std::vector<double> r = parser.Numbers(fields[4], 9, "R");
    const std::vector<double> t_mm = parser.Numbers(fields[5], 3, "t");
    result.time_s = parser.Number(fields[6], "time");

    const Eigen::Matrix3d matrix =
        Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.data());
    const double orthogonality_error =
        (matrix.transpose() * matrix - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    if (!(orthogonality_error <= kRotationTolerance) || matrix.determinant() <= 0) {
      char reason[160];
      std::snprintf(reason, sizeof(reason),
                    "R is not a rotation matrix (max |R^T R - I| = %.3g, tolerance %.0e; det = "
                    "%.3g, must be > 0)",
                    orthogonality_error, kRotationTolerance, matrix.determinant());
      parser.Fail(reason);
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(matrix, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d nearest = svd.matrixU() * svd.matrixV().transpose();
    result.cam_from_model =
        Pose(Eigen::Quaterniond(nearest), Eigen::Vector3d(t_mm[0], t_mm[1], t_mm[2]) / 1000.0);
    results.push_back(result);
  }
  return results;
}

double AverageTimePerImageS(std::span<const BopResult> results,
                            const std::filesystem::path& source) {
  std::map<std::pair<int, int>, double> times;  // (scene_id, im_id) -> seconds
  for (const BopResult& result : results) {
    if (result.time_s < 0) return -1;
    const auto [it, inserted] =
        times.emplace(std::pair(result.scene_id, result.im_id), result.time_s);
    if (!inserted && std::abs(it->second - result.time_s) > 0.001)
      throw InputError(source, "scene_id " + std::to_string(result.scene_id) + " im_id " +
                                   std::to_string(result.im_id) + ": rows give different times (" +
                                   FormatNumber(it->second) + " s and " +
                                   FormatNumber(result.time_s) +
                                   " s); BOP wants one time per image");
  }
  if (times.empty()) return -1;
  double sum = 0;
  for (const auto& [key, time_s] : times) sum += time_s;
  return sum / static_cast<double>(times.size());
}

}  // namespace posebench
