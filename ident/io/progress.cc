#include "ident/io/progress.h"

#include <unistd.h>

#include <chrono>
#include <cmath>

namespace flt {

double ProgressSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

Progress::Progress(FILE* out, double pipe_period_s)
    : Progress(out, out != nullptr && ::isatty(::fileno(out)) == 1, pipe_period_s) {}

Progress::Progress(FILE* out, bool tty, double pipe_period_s)
    : out_(out), tty_(tty), period_s_(tty ? 0.2 : pipe_period_s), t0_(ProgressSeconds()) {}

bool Progress::due() { return out_ != nullptr && ProgressSeconds() - last_ >= period_s_; }

void Progress::Show(const std::string& line) {
  if (!out_) return;
  last_ = ProgressSeconds();
  if (tty_) {
    std::fprintf(out_, "\r%s\033[K", line.c_str());
    drawn_ = true;
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
}

void Progress::Event(const std::string& line) {
  if (!out_) return;
  if (tty_ && drawn_) std::fprintf(out_, "\r\033[K");
  drawn_ = false;
  std::fprintf(out_, "%s\n", line.c_str());
  std::fflush(out_);
}

void Progress::Finish() {
  if (out_ && tty_ && drawn_) std::fprintf(out_, "\n");
  drawn_ = false;
  if (out_) std::fflush(out_);
}

std::string FormatDuration(double s) {
  if (!(s >= 0) || !std::isfinite(s)) return "?";
  char b[32];
  const long v = std::lround(s);
  std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", v / 3600, (v / 60) % 60, v % 60);
  return b;
}

std::string ReadProgressLine(uint64_t rows, uint64_t bytes, uint64_t total, double elapsed_s) {
  char b[160];
  const double rate = elapsed_s > 0 ? bytes / 1e6 / elapsed_s : 0;
  std::string left = "?";
  if (total > 0 && bytes > 0 && bytes <= total) left = FormatDuration(elapsed_s * (total - bytes) / bytes);
  std::snprintf(b, sizeof b, "%.2f M rows, %.0f of %.0f MB (%.0f%%), %.0f MB/s, %s left", rows / 1e6, bytes / 1e6,
                total / 1e6, total > 0 ? 100.0 * bytes / total : 0.0, rate, left.c_str());
  return b;
}

}  // namespace flt
