// The posebench executable. Each subcommand only parses its flags and calls a typed function in
// a library (posebench::tools, core, sim), so tests call those functions directly.
// Exit codes: 0 success, 1 runtime failure, 2 bad usage or bad input (one line on stderr).

#include <cstdio>
#include <functional>
#include <iostream>

#include <CLI/CLI.hpp>

#include "core/error.h"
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
