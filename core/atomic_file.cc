#include "core/atomic_file.h"

#include <unistd.h>

#include <atomic>
#include <cerrno>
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

int RemoveAtomicTemporaries(const std::filesystem::path& folder) {
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec)) return 0;
  int removed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    if (entry.is_regular_file(ec) && IsAtomicTemporary(entry.path()) &&
        std::filesystem::remove(entry.path(), ec))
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
