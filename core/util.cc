#include "core/util.h"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <sstream>

namespace posebench {

double Median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

std::string Id06(int id) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "%06d", id);
  return buffer;
}

std::string FormatNumber(double value) {
  std::ostringstream text;
  text << value;
  return text.str();
}

}  // namespace posebench
