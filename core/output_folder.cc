#include "core/output_folder.h"

#include <unistd.h>

#include <string>
#include <system_error>

#include "core/atomic_file.h"
#include "core/error.h"

namespace posebench {

namespace fs = std::filesystem;

bool CheckOutputFolder(const fs::path& folder) {
  std::error_code ec;
  if (fs::exists(folder, ec)) {
    if (!fs::is_directory(folder, ec)) throw InputError(folder, "exists and is not a folder");
    if (access(folder.c_str(), W_OK | X_OK) != 0)
      throw InputError(folder, "the output folder is not writable");
    // Temporaries a killed run left before its first file was complete do not count: the
    // folder is as empty as before that run.
    bool holds_files = false;
    for (const auto& entry : fs::directory_iterator(folder, ec)) {
      if (!entry.is_regular_file(ec) || !IsAtomicTemporary(entry.path())) {
        holds_files = true;
        break;
      }
    }
    if (ec) throw InputError(folder, "cannot be read: " + ec.message());
    return holds_files;
  }
  // The nearest existing ancestor must be a writable folder, so that it can be created.
  fs::path ancestor = fs::absolute(folder, ec).parent_path();
  while (!ancestor.empty() && !fs::exists(ancestor, ec) && ancestor != ancestor.root_path())
    ancestor = ancestor.parent_path();
  if (!fs::is_directory(ancestor, ec))
    throw InputError(folder, "cannot be created: " + ancestor.string() + " is not a folder");
  if (access(ancestor.c_str(), W_OK | X_OK) != 0)
    throw InputError(folder, "cannot be created: " + ancestor.string() + " is not writable");
  return false;
}

}  // namespace posebench
