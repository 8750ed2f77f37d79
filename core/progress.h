#pragma once
// A one-line progress bar for long jobs: done/total, rate and ETA, redrawn in place on stderr
// when stderr is a terminal; silent otherwise or when quiet (logs and pipes stay clean).

#include <chrono>
#include <cstdint>
#include <ostream>
#include <string>

namespace posebench {

class ProgressBar {
 public:
  // total: the number of units (frames) the job will do; unit: "frames". Draws only when
  // !quiet and isatty(2); `out` defaults to std::cerr (tests pass their own with force_enable).
  ProgressBar(std::int64_t total, std::string unit, bool quiet);
  ProgressBar(std::int64_t total, std::string unit, std::ostream* out, bool enabled);
  // Ends the line when something was drawn.
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // Sets the count done; redraws at most every 100 ms (and always at done == total).
  void Update(std::int64_t done);
  // Draws the final state and ends the line.
  void Finish();

  bool enabled() const { return enabled_; }
  // The line as it would be drawn for a count and elapsed time (exposed for tests).
  static std::string FormatLine(std::int64_t done, std::int64_t total, const std::string& unit,
                                double elapsed_s, std::int64_t done_at_start);

 private:
  using Clock = std::chrono::steady_clock;
  void Draw(std::int64_t done);

  std::int64_t total_;
  std::string unit_;
  std::ostream* out_;
  bool enabled_;
  bool drawn_ = false;
  bool finished_ = false;
  std::int64_t done_ = 0;
  std::int64_t done_at_start_ = -1;  // the first count reported (a resumed job starts above 0)
  Clock::time_point start_;
  Clock::time_point last_draw_;
};

}  // namespace posebench
