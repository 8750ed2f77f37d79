#pragma once
// Runs one posebench process for the fuzzer: in its own process group and working folder, stdout
// and stderr into files, killed (the whole group) when it runs past its time or memory limit.

#include <filesystem>
#include <string>
#include <vector>

namespace posebench::fuzz {

struct ProcessLimits {
  double timeout_s = 30;          // wall time, then SIGKILL to the process group ("hang")
  double kill_memory_mib = 6144;  // resident memory at which it is killed before it hurts the host
};

struct ProcessOutcome {
  bool exited = false;         // exit_code is valid
  int exit_code = -1;          //
  int signal = 0;              // the signal that ended it (SIGKILL after a limit too)
  bool timed_out = false;      //
  bool memory_killed = false;  //
  double seconds = 0;          // wall time
  double peak_memory_mib = 0;  // peak resident memory (wait4's ru_maxrss, or the last sample)
  std::string stderr_text;     //
};

// Runs `binary` with `args` in `working_dir`; stdout goes to `stdout_path` ("/dev/null" for none).
ProcessOutcome RunProcess(const std::filesystem::path& binary, const std::vector<std::string>& args,
                          const std::filesystem::path& working_dir,
                          const std::filesystem::path& stdout_path, const ProcessLimits& limits);

// The command as one shell line (each word quoted when it needs to be).
std::string ShellLine(const std::filesystem::path& binary, const std::vector<std::string>& args);

}  // namespace posebench::fuzz
