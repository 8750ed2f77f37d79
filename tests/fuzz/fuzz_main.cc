// The fuzz test of every parser the posebench CLI exposes (tests/fuzz/README.md): seeded
// mutations of seed inputs, one posebench process per case, each judged by the CLI's contract
// (exit 0; or exit 1 or 2 with exactly one line on stderr, which for exit 2 names the file or key).
//
//   tests_fuzz [--posebench BIN] [--source DIR] [--seed S] [--cases N] [--timeout S]
//              [--jobs J] [--target SUBSTRING] [--case TARGET:N] [--keep-failures DIR]
//              [--work DIR] [--verbose]
// Exit code: 0 when every case passed, 1 when one failed, 2 for bad flags or seeds.

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/fuzz/mutator.h"
#include "tests/fuzz/runner.h"
#include "tests/fuzz/seeds.h"

#ifndef POSEBENCH_DEFAULT_SOURCE_DIR
#define POSEBENCH_DEFAULT_SOURCE_DIR "."
#endif
#ifndef POSEBENCH_DEFAULT_BINARY_DIR
#define POSEBENCH_DEFAULT_BINARY_DIR "."
#endif

namespace posebench::fuzz {
namespace {

namespace fs = std::filesystem;

struct Options {
  fs::path posebench;
  fs::path source_dir;
  std::uint64_t seed = 1;
  std::size_t cases = 200;  // over all targets, shared by their weights
  ProcessLimits limits;
  double report_memory_mib = 2048;  // a case above this peak is a failure ("memory")
  int jobs = 2;
  std::string target_filter;  // only targets whose name contains it
  std::string only_case;      // "TARGET:N": just that case
  fs::path keep_failures;
  fs::path work;
  bool verbose = false;
};

// A file of the case folder that a case may mutate.
struct Mutable {
  std::string path;  // relative to the case folder
  Format format;
};

// One way to run a target: what to copy into the case folder, what may be mutated, the command.
struct Variant {
  std::vector<std::pair<fs::path, std::string>> inputs;  // seed file or folder -> case path
  std::vector<Mutable> mutables;
  std::vector<std::string> args;
  std::vector<std::size_t> flag_values;  // flag targets: indices into args of mutable values
  // Names an exit-2 message may give instead of the mutated file's: a glTF's .bin buffer holds
  // no names of its own, so "cube.gltf: index 99 out of range" is the right message for it.
  std::vector<std::string> also_named;
};

struct Target {
  std::string name;
  double weight;  // share of the cases
  std::vector<Variant> variants;
  std::vector<fs::path> donor_pngs;  // other PNGs a PNG may be replaced by (wrong size, type)
};

struct CaseResult {
  std::size_t target = 0, number = 0;
  std::string command, mutated, mutations;
  std::vector<std::string> names;  // what an exit-2 message must contain one of
  ProcessOutcome outcome;
  std::string failure;  // empty: passed
  bool noisy = false;   // exit 0 with text on stderr (reported, not a failure)
  fs::path case_dir;
  fs::path kept;
};

Format FormatOf(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".json") return Format::kJson;
  if (ext == ".png") return Format::kPng;
  if (ext == ".csv") return Format::kCsv;
  if (ext == ".pbmodel" || ext == ".pbvocab" || ext == ".ppfmodel" || ext == ".tangmodel" ||
      ext == ".liumodel" || ext == ".pbliu")
    return Format::kPosebenchBinary;
  if (ext == ".ply")
    return ReadBytes(path).find("format ascii") != std::string::npos ? Format::kPlyAscii
                                                                     : Format::kPlyBinary;
  return Format::kBytes;
}

// The files of a seed folder that `keep` accepts, as mutables under `prefix` in the case folder.
std::vector<Mutable> FilesOf(const fs::path& seed_dir, const std::string& prefix,
                             bool (*keep)(const std::string& relative)) {
  std::vector<Mutable> files;
  for (const auto& entry : fs::recursive_directory_iterator(seed_dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string relative = fs::relative(entry.path(), seed_dir).generic_string();
    if (keep(relative)) files.push_back({prefix + "/" + relative, FormatOf(entry.path())});
  }
  std::sort(files.begin(), files.end(),
            [](const Mutable& a, const Mutable& b) { return a.path < b.path; });
  return files;
}

bool EndsWith(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// What preview reads: the dataset's JSON and image 0 of scene 0.
bool PreviewFile(const std::string& f) {
  if (f.find("posebench_scenes/") == 0) return false;
  return EndsWith(f, ".json") || f.find("/000000.png") != std::string::npos ||
         f.find("/000000_0") != std::string::npos;
}
// What evaluate and recognize read: the JSON, the images, the models (not the PCL clouds).
bool DatasetFile(const std::string& f) {
  if (f.find("posebench_scenes/") == 0) return false;
  return EndsWith(f, ".json") || EndsWith(f, ".png") || EndsWith(f, ".ply");
}
// What train reads of a turntable: scene 1 (the first object) and the dataset's JSON.
bool TrainFile(const std::string& f) {
  return f.find("/") == std::string::npos || f.find("train/000001/") == 0;
}
bool ModelFile(const std::string& f) {
  return EndsWith(f, ".pbmodel") || EndsWith(f, ".pbvocab") || EndsWith(f, ".ppfmodel") ||
         EndsWith(f, ".tangmodel") || EndsWith(f, ".liumodel") || EndsWith(f, ".pbliu") ||
         EndsWith(f, ".json");
}

// The indices of the values of numeric flags in args (every flag but --frames-per-rev and
// --threads, whose large values are legitimate long jobs, and the file flags).
std::vector<std::size_t> ValuesOf(const std::vector<std::string>& args) {
  std::vector<std::size_t> values;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& flag = args[i - 1];
    if (flag.compare(0, 2, "--") == 0 && flag != "--frames-per-rev" && flag != "--threads" &&
        flag != "--mesh" && flag != "--out" && args[i].compare(0, 2, "--") != 0)
      values.push_back(i);
  }
  return values;
}

std::vector<Target> BuildTargets(const fs::path& seeds) {
  const fs::path cube = seeds / "cube";
  const auto mesh_info = [&](const std::string& file, Format format,
                             std::vector<std::string> companions = {}) {
    Variant v;
    v.inputs.push_back({cube / file, file});
    for (const std::string& c : companions) v.inputs.push_back({cube / c, c});
    v.mutables.push_back({file, format});
    v.args = {"mesh-info", file};
    return v;
  };
  std::vector<Target> targets;
  targets.push_back({"mesh-info/ply_ascii", 1, {mesh_info("cube.ply", Format::kPlyAscii)}, {}});
  {
    Variant bop_model;  // what posebench writes into models/: normals, UVs, a texture
    bop_model.inputs = {{seeds / "scene_data/models/obj_000001.ply", "obj_000001.ply"},
                        {seeds / "scene_data/models/obj_000001.png", "obj_000001.png"}};
    bop_model.mutables = {{"obj_000001.ply", Format::kPlyBinary}};
    bop_model.args = {"mesh-info", "obj_000001.ply"};
    targets.push_back({"mesh-info/ply_binary",
                       1,
                       {mesh_info("cube_binary.ply", Format::kPlyBinary), bop_model},
                       {}});
  }
  targets.push_back(
      {"mesh-info/obj", 1, {mesh_info("cube.obj", Format::kObj, {"cube.mtl", "tex.png"})}, {}});
  {
    Variant mtl = mesh_info("cube.obj", Format::kObj, {"cube.mtl", "tex.png"});
    mtl.mutables = {{"cube.mtl", Format::kMtl}};
    // The OBJ is the file the user named; "cube.obj: texture image 'te' not found" is right.
    mtl.also_named = {"cube.obj"};
    Variant texture = mtl;
    texture.mutables = {{"tex.png", Format::kPng}};
    texture.also_named.clear();
    targets.push_back({"mesh-info/obj_mtl_texture", 1, {mtl, texture}, {}});
  }
  targets.push_back(
      {"mesh-info/gltf", 1, {mesh_info("cube.gltf", Format::kGltf, {"cube.bin", "tex.png"})}, {}});
  {
    Variant bin = mesh_info("cube.gltf", Format::kGltf, {"cube.bin", "tex.png"});
    bin.mutables = {{"cube.bin", Format::kBytes}};
    bin.also_named = {"cube.gltf"};
    Variant texture = bin;
    texture.mutables = {{"tex.png", Format::kPng}};
    texture.also_named.clear();
    targets.push_back({"mesh-info/gltf_bin_texture", 0.7, {bin, texture}, {}});
  }
  {
    Variant textured;  // make-objects: an embedded PNG in the BIN chunk
    textured.inputs = {{seeds / "objects/obj_02_can.glb", "can.glb"}};
    textured.mutables = {{"can.glb", Format::kGlb}};
    textured.args = {"mesh-info", "can.glb"};
    Variant repo = textured;
    repo.inputs = {{seeds / "repo/obj_05_mug.glb", "mug.glb"}};
    repo.mutables = {{"mug.glb", Format::kGlb}};
    repo.args = {"mesh-info", "mug.glb"};
    targets.push_back(
        {"mesh-info/glb", 1.2, {mesh_info("cube.glb", Format::kGlb), textured, repo}, {}});
  }
  targets.push_back({"mesh-info/stl_ascii", 0.5, {mesh_info("cube.stl", Format::kStlAscii)}, {}});
  targets.push_back(
      {"mesh-info/stl_binary", 0.5, {mesh_info("cube_binary.stl", Format::kStlBinary)}, {}});
  targets.push_back({"mesh-info/off", 0.5, {mesh_info("cube.off", Format::kOff)}, {}});

  // The meshes through the commands that build on them, lightly.
  {
    std::vector<Variant> make_scene, turntable;
    for (const auto& [file, format] :
         std::vector<std::pair<std::string, Format>>{{"cube.ply", Format::kPlyAscii},
                                                     {"cube_binary.ply", Format::kPlyBinary},
                                                     {"cube.glb", Format::kGlb},
                                                     {"cube.off", Format::kOff}}) {
      Variant v = mesh_info(file, format);
      v.args = {"make-scene", "--mesh", file, "--out", "made.json"};
      make_scene.push_back(v);
      v.args = {"turntable", "--mesh",
                file,        "--out",
                "tt",        "--width",
                "160",       "--height",
                "120",       "--fx",
                "131.25",    "--fy",
                "131.25",    "--frames-per-rev",
                "2",         "--elevations",
                "45",        "--quiet",
                "--threads", "1"};
      turntable.push_back(v);
    }
    Variant obj = mesh_info("cube.obj", Format::kObj, {"cube.mtl", "tex.png"});
    obj.args = {"make-scene", "--mesh", "cube.obj", "--out", "made.json"};
    make_scene.push_back(obj);
    targets.push_back({"make-scene/mesh", 0.6, make_scene, {}});
    targets.push_back({"turntable/mesh", 0.6, turntable, {}});
  }

  // Scene files.
  {
    std::vector<Variant> variants;
    const auto scene = [&](const fs::path& file, const std::string& name, bool with_objects) {
      Variant v;
      v.inputs.push_back({file, name});
      if (with_objects) v.inputs.push_back({seeds / "objects", "objects"});
      v.mutables = {{name, Format::kJson}};
      v.args = {"scene", "--config", name, "--out", "out", "--quiet", "--threads", "1"};
      return v;
    };
    variants.push_back(scene(seeds / "tiny_scene.json", "tiny_scene.json", true));
    variants.push_back(scene(seeds / "tiny_scene.json", "tiny_scene.json", true));
    variants.push_back(scene(seeds / "repo/demo.json", "demo.json", false));
    variants.push_back(scene(seeds / "repo/bin_picking.json", "bin_picking.json", false));
    variants.push_back(scene(seeds / "made_scene.json", "made_scene.json", true));
    targets.push_back({"scene/scene_file", 1.5, variants, {}});
  }
  {
    Variant v;
    v.inputs = {{seeds / "tiny_suite.json", "tiny_suite.json"},
                {seeds / "tiny_scene.json", "tiny_scene.json"},
                {seeds / "objects", "objects"}};
    v.mutables = {{"tiny_suite.json", Format::kJson}};
    v.args = {"run", "tiny_suite.json", "--work", "work", "--quiet", "--threads", "1"};
    Variant peers = v;
    peers.inputs[0] = {seeds / "tiny_peers_suite.json", "tiny_peers_suite.json"};
    peers.mutables = {{"tiny_peers_suite.json", Format::kJson}};
    peers.args[1] = "tiny_peers_suite.json";
    targets.push_back({"run/suite_file", 1, {v, peers}, {}});
  }

  // BOP datasets, results, models.
  const std::vector<fs::path> donors = {
      seeds / "scene_data/test/000000/rgb/000000.png",
      seeds / "scene_data/test/000000/depth/000000.png",
      seeds / "scene_data/test/000000/mask_visib/000000_000000.png",
      seeds / "render/test/000001/rgb/000000.png", seeds / "render/test/000001/depth/000000.png"};
  {
    Variant v;
    v.inputs = {{seeds / "scene_data", "data"}};
    v.mutables = FilesOf(seeds / "scene_data", "data", PreviewFile);
    v.args = {"preview", "--data", "data", "--out", "preview.png"};
    targets.push_back({"preview/dataset", 2, {v}, donors});
  }
  {
    Variant v;
    v.inputs = {{seeds / "scene_data", "data"}, {seeds / "results", "results"}};
    v.mutables = FilesOf(seeds / "scene_data", "data", DatasetFile);
    v.args = {"evaluate", "--data", "data",    "--results", "results/results.csv",
              "--out",    "report", "--quiet", "--threads", "1"};
    targets.push_back({"evaluate/dataset", 2, {v}, donors});
    v.mutables = {{"results/results.csv", Format::kCsv},
                  {"results/results.csv", Format::kCsv},
                  {"results/results_stages.json", Format::kJson}};
    targets.push_back({"evaluate/results", 1.5, {v}, {}});
  }
  {
    Variant v;
    v.inputs = {{seeds / "scene_data", "data"}, {seeds / "models", "models"}};
    v.mutables = FilesOf(seeds / "scene_data", "data", DatasetFile);
    v.args = {"recognize", "--models", "models",    "--data", "data",        "--out",
              "out.csv",   "--quiet",  "--threads", "1",      "--min-score", "0.3"};
    targets.push_back({"recognize/dataset", 1.5, {v}, donors});
    v.mutables = FilesOf(seeds / "models", "models", ModelFile);
    targets.push_back({"recognize/models", 2, {v}, {}});
  }
  {
    // The point-pair-feature models (their own binary file) through the same command.
    Variant v;
    v.inputs = {{seeds / "scene_data", "data"}, {seeds / "models_ppf", "models"}};
    v.mutables = FilesOf(seeds / "models_ppf", "models", ModelFile);
    v.args = {"recognize", "--models", "models",  "--data",    "data",
              "--out",     "out.csv",  "--quiet", "--threads", "1"};
    targets.push_back({"recognize/ppf_models", 1, {v}, {}});
  }
  {
    // Seed 002's models (their own binary file: mesh, features, hue histograms).
    Variant v;
    v.inputs = {{seeds / "scene_data", "data"}, {seeds / "models_tang", "models"}};
    v.mutables = FilesOf(seeds / "models_tang", "models", ModelFile);
    v.args = {"recognize", "--models", "models",  "--data",    "data",
              "--out",     "out.csv",  "--quiet", "--threads", "1"};
    targets.push_back({"recognize/tang_models", 1, {v}, {}});
  }
  {
    // Seed 003's models (the encoder with its sampling, and each object's database).
    Variant v;
    v.inputs = {{seeds / "scene_data", "data"}, {seeds / "models_liu", "models"}};
    v.mutables = FilesOf(seeds / "models_liu", "models", ModelFile);
    v.args = {"recognize", "--models", "models",  "--data",    "data",
              "--out",     "out.csv",  "--quiet", "--threads", "1"};
    targets.push_back({"recognize/liu_models", 1, {v}, {}});
  }
  {
    Variant v;
    v.inputs = {{seeds / "turntable", "data"}};
    v.mutables = FilesOf(seeds / "turntable", "data", TrainFile);
    v.args = {"train",
              "--data",
              "data",
              "--out",
              "models",
              "--quiet",
              "--threads",
              "1",
              "--word-ratio",
              "1",
              "--calibration-every",
              "4",
              "--calibrate-scenes",  // each valid case would render and grade clutter
              "0"};
    targets.push_back({"train/dataset", 1, {v}, donors});
  }

  // Numeric flags (CLI11 parses them; the commands must check them).
  {
    Variant render;
    render.inputs = {{seeds / "objects/obj_02_can.glb", "can.glb"}};
    render.args = {"render",
                   "--mesh",
                   "can.glb",
                   "--cam-from-object",
                   "0 0 0.5 120 0 0",
                   "--out",
                   "out",
                   "--threads",
                   "1",
                   "--width",
                   "160",
                   "--height",
                   "120",
                   "--fx",
                   "131.25",
                   "--fy",
                   "131.25",
                   "--cx",
                   "79.5",
                   "--cy",
                   "59.5",
                   "--scale",
                   "1"};
    render.flag_values = ValuesOf(render.args);
    targets.push_back({"flags/render", 1, {render}, {}});
    Variant turntable;
    turntable.inputs = render.inputs;
    turntable.args = {"turntable",
                      "--mesh",
                      "can.glb",
                      "--out",
                      "out",
                      "--quiet",
                      "--threads",
                      "1",
                      "--width",
                      "160",
                      "--height",
                      "120",
                      "--fx",
                      "131.25",
                      "--frames-per-rev",
                      "2",
                      "--elevations",
                      "45",
                      "--distance",
                      "0.8",
                      "--start-angle",
                      "0",
                      "--pose-noise-trans-m",
                      "0.01",
                      "--pose-noise-rot-deg",
                      "1",
                      "--scale",
                      "1"};
    turntable.flag_values = ValuesOf(turntable.args);
    targets.push_back({"flags/turntable", 0.7, {turntable}, {}});
  }
  return targets;
}

std::uint64_t NameHash(const std::string& name) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  for (const char c : name) hash = (hash ^ static_cast<unsigned char>(c)) * 0x100000001b3ull;
  return hash;
}

// The generator of one case: a function of (seed, target name, case number) only, so that the
// same seed gives the same cases whatever the other targets, the case count or the threads.
std::mt19937_64 CaseRng(std::uint64_t seed, const std::string& target, std::size_t number) {
  const std::uint64_t name = NameHash(target);
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(name), static_cast<std::uint32_t>(name >> 32),
                    static_cast<std::uint32_t>(number)};
  return std::mt19937_64(seq);
}

// Library text that must never reach the user: it says the input was not checked at our boundary.
const std::vector<std::string>& ForeignMarkers() {
  // A JSON syntax error keeps nlohmann's parse_error text on purpose (its line and column, after
  // the file name: core/json_field.h); its other exceptions mean a value went unchecked.
  static const std::vector<std::string> kMarkers = {"[json.exception.out_of_range",
                                                    "[json.exception.type_error",
                                                    "[json.exception.invalid_iterator",
                                                    "[json.exception.other_error",
                                                    "libpng",
                                                    "OpenCV(",
                                                    "(-215",
                                                    "Assertion",
                                                    "assertion",
                                                    "terminate called",
                                                    "what():",
                                                    "std::bad_alloc",
                                                    "bad_array_new_length",
                                                    "basic_string",
                                                    "vector::",
                                                    "stoi",
                                                    "stod",
                                                    "stoul",
                                                    "stoll",
                                                    "map::at",
                                                    "Embree"};
  return kMarkers;
}

// Why a case failed by the CLI contract; empty when it passed.
std::string Judge(const ProcessOutcome& o, const std::vector<std::string>& names,
                  double report_memory_mib) {
  if (o.timed_out) return "hang";
  if (o.memory_killed) return "memory";
  if (!o.exited) {
    const char* name = sigabbrev_np(o.signal);
    return name ? std::string("signal SIG") + name : "signal " + std::to_string(o.signal);
  }
  if (o.exit_code == 0) return o.peak_memory_mib > report_memory_mib ? "memory" : "";
  if (o.exit_code != 1 && o.exit_code != 2) return "exit " + std::to_string(o.exit_code);
  const std::string& err = o.stderr_text;
  if (err.empty()) return "empty stderr";
  if (err.find('\n') != err.size() - 1) return "stderr not one line";
  if (err.compare(0, 11, "posebench: ") != 0) return "foreign text";
  for (const std::string& marker : ForeignMarkers())
    if (err.find(marker) != std::string::npos) return "library text";
  if (o.exit_code == 2 && std::none_of(names.begin(), names.end(), [&](const std::string& name) {
        return !name.empty() && err.find(name) != std::string::npos;
      }))
    return "file not named";
  if (o.peak_memory_mib > report_memory_mib) return "memory";
  return "";
}

void CopyInto(const fs::path& from, const fs::path& to) {
  if (to.has_parent_path()) fs::create_directories(to.parent_path());
  fs::copy(from, to, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
}

CaseResult RunCase(const Options& options, const std::vector<Target>& targets, std::size_t t,
                   std::size_t number) {
  const Target& target = targets[t];
  CaseResult result;
  result.target = t;
  result.number = number;
  std::mt19937_64 rng = CaseRng(options.seed, target.name, number);
  Mutator mutator(rng);
  const Variant& variant =
      target
          .variants[std::uniform_int_distribution<std::size_t>(0, target.variants.size() - 1)(rng)];
  std::string case_name = target.name + "_" + std::to_string(number);
  std::replace(case_name.begin(), case_name.end(), '/', '_');
  result.case_dir = options.work / "cases" / case_name;
  fs::remove_all(result.case_dir);
  fs::create_directories(result.case_dir);
  for (const auto& [from, to] : variant.inputs) CopyInto(from, result.case_dir / to);

  std::vector<std::string> args = variant.args;
  std::vector<Mutation> mutations;
  if (!variant.flag_values.empty()) {
    // Flags x weird numbers are few (a few hundred pairs): the cases walk through them in an
    // order of the seed's (a stride coprime to their count), so N cases try N different pairs.
    const std::vector<std::string>& numbers = Mutator::WeirdNumbers();
    const std::size_t pairs = variant.flag_values.size() * numbers.size();
    std::size_t stride = 7919;  // a prime
    while (std::gcd(stride, pairs) != 1) ++stride;
    const std::size_t pair = (number * stride + (NameHash(target.name) ^ options.seed)) % pairs;
    const std::size_t i = variant.flag_values[pair % variant.flag_values.size()];
    const std::string before = args[i];
    std::istringstream words(before);
    std::vector<std::string> parts;
    for (std::string w; words >> w;) parts.push_back(w);
    parts[std::uniform_int_distribution<std::size_t>(0, parts.size() - 1)(rng)] =
        numbers[pair / variant.flag_values.size()];
    args[i].clear();
    for (const std::string& p : parts) args[i] += (args[i].empty() ? "" : " ") + p;
    mutations.push_back({args[i - 1] + " '" + before + "' -> '" + args[i] + "'", args[i - 1]});
    result.mutated = args[i - 1];
    // A bad value may show as a bad consequence: --scale 16 puts the camera inside the mesh, and
    // "--cam-from-object: the camera is inside the bounding box of can.glb" says so rightly.
    for (std::size_t a = 1; a < args.size(); ++a)
      if (args[a].compare(0, 2, "--") == 0 || args[a - 1] == "--mesh")
        result.names.push_back(args[a]);
  } else {
    const Mutable& m = variant.mutables[std::uniform_int_distribution<std::size_t>(
        0, variant.mutables.size() - 1)(rng)];
    const fs::path file = result.case_dir / m.path;
    std::string bytes = ReadBytes(file);
    if (m.format == Format::kPng && !target.donor_pngs.empty() &&
        std::uniform_real_distribution<double>(0, 1)(rng) < 0.12) {
      const fs::path& donor = target.donor_pngs[std::uniform_int_distribution<std::size_t>(
          0, target.donor_pngs.size() - 1)(rng)];
      bytes = ReadBytes(donor);
      mutations.push_back(
          {"replaced by seed " + fs::relative(donor, options.work / "seeds").string(), ""});
    } else {
      mutations = mutator.Mutate(m.format, bytes);
    }
    WriteBytes(file, bytes);
    result.mutated = m.path;
    result.names = {m.path, fs::path(m.path).filename().string()};
    result.names.insert(result.names.end(), variant.also_named.begin(), variant.also_named.end());
  }
  for (const Mutation& m : mutations) {
    result.mutations += (result.mutations.empty() ? "" : "; ") + m.description;
    if (!m.key.empty()) result.names.push_back(m.key);
  }
  result.command = ShellLine(options.posebench, args);
  // The inputs as they were before the run: a kept failure holds these, not the outputs (with
  // which the same command would stop at "output folder is not empty").
  std::vector<fs::path> inputs;
  for (const auto& entry : fs::recursive_directory_iterator(result.case_dir))
    if (entry.is_regular_file()) inputs.push_back(fs::relative(entry.path(), result.case_dir));
  result.outcome = RunProcess(options.posebench, args, result.case_dir, result.case_dir / ".stdout",
                              options.limits);
  result.failure = Judge(result.outcome, result.names, options.report_memory_mib);
  result.noisy =
      result.outcome.exited && result.outcome.exit_code == 0 && !result.outcome.stderr_text.empty();
  fs::remove(result.case_dir / ".stdout");
  if (!result.failure.empty() && !options.keep_failures.empty()) {
    result.kept = options.keep_failures / case_name;
    fs::remove_all(result.kept);
    for (const fs::path& input : inputs) CopyInto(result.case_dir / input, result.kept / input);
    WriteBytes(result.kept / "repro.sh",
               "#!/bin/sh\n# " + target.name + " case " + std::to_string(number) + " of seed " +
                   std::to_string(options.seed) + ": " + result.mutated + ": " + result.mutations +
                   "\n" + "cd \"$(dirname \"$0\")\" && exec " + result.command + "\n");
  }
  fs::remove_all(result.case_dir);
  return result;
}

std::string FirstLines(const std::string& text, int lines, std::size_t max_chars) {
  std::string out;
  std::size_t begin = 0;
  for (int i = 0; i < lines && begin < text.size(); ++i) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    out += "    | " + text.substr(begin, std::min(end - begin, max_chars)) + "\n";
    begin = end + 1;
  }
  return out;
}

std::string Status(const ProcessOutcome& o) {
  std::ostringstream s;
  if (o.timed_out) {
    s << "killed after " << o.seconds << " s (time limit)";
  } else if (o.memory_killed) {
    s << "killed at " << static_cast<long>(o.peak_memory_mib) << " MiB (memory limit)";
  } else if (!o.exited) {
    s << "signal " << o.signal << " (" << strsignal(o.signal) << ")";
  } else {
    s << "exit " << o.exit_code;
  }
  s.precision(2);
  s << std::fixed << ", " << o.seconds << " s, peak " << static_cast<long>(o.peak_memory_mib)
    << " MiB";
  return s.str();
}

int Usage(const std::string& problem) {
  std::cerr << "fuzz: " << problem
            << "\nusage: tests_fuzz [--posebench BIN] [--source DIR] [--seed S] [--cases N] "
               "[--timeout S] [--jobs J] [--target SUBSTRING] [--case TARGET:N] "
               "[--keep-failures DIR] [--work DIR] [--verbose]\n";
  return 2;
}

int Main(int argc, char** argv) {
  Options options;
  const fs::path self = fs::absolute(argv[0]);
  if (const char* env = std::getenv("POSEBENCH_BINARY_DIR")) {
    options.posebench = fs::path(env) / "tools" / "posebench";
  } else {
    options.posebench = self.parent_path().parent_path() / "tools" / "posebench";
  }
  const char* source_env = std::getenv("POSEBENCH_SOURCE_DIR");
  options.source_dir = source_env ? source_env : POSEBENCH_DEFAULT_SOURCE_DIR;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--verbose") {
      options.verbose = true;
      continue;
    }
    if (i + 1 >= argc) return Usage("missing value of " + flag);
    const std::string value = argv[++i];
    try {
      if (flag == "--posebench") {
        options.posebench = value;
      } else if (flag == "--source") {
        options.source_dir = value;
      } else if (flag == "--seed") {
        options.seed = std::stoull(value);
      } else if (flag == "--cases") {
        options.cases = std::stoul(value);
      } else if (flag == "--timeout") {
        options.limits.timeout_s = std::stod(value);
      } else if (flag == "--jobs") {
        options.jobs = std::max(1, std::stoi(value));
      } else if (flag == "--target") {
        options.target_filter = value;
      } else if (flag == "--case") {
        options.only_case = value;
      } else if (flag == "--keep-failures") {
        options.keep_failures = fs::absolute(value);
      } else if (flag == "--work") {
        options.work = fs::absolute(value);
      } else {
        return Usage("unknown flag " + flag);
      }
    } catch (const std::exception&) {
      return Usage("bad value of " + flag + ": " + value);
    }
  }
  options.posebench = fs::absolute(options.posebench);
  options.source_dir = fs::absolute(options.source_dir);
  if (!fs::exists(options.posebench))
    return Usage("no posebench binary at " + options.posebench.string());
  const bool own_work = options.work.empty();
  if (own_work)
    options.work = fs::temp_directory_path() / ("posebench_fuzz_" + std::to_string(getpid()));
  fs::remove_all(options.work);

  const auto start = std::chrono::steady_clock::now();
  const auto seconds_since = [](auto from) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - from).count();
  };
  try {
    MakeSeeds(options.posebench, options.source_dir, options.work / "seeds");
  } catch (const std::exception& e) {
    std::cerr << "fuzz: " << e.what() << "\n";
    return 2;
  }
  const double seed_s = seconds_since(start);
  const std::vector<Target> targets = BuildTargets(options.work / "seeds");

  // The cases: each target's share of --cases, interleaved so that every target starts early.
  std::vector<std::pair<std::size_t, std::size_t>> cases;
  std::vector<std::size_t> counts(targets.size(), 0);
  const auto selected = [&](const Target& target) {
    return target.name.find(options.target_filter) != std::string::npos;
  };
  double weights = 0;  // of the selected targets: --target recognize --cases 300 runs 300
  for (const Target& target : targets)
    if (selected(target)) weights += target.weight;
  for (std::size_t t = 0; t < targets.size(); ++t) {
    if (!selected(targets[t])) continue;
    counts[t] = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::llround(options.cases * targets[t].weight / weights)));
  }
  if (!options.only_case.empty()) {
    const std::size_t colon = options.only_case.rfind(':');
    std::fill(counts.begin(), counts.end(), 0);
    for (std::size_t t = 0; t < targets.size(); ++t)
      if (colon != std::string::npos && targets[t].name == options.only_case.substr(0, colon))
        cases.push_back({t, std::stoul(options.only_case.substr(colon + 1))});
    if (cases.empty()) return Usage("no target " + options.only_case.substr(0, colon));
  }
  const std::size_t most = *std::max_element(counts.begin(), counts.end());
  for (std::size_t n = 0; n < most; ++n)
    for (std::size_t t = 0; t < targets.size(); ++t)
      if (n < counts[t]) cases.push_back({t, n});

  std::cout << "fuzz: seed " << options.seed << ", " << cases.size() << " cases over "
            << targets.size() << " targets, " << options.jobs << " at a time, time limit "
            << options.limits.timeout_s << " s; seeds made in " << std::fixed
            << std::setprecision(1) << seed_s << " s\n"
            << std::flush;
  std::vector<CaseResult> results(cases.size());
  std::atomic<std::size_t> next{0};
  std::mutex print_mutex;
  std::vector<std::thread> workers;
  for (int j = 0; j < options.jobs; ++j) {
    workers.emplace_back([&] {
      for (std::size_t i = next++; i < cases.size(); i = next++) {
        results[i] = RunCase(options, targets, cases[i].first, cases[i].second);
        if (options.verbose || !results[i].failure.empty()) {
          const std::lock_guard<std::mutex> lock(print_mutex);
          std::cout << (results[i].failure.empty() ? "ok   " : "FAIL ")
                    << targets[cases[i].first].name << " case " << cases[i].second << ": "
                    << (results[i].failure.empty() ? Status(results[i].outcome)
                                                   : results[i].failure)
                    << "\n"
                    << std::flush;
        }
      }
    });
  }
  for (std::thread& worker : workers) worker.join();
  const double total_s = seconds_since(start);

  std::sort(results.begin(), results.end(), [](const CaseResult& a, const CaseResult& b) {
    return std::tie(a.target, a.number) < std::tie(b.target, b.number);
  });
  std::size_t failures = 0;
  for (const CaseResult& r : results) {
    if (r.failure.empty()) continue;
    ++failures;
    std::cout << "\nFAIL " << targets[r.target].name << " case " << r.number << " (seed "
              << options.seed << "): " << r.failure << "\n"
              << "  mutated: " << r.mutated << ": " << r.mutations << "\n"
              << "  command: (cd " << (r.kept.empty() ? r.case_dir : r.kept).string() << " && "
              << r.command << ")\n"
              << "  status:  " << Status(r.outcome) << "\n"
              << "  stderr:\n"
              << FirstLines(r.outcome.stderr_text, 4, 300);
    if (!r.kept.empty()) std::cout << "  kept:    sh " << (r.kept / "repro.sh").string() << "\n";
    std::cout << "  replay:  tests_fuzz --seed " << options.seed << " --case "
              << targets[r.target].name << ":" << r.number << "\n";
  }

  // Exit 0 with text on stderr passes, but a library's warning there is worth a look.
  for (const CaseResult& r : results)
    if (r.noisy)
      std::cout << "\nnote: " << targets[r.target].name << " case " << r.number
                << " exited 0 with text on stderr (" << r.mutated << ": " << r.mutations << "):\n"
                << FirstLines(r.outcome.stderr_text, 2, 300);

  std::cout << "\nfuzz summary, seed " << options.seed << ":\n";
  std::size_t total_cases = 0;
  for (std::size_t t = 0; t < targets.size(); ++t) {
    std::size_t n = 0, passed = 0, exit1 = 0, exit2 = 0, noisy = 0;
    std::map<std::string, std::size_t> kinds;
    double slowest_s = 0;
    std::size_t slowest_case = 0;
    for (const CaseResult& r : results) {
      if (r.target != t) continue;
      ++n;
      if (r.failure.empty())
        ++passed;
      else
        ++kinds[r.failure];
      if (r.outcome.exited && r.outcome.exit_code == 1) ++exit1;
      if (r.outcome.exited && r.outcome.exit_code == 2) ++exit2;
      if (r.noisy) ++noisy;
      if (r.outcome.seconds > slowest_s) slowest_s = r.outcome.seconds, slowest_case = r.number;
    }
    if (n == 0) continue;
    total_cases += n;
    std::ostringstream line;
    line.setf(std::ios::fixed);
    line.precision(2);
    line << "  " << targets[t].name
         << std::string(28 - std::min<std::size_t>(27, targets[t].name.size()), ' ') << n
         << " cases, " << passed << " passed";
    if (!kinds.empty()) {
      line << ", failures:";
      const char* separator = " ";
      for (const auto& [kind, count] : kinds) {
        line << separator << kind << " " << count;
        separator = ", ";
      }
    }
    line << " (exit 2: " << exit2 << ", exit 1: " << exit1;
    if (noisy) line << ", exit 0 with stderr text: " << noisy;
    line << "), slowest " << slowest_s << " s (case " << slowest_case << ")";
    std::cout << line.str() << "\n";
  }
  std::cout.precision(1);
  std::cout << std::fixed << "fuzz: " << total_cases << " cases, " << failures << " failed, in "
            << total_s << " s (seeds " << seed_s << " s)\n";
  if (own_work) fs::remove_all(options.work);
  return failures == 0 ? 0 : 1;
}

}  // namespace
}  // namespace posebench::fuzz

int main(int argc, char** argv) { return posebench::fuzz::Main(argc, argv); }
