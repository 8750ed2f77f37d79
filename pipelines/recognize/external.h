#pragma once
// `posebench recognize --command "CMD"`: any program as a recognizer, by the BOP challenge's own
// contract: it reads a BOP dataset and writes a BOP results CSV. CMD runs under /bin/sh (in
// command_dir when given: a suite's folder) with
// {data} (the dataset root, absolute), {split}, {out} (the CSV to write) and {threads} replaced
// (quoted), and the same in POSEBENCH_DATA, POSEBENCH_SPLIT, POSEBENCH_OUT, POSEBENCH_THREADS.
// Its CSV is checked (the format, known obj_ids, scenes and images of the split, one time per
// image) before it is written to --out; rows without a time (-1) get the command's wall time
// spread over the split's images. A failing command, a missing or malformed file: one line, exit
// 2, nothing written.

#include <ostream>

#include "pipelines/recognize/recognize.h"

namespace posebench::pipelines::internal {

RecognizeSummary RunExternalRecognize(const RecognizeOptions& options, std::ostream* log);

}  // namespace posebench::pipelines::internal
