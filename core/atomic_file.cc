#include "core/atomic_file.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "core/error.h"

namespace posebench {
namespace {

// Unique per process and call, so concurrent writers (threads or shard processes) never share one.
std::filesystem::path TemporaryPathFor(const std::filesystem::path& path) {
  static std::atomic<unsigned long> counter{0};
  // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "." + std::string temporaries.
  std::string name(1, '.');
  name += path.filename().string();
  name += '.';
  name += std::to_string(::getpid());
  name += '.';
  name += std::to_string(counter++);
  name += kAtomicTemporarySuffix;
  return path.parent_path() / name;
}

void CreateParent(const std::filesystem::path& path) {
  if (!path.has_parent_path()) return;
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  if (ec) throw InputError(path.parent_path(), "cannot create folder: " + ec.message());
}

// The kill-and-resume tests' hook: with POSEBENCH_TEST_KILL_AFTER_WRITES=N in the environment,
// the process kills itself (SIGKILL, as a user's kill -9 or the OOM killer would) right after its
// N-th temporary is written and before it is renamed into place: the worst moment to die.
void MaybeKillForTest() {
  static const long kill_after = [] {
    const char* text = std::getenv("POSEBENCH_TEST_KILL_AFTER_WRITES");
    return text ? std::atol(text) : 0L;
  }();
  static std::atomic<long> writes{0};
  if (kill_after > 0 && ++writes == kill_after) ::raise(SIGKILL);
}

std::filesystem::path WriteTemporary(const std::filesystem::path& path, std::string_view contents) {
  CreateParent(path);
  const std::filesystem::path temporary = TemporaryPathFor(path);
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path, std::string("cannot write: ") + std::strerror(errno));
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(temporary, ec);
      throw InputError(path, "write failed (disk full?)");
    }
  }
  MaybeKillForTest();
  return temporary;
}

void RenameOver(const std::filesystem::path& temporary, const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(temporary, ignored);
    throw InputError(path, "cannot rename the temporary over it: " + ec.message());
  }
}

}  // namespace

void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents) {
  RenameOver(WriteTemporary(path, contents), path);
}

void WriteFilesAtomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& path_and_contents) {
  std::vector<std::filesystem::path> temporaries;
  try {
    for (const auto& [path, contents] : path_and_contents)
      temporaries.push_back(WriteTemporary(path, contents));
  } catch (...) {
    std::error_code ec;
    for (const auto& temporary : temporaries) std::filesystem::remove(temporary, ec);
    throw;
  }
  for (size_t i = 0; i < temporaries.size(); ++i)
    RenameOver(temporaries[i], path_and_contents[i].first);
}

bool IsAtomicTemporary(const std::filesystem::path& path) {
  const std::string name = path.filename().string();
  return name.size() > kAtomicTemporarySuffix.size() + 1 && name.front() == '.' &&
         name.ends_with(kAtomicTemporarySuffix);
}

namespace {

// Whether the process that wrote a temporary (".NAME.PID.N.posebench-tmp") is still running. A
// name without a readable pid counts as gone. (A pid reused by an unrelated process keeps a
// leftover until that process ends: harmless, it is hidden and matches no glob.)
bool WriterIsAlive(const std::filesystem::path& temporary) {
  std::string stem = temporary.filename().string();
  stem.resize(stem.size() - kAtomicTemporarySuffix.size());
  const size_t counter_dot = stem.rfind('.');
  if (counter_dot == std::string::npos || counter_dot == 0) return false;
  const size_t pid_dot = stem.rfind('.', counter_dot - 1);
  if (pid_dot == std::string::npos) return false;
  const std::string pid_text = stem.substr(pid_dot + 1, counter_dot - pid_dot - 1);
  if (pid_text.empty() || pid_text.size() > 9 ||
      pid_text.find_first_not_of("0123456789") != std::string::npos)
    return false;
  const pid_t pid = static_cast<pid_t>(std::stol(pid_text));
  if (pid <= 0) return false;
  return pid == ::getpid() || ::kill(pid, 0) == 0 || errno == EPERM;
}

}  // namespace

int RemoveAtomicTemporaries(const std::filesystem::path& folder) {
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) return 0;
  int removed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    if (entry.is_regular_file(ec) && IsAtomicTemporary(entry.path()) &&
        !WriterIsAlive(entry.path()) && std::filesystem::remove(entry.path(), ec))
      ++removed;
  }
  return removed;
}

std::string ReadFileContents(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open: " + std::string(std::strerror(errno)));
  std::ostringstream contents;
  contents << in.rdbuf();
  if (in.bad()) throw InputError(path, "read failed");
  return contents.str();
}

std::map<std::string, std::string> ReadTreeContents(const std::filesystem::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root))
    if (entry.is_regular_file())
      files[std::filesystem::relative(entry.path(), root).string()] =
          ReadFileContents(entry.path());
  return files;
}

}  // namespace posebench
