// `posebench recognize --command "..."`: any program as a recognizer, by the BOP challenge's own
// contract (pipelines/recognize/README.md would repeat it; see recognize.h).

#include "pipelines/recognize/external.h"

#include <sys/wait.h>

#include <chrono>
#include <cstdlib>
#include <map>
#include <set>
#include <string>

#include "core/atomic_file.h"
#include "core/bop/bop_dataset.h"
#include "core/bop/results_csv.h"
#include "core/bop/stage_timing.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/util.h"
#include "pipelines/recognize/dataset_frames.h"

namespace posebench::pipelines::internal {
namespace fs = std::filesystem;

namespace {

// 'text' quoted for /bin/sh.
std::string Quoted(const std::string& text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'')
      out += "'\\''";
    else
      out += c;
  }
  return out + "'";
}

std::string Replace(std::string text, const std::string& key, const std::string& value) {
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at)) {
    text.replace(at, key.size(), value);
    at += value.size();
  }
  return text;
}

}  // namespace

RecognizeSummary RunExternalRecognize(const RecognizeOptions& options, std::ostream* log) {
  const BopReader reader(options.data_dir);
  const std::vector<int> obj_ids = reader.ObjectIds();
  const std::set<int> known_objects(obj_ids.begin(), obj_ids.end());
  std::map<int, std::set<int>> images_of_scene;
  int images = 0;
  for (int scene_id : reader.SceneIds(options.split)) {
    const BopScene scene = reader.ReadScene(options.split, scene_id);
    for (int im_id : scene.ImageIds()) images_of_scene[scene_id].insert(im_id);
    images += int(images_of_scene[scene_id].size());
  }
  if (images == 0)
    throw InputError(reader.root() / options.split, "no images in split '" + options.split + "'");

  // The program writes into a folder of its own; only a checked file reaches --out.
  const fs::path work =
      options.out_csv.parent_path().empty()
          ? fs::path(".posebench_external_" + std::to_string(::getpid()))
          : options.out_csv.parent_path() / (".posebench_external_" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(work, ec);
  fs::create_directories(work, ec);
  if (ec) throw InputError(work, "cannot create the command's folder: " + ec.message());
  struct Cleanup {
    fs::path dir;
    ~Cleanup() {
      std::error_code ignored;
      fs::remove_all(dir, ignored);
    }
  } cleanup{work};
  const fs::path csv = fs::absolute(work / "results.csv");
  const std::string data = fs::absolute(options.data_dir).string();
  std::string command = options.command;
  command = Replace(command, "{data}", Quoted(data));
  command = Replace(command, "{split}", Quoted(options.split));
  command = Replace(command, "{out}", Quoted(csv.string()));
  command = Replace(command, "{threads}", std::to_string(ResolveThreadCount(options.threads)));
  const std::string environment =
      "POSEBENCH_DATA=" + Quoted(data) + " POSEBENCH_SPLIT=" + Quoted(options.split) +
      " POSEBENCH_OUT=" + Quoted(csv.string()) +
      " POSEBENCH_THREADS=" + std::to_string(ResolveThreadCount(options.threads));

  const auto start = std::chrono::steady_clock::now();
  const std::string in_dir =
      options.command_dir.empty() ? "" : "cd " + Quoted(options.command_dir.string()) + " && ";
  const int status = std::system((in_dir + environment + " /bin/sh -c " + Quoted(command)).c_str());
  const double seconds = SecondsSince(start);
  if (status == -1) throw std::runtime_error("--command: could not be started");
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw InputError("--command: '" + options.command + "' failed (" +
                     (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                        : std::string("killed by a signal")) +
                     "); no results written");
  if (!fs::exists(csv, ec))
    throw InputError("--command: '" + options.command +
                     "' wrote no results file (expected at {out} = $POSEBENCH_OUT)");
  std::vector<BopResult> rows;
  try {
    rows = ReadBopResults(csv);
  } catch (const InputError& e) {  // it names the command's file, which is about to go
    throw InputError("--command's results: " + std::string(e.what()));
  }
  const std::string name = "--command's results";
  for (const BopResult& row : rows) {
    const std::string where = name + ", line " + std::to_string(row.source_line) + ": ";
    if (!known_objects.count(row.obj_id))
      throw InputError(where + "obj_id " + std::to_string(row.obj_id) + " is not in " +
                       (reader.root() / "models" / "models_info.json").string());
    const auto scene = images_of_scene.find(row.scene_id);
    if (scene == images_of_scene.end())
      throw InputError(where + "scene_id " + std::to_string(row.scene_id) + " is not in " +
                       (reader.root() / options.split).string());
    if (!scene->second.count(row.im_id))
      throw InputError(where + "im_id " + std::to_string(row.im_id) + " is not in scene " +
                       std::to_string(row.scene_id));
  }
  AverageTimePerImageS(rows, csv);  // refuses rows of one image with different times
  // Rows without a time get the command's wall time spread over the split's images.
  const double per_image = seconds / double(images);
  for (BopResult& row : rows)
    if (row.time_s < 0) row.time_s = per_image;
  WriteBopResults(options.out_csv, rows);
  // A stage timing file of an earlier run beside --out would be taken for this one's.
  fs::remove(StageTimingPathFor(options.out_csv), ec);

  RecognizeSummary summary;
  summary.scenes = int(images_of_scene.size());
  summary.images = images;
  summary.detections = int(rows.size());
  summary.seconds = seconds;
  summary.mean_recognition_ms = 1e3 * per_image;
  if (log)
    *log << "external command: " << rows.size() << " estimates for " << images << " images of "
         << images_of_scene.size() << " scenes in " << Format("%.1f", seconds) << " s ("
         << Format("%.1f", 1e3 * per_image) << " ms per image); results in "
         << options.out_csv.string() << "\n";
  return summary;
}

}  // namespace posebench::pipelines::internal
