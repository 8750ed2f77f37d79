#pragma once
// BOP results files (bop_toolkit docs/bop_challenge_2019.md, bop_toolkit_lib/inout.py
// load_bop_results / save_bop_results):
//
//   scene_id,im_id,obj_id,score,R,t,time
//   48,1,2,0.97,r11 r12 r13 r21 r22 r23 r31 r32 r33,t1 t2 t3,0.125
//
// R is cam_R_m2c row-wise, t is cam_t_m2c in millimeters (numbers separated by spaces), time is
// the wall time in seconds spent on the whole image (the same for every row of an image), -1 when
// unknown. Inside the program the pose is a Pose in meters.

#include <filesystem>
#include <span>
#include <vector>

#include "core/pose.h"

namespace posebench {

// One row of a BOP results file: one pose estimate of one object instance in one image.
struct BopResult {
  int scene_id = 0;
  int im_id = 0;
  int obj_id = 0;
  double score = 0;     // confidence, higher is better
  Pose cam_from_model;  // model frame = BOP's (models/obj_*.ply), translation in meters
  double time_s = -1;   // seconds for the whole image, -1 when unknown
  int source_line = 0;  // line of the file ReadBopResults read it from (1-based), 0 otherwise
};

// Writes the rows atomically (temporary + rename) with the BOP header. The formatting is
// deterministic (%.12g: R and t round-trip to ~1e-12 relative) so that the same results always
// give the same bytes. Throws InputError naming the path when it cannot be written.
void WriteBopResults(const std::filesystem::path& path, std::span<const BopResult> results);

// Reads a BOP results CSV. As bop_toolkit, the header line is optional (it is skipped when the
// first line contains it). Blank lines and '\r' line ends are tolerated. Every other problem is an
// InputError "<path>:line N: <reason>": a number of fields other than 7, a field that is not a
// number (or an integer for the ids), NaN or inf, R not 9 numbers or t not 3, a negative id, R not
// a rotation (max |R^T R - I| > 1e-3 or det <= 0; within that tolerance R is projected onto the
// nearest rotation, since results files round their numbers).
std::vector<BopResult> ReadBopResults(const std::filesystem::path& path);

// BOP's average time per image (eval_bop19_pose.py): the mean over images of their time, or -1
// when any row has no time (< 0). Rows of one image whose times differ by more than 1 ms are an
// InputError naming `source` (the results file) and the image, as bop_toolkit refuses them.
double AverageTimePerImageS(std::span<const BopResult> results,
                            const std::filesystem::path& source);

}  // namespace posebench
