#pragma once
// posebench vocab: the visual vocabulary of seed 000 (sec. 3.2) from SIFT descriptors of natural
// images (no depth needed): k-means with `words` centres over a seeded random subset of at most
// `max_descriptors` descriptors, written as a recognizer vocabulary file.
//
// Flags (main.cc): --images DIR... --words 200 --max-descriptors 100000 --seed 0 --out FILE
// [--overwrite].

#include <cstdint>
#include <filesystem>
#include <ostream>
#include <vector>

namespace posebench::pipelines {

struct VocabOptions {
  std::vector<std::filesystem::path>
      image_dirs;                // --images: folders searched recursively for .png/.jpg/.jpeg
  int words = 200;               // --words: vocabulary size (k of k-means), >= 2
  int max_descriptors = 100000;  // --max-descriptors: descriptors clustered, a seeded random subset
  std::uint64_t seed = 0;        // --seed: subsampling and k-means++ initialisation
  std::filesystem::path out;     // --out: the vocabulary file to write
  bool overwrite = false;        // --overwrite: replace an existing out file
  // Throws InputError naming the flag (or the path) when a value is impossible.
  void Check() const;
};

// The images RunVocab reads: every .png/.jpg/.jpeg (any case) under the folders, recursively,
// sorted by path so the result does not depend on directory order. Throws InputError when a
// folder is missing or none holds an image.
std::vector<std::filesystem::path> CollectImages(const std::vector<std::filesystem::path>& dirs);

// Collects images, extracts SIFT descriptors, subsamples, clusters, writes `out` atomically and
// logs one summary line (images, descriptors, words, seconds) to *log when log is not null.
// Bad input (no images, an unreadable image, out exists without overwrite, words < 2, fewer
// descriptors than words) throws InputError naming the path or the flag.
void RunVocab(const VocabOptions& options, std::ostream* log);

}  // namespace posebench::pipelines
