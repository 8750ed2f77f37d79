#include "core/error.h"

namespace posebench::internal {

void ThrowCheckError(const char* file, int line, const char* condition,
                     const std::string& message) {
  std::string text =
      std::string(file) + ":" + std::to_string(line) + ": check failed: " + condition;
  if (!message.empty()) text += ": " + message;
  throw CheckError(text);
}

}  // namespace posebench::internal
