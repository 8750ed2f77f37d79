// The posebench executable. Each subcommand only parses its flags and calls a typed function in
// a library (posebench::tools, core, sim), so tests call those functions directly.
// Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input (one line on stderr).

#include <cstdio>
#include <functional>
#include <iostream>

#include <CLI/CLI.hpp>

#include "core/error.h"
#include "sim/objects/procedural_objects.h"
#include "tools/bench.h"
#include "tools/mesh_info.h"
#include "tools/version.h"

namespace {

using posebench::InputError;

int Fail(int code, const std::string& message) {
  std::string line = message;
  for (char& c : line)
    if (c == '\n' || c == '\r') c = ' ';
  std::cerr << "posebench: error: " << line << "\n";
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"posebench: test 6-DoF object recognizers on synthetic RGB-D data", "posebench"};
  app.require_subcommand(1);
  app.set_version_flag("--version", [] { return posebench::tools::VersionText(); },
                       "print the version and the library versions, then exit");
  std::function<int()> run;

  // mesh-info
  posebench::tools::MeshInfoOptions mesh_info;
  auto* mesh_info_cmd = app.add_subcommand("mesh-info", "describe mesh files (counts, textures, bbox, diameter)");
  mesh_info_cmd->add_option("files", mesh_info.files, "mesh files (glTF, GLB, OBJ, PLY, DAE, STL, FBX, ...)")->required();
  mesh_info_cmd->add_option("--scale", mesh_info.scale, "meters per source unit (default 1)");
  mesh_info_cmd->add_flag("--json", mesh_info.json, "print JSON instead of text");
  mesh_info_cmd->callback([&] { run = [&] { return posebench::tools::RunMeshInfo(mesh_info, std::cout); }; });

  // make-objects
  posebench::sim::MakeObjectsOptions make_objects;
  auto* make_objects_cmd = app.add_subcommand("make-objects", "write a procedural set of textured household objects (.glb + objects.json)");
  make_objects_cmd->add_option("--count", make_objects.count, "number of objects (default 10)");
  make_objects_cmd->add_option("--seed", make_objects.seed, "seed of the set; object i depends only on (seed, i) (default 0)");
  make_objects_cmd->add_option("--out", make_objects.out_dir, "output folder (created; must be empty unless --overwrite)")->required();
  make_objects_cmd->add_option("--texture-size", make_objects.texture_size_px, "longer side of each texture, pixels (default 1024)");
  make_objects_cmd->add_flag("--overwrite", make_objects.overwrite, "replace objects.json and obj_*.glb in a non-empty folder");
  make_objects_cmd->callback([&] {
    run = [&] {
      const auto specs = posebench::sim::MakeObjects(make_objects);
      for (const auto& spec : specs)
        std::cout << spec.file << "  " << spec.size_m.x() * 100 << " x " << spec.size_m.y() * 100
                  << " x " << spec.size_m.z() * 100 << " cm  " << spec.triangle_count << " triangles\n";
      std::cout << "wrote " << specs.size() << " objects and objects.json to " << make_objects.out_dir.string() << "\n";
      return 0;
    };
  });

  // bench
  auto* bench_cmd = app.add_subcommand("bench", "benchmarks that print figures and ratios");
  bench_cmd->require_subcommand(1);
  posebench::tools::LoadBenchmarkOptions bench_load;
  auto* bench_load_cmd = bench_cmd->add_subcommand("load", "time LoadMesh on a large mesh in several formats");
  bench_load_cmd->add_option("--triangles", bench_load.triangles, "triangles of the generated mesh (default 1000000)");
  bench_load_cmd->add_option("--repetitions", bench_load.repetitions, "loads per format; the median is printed (default 3)");
  bench_load_cmd->callback([&] { run = [&] { return posebench::tools::RunLoadBenchmark(bench_load, std::cout); }; });

  // CLI11 would report a mistyped subcommand as "a subcommand is required"; say what is wrong.
  const auto known = app.get_subcommands(
      [&](CLI::App* sub) { return argc > 1 && sub->check_name(argv[1]); });
  if (argc > 1 && argv[1][0] != '-' && known.empty())
    return Fail(2, std::string("unknown subcommand '") + argv[1] + "' (see posebench --help)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Fail(2, e.what());
  }
  try {
    return run ? run() : 0;
  } catch (const InputError& e) {
    return Fail(2, e.what());
  } catch (const posebench::CheckError& e) {
    return Fail(1, std::string("internal error: ") + e.what());
  } catch (const std::exception& e) {
    return Fail(1, e.what());
  }
}
