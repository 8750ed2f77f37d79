#pragma once
// Internal to core/bop: what the BOP dataset's pieces (JSON, images, gt_info, writer, reader)
// share, the files' unit and the layout's file names.

#include <cstdio>
#include <string>

namespace posebench::internal {

// BOP's files are in millimeters, the program in meters.
inline constexpr double kMmPerM = 1000.0;

// An id as the layout writes it in folder and file names: 6 digits, zero-padded.
inline std::string Id06(int id) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%06d", id);
  return buffer;
}

inline std::string ImageName(int im_id) { return Id06(im_id) + ".png"; }
inline std::string MaskName(int im_id, int gt_id) {
  return Id06(im_id) + "_" + Id06(gt_id) + ".png";
}

}  // namespace posebench::internal
