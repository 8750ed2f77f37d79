#pragma once
// Writing files so that nothing half-written is ever seen: each file goes to a temporary sibling
// (hidden, suffix kAtomicTemporarySuffix, so globs like *.png or *.json never match it) and is
// renamed over the target. A reader sees the old file or the new one, never a part of either.
//
// This protects against an interrupted or failing process, which is what DESIGN.md asks for. It
// does not fsync, so it does not promise anything about a power loss.

#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace posebench {

inline constexpr std::string_view kAtomicTemporarySuffix = ".posebench-tmp";

// Writes contents to path via a temporary and a rename; creates the parent folders.
// Throws InputError naming the path when the folder or the file cannot be written.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

// Writes several files: first every temporary, then the renames in the given order, so the window
// in which some are new and some old is a few renames long (not the time to write them).
void WriteFilesAtomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& path_and_contents);

// Whether a file name is one of our temporaries (left behind when a process was killed).
bool IsAtomicTemporary(const std::filesystem::path& path);

// Removes our leftover temporaries directly inside folder (not recursively); returns how many.
// Only those of processes that are gone (the name holds the writer's pid): a temporary of a live
// process, this one or a concurrent shard writing into the same dataset, is still being written.
int RemoveAtomicTemporaries(const std::filesystem::path& folder);

// The whole content of a file; throws InputError naming the path when it cannot be read.
std::string ReadFileContents(const std::filesystem::path& path);

// Every regular file under root, by its path relative to root, with its bytes (to compare two
// datasets byte for byte).
std::map<std::string, std::string> ReadTreeContents(const std::filesystem::path& root);

}  // namespace posebench
