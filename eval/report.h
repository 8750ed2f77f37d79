#pragma once
// The report of `posebench evaluate` in one folder: metrics.json (metrics.h), the plots
// (report_plots.h), an overlay of the estimates on each of a few frames, and report.html (offline:
// relative image paths, no scripts, no network). The file list is in README.md. Frames are read
// through the BopReader, renders come from the Evaluation's callback: no sim/ here.

#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/bop/bop_dataset.h"
#include "eval/metrics.h"

namespace posebench::eval {

// The summary table: (figure, value as printed), in the order of report.html.
using TableRows = std::vector<std::pair<std::string, std::string>>;

struct ReportOptions {
  std::filesystem::path out_dir;            // REPORT_DIR, created
  int overlay_images = 6;                   // frames with overlays in report.html, >= 0
  std::map<int, std::string> object_names;  // obj_id -> name; missing ids show as "obj N"
};

// Encodes every file of the report in memory first and then writes them (temporaries, then
// renames; report.html last), so a failure leaves no half-written report. Returns the summary
// table that report.html shows.
TableRows WriteReport(const BopReader& reader, const eval::Evaluation& state,
                      const eval::EvaluateSummary& summary, const ReportOptions& options);

}  // namespace posebench::eval
