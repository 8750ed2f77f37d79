#pragma once
// Internal to core/bop: what the BOP dataset's pieces (JSON, images, gt_info, writer, reader)
// share, the files' unit and the layout's file names.

#include <cstdio>
#include <string>
#include "core/util.h"

namespace posebench::internal {

inline std::string ImageName(int im_id) { return Id06(im_id) + ".png"; }
inline std::string MaskName(int im_id, int gt_id) {
  return Id06(im_id) + "_" + Id06(gt_id) + ".png";
}

}  // namespace posebench::internal
