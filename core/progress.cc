#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

namespace posebench {
namespace {

constexpr int kBarWidth = 30;
constexpr double kRedrawIntervalS = 0.1;

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = std::lround(seconds);
  char text[32];
  if (s >= 3600)
    std::snprintf(text, sizeof(text), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  else
    std::snprintf(text, sizeof(text), "%02ld:%02ld", s / 60, s % 60);
  return text;
}

}  // namespace

ProgressBar::ProgressBar(std::int64_t total, std::string unit, bool quiet)
    : ProgressBar(total, std::move(unit), &std::cerr, !quiet && isatty(STDERR_FILENO) == 1) {}

ProgressBar::ProgressBar(std::int64_t total, std::string unit, std::ostream* out, bool enabled)
    : total_(std::max<std::int64_t>(total, 0)),
      unit_(std::move(unit)),
      out_(out),
      enabled_(enabled && out != nullptr),
      start_(Clock::now()),
      last_draw_(start_) {}

ProgressBar::~ProgressBar() {
  if (drawn_ && !finished_) *out_ << "\n" << std::flush;
}

std::string ProgressBar::FormatLine(std::int64_t done, std::int64_t total, const std::string& unit,
                                    double elapsed_s, std::int64_t done_at_start) {
  const double fraction = total > 0 ? std::clamp(double(done) / double(total), 0.0, 1.0) : 1.0;
  const int filled = int(fraction * kBarWidth);
  // The rate counts only what this run did, so a resumed job does not claim the earlier frames.
  const double rate = elapsed_s > 0 ? double(done - done_at_start) / elapsed_s : 0.0;
  const double eta_s = rate > 0 ? double(total - done) / rate : -1.0;
  std::ostringstream line;
  line << "[" << std::string(filled, '#') << std::string(kBarWidth - filled, '.') << "] " << done
       << "/" << total << " " << unit << "  ";
  char rate_text[32];
  std::snprintf(rate_text, sizeof(rate_text), "%.1f", rate);
  line << rate_text << " " << unit << "/s  ETA " << FormatDuration(eta_s);
  return line.str();
}

void ProgressBar::Draw(std::int64_t done) {
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - start_).count();
  *out_ << "\r" << FormatLine(done, total_, unit_, elapsed_s, done_at_start_) << "\x1b[K"
        << std::flush;
  drawn_ = true;
}

void ProgressBar::Update(std::int64_t done) {
  if (done_at_start_ < 0) {
    done_at_start_ = done;
    start_ = Clock::now();
  }
  done_ = done;
  if (!enabled_ || finished_) return;
  const auto now = Clock::now();
  if (done < total_ && drawn_ &&
      std::chrono::duration<double>(now - last_draw_).count() < kRedrawIntervalS)
    return;
  last_draw_ = now;
  Draw(done);
}

void ProgressBar::Finish() {
  if (!enabled_ || finished_) return;
  if (done_at_start_ < 0) done_at_start_ = done_;
  Draw(done_);
  *out_ << "\n" << std::flush;
  finished_ = true;
}

}  // namespace posebench
