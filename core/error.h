#pragma once
// Errors. Two kinds, kept apart because the CLI treats them differently:
//  - InputError: bad external input (a file, a JSON key, a flag). The message names the path or key
//    and the reason; the CLI prints it on one line and exits with code 2.
//  - CheckError: a broken precondition inside the program (a bug). Thrown by POSEBENCH_CHECK, so a
//    test can catch it and nothing aborts; the CLI exits with code 1.
// Expected outcomes ("nothing found", "did not converge") are values, not errors.

#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>

namespace posebench {

class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
  // "<path>: <reason>", the one-line form every input error takes.
  InputError(const std::filesystem::path& path, const std::string& reason)
      : std::runtime_error(path.string() + ": " + reason) {}
};

class CheckError : public std::logic_error {
 public:
  explicit CheckError(const std::string& message) : std::logic_error(message) {}
};

namespace internal {
[[noreturn]] void ThrowCheckError(const char* file, int line, const char* condition,
                                  const std::string& message);
}  // namespace internal

}  // namespace posebench

// POSEBENCH_CHECK(cond) << "optional message";  throws posebench::CheckError when cond is false.
#define POSEBENCH_CHECK(condition)                                                     \
  for (bool posebench_check_ok_ = static_cast<bool>(condition); !posebench_check_ok_;) \
  ::posebench::internal::CheckMessage(__FILE__, __LINE__, #condition).stream()

namespace posebench::internal {
// Collects the streamed message and throws from its destructor (the CHECK macro's tail).
class CheckMessage {
 public:
  CheckMessage(const char* file, int line, const char* condition)
      : file_(file), line_(line), condition_(condition) {}
  [[noreturn]] ~CheckMessage() noexcept(false) {
    ThrowCheckError(file_, line_, condition_, stream_.str());
  }
  std::ostringstream& stream() { return stream_; }

 private:
  const char* file_;
  int line_;
  const char* condition_;
  std::ostringstream stream_;
};
}  // namespace posebench::internal
