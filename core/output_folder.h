#pragma once
// The one output-folder check of the jobs (turntable, render, scene, occlusion, train,
// make-objects): run before anything is written, so that bad input leaves nothing behind.

#include <filesystem>

namespace posebench {

// Checks, writing nothing, that `folder` can take a job's files: it is a writable folder, or it
// does not exist and its nearest existing ancestor is a writable folder (so it can be created).
// Throws InputError naming the folder and the reason. Returns whether the folder exists and holds
// anything (leftover temporaries of a killed run aside); each job then refuses, resumes or clears
// it by its own rule (--overwrite, --resume).
bool CheckOutputFolder(const std::filesystem::path& folder);

}  // namespace posebench
