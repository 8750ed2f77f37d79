#include "tests/fuzz/runner.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

namespace posebench::fuzz {
namespace {

// Resident memory of a running process (MiB), 0 when it cannot be read.
double ResidentMib(pid_t pid) {
  std::ifstream statm("/proc/" + std::to_string(pid) + "/statm");
  long pages_total = 0, pages_resident = 0;
  if (!(statm >> pages_total >> pages_resident)) return 0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) /
         (1024.0 * 1024.0);
}

std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

ProcessOutcome RunProcess(const std::filesystem::path& binary, const std::vector<std::string>& args,
                          const std::filesystem::path& working_dir,
                          const std::filesystem::path& stdout_path, const ProcessLimits& limits) {
  // Everything the child needs is built before fork: only async-signal-safe calls after it, as
  // the fuzzer runs cases from several threads.
  const std::string binary_text = binary.string();
  const std::string dir_text = working_dir.string();
  const std::string out_text = stdout_path.string();
  const std::string err_text = (working_dir / ".stderr").string();
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(binary_text.c_str()));
  for (const std::string& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);

  ProcessOutcome outcome;
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid < 0) {
    outcome.stderr_text = "fuzz: fork failed\n";
    return outcome;
  }
  if (pid == 0) {
    setpgid(0, 0);
    if (chdir(dir_text.c_str()) != 0) _exit(126);
    const int in = open("/dev/null", O_RDONLY);
    const int out = open(out_text.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = open(err_text.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0) _exit(126);
    dup2(in, 0);
    dup2(out, 1);
    dup2(err, 2);
    execv(binary_text.c_str(), argv.data());
    _exit(127);
  }
  setpgid(pid, pid);  // also here, so that a kill right after fork finds the group
  int status = 0;
  rusage usage{};
  const auto poll = std::chrono::milliseconds(5);
  int polls = 0;
  for (;;) {
    const pid_t done = wait4(pid, &status, WNOHANG, &usage);
    if (done == pid) break;
    const double elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    bool kill_it = false;
    if (elapsed_s > limits.timeout_s) outcome.timed_out = kill_it = true;
    // /proc costs a little: every 20th poll (0.1 s) is soon enough for memory.
    if (++polls % 20 == 0) {
      const double resident_mib = ResidentMib(pid);
      outcome.peak_memory_mib = std::max(outcome.peak_memory_mib, resident_mib);
      if (resident_mib > limits.kill_memory_mib) outcome.memory_killed = kill_it = true;
    }
    if (kill_it) {
      kill(-pid, SIGKILL);
      wait4(pid, &status, 0, &usage);
      break;
    }
    std::this_thread::sleep_for(poll);
  }
  kill(-pid, SIGKILL);  // anything the process left behind in its group
  outcome.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  outcome.peak_memory_mib =
      std::max(outcome.peak_memory_mib, static_cast<double>(usage.ru_maxrss) / 1024.0);
  if (WIFEXITED(status)) {
    outcome.exited = true;
    outcome.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    outcome.signal = WTERMSIG(status);
  }
  outcome.stderr_text = ReadText(err_text);
  std::error_code ec;
  std::filesystem::remove(err_text, ec);
  return outcome;
}

std::string ShellLine(const std::filesystem::path& binary, const std::vector<std::string>& args) {
  const auto quote = [](const std::string& word) {
    const bool plain = !word.empty() && word.find_first_not_of(
                                            "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                            "0123456789_-+=./,:@%") == std::string::npos;
    if (plain) return word;
    // Appends, not operator+ chains (GCC 12 warns falsely on those, -Wrestrict).
    std::string quoted = "'";
    for (const char c : word) {
      if (c == '\'') {
        quoted.append("'\\''");
      } else {
        quoted.push_back(c);
      }
    }
    quoted.push_back('\'');
    return quoted;
  };
  std::string line = quote(binary.string());
  for (const std::string& arg : args) line.append(" ").append(quote(arg));
  return line;
}

}  // namespace posebench::fuzz
