#pragma once
// Progress of a long job on stderr. On a terminal: one line redrawn in place (carriage
// return) at most 5 times a second. On a pipe or a file: a full line at most every
// `pipe_period_s` seconds and never a carriage return, so a captured log stays readable.
#include <cstdint>
#include <cstdio>
#include <string>

namespace flt {

class Progress {
 public:
  explicit Progress(FILE* out, double pipe_period_s = 5.0);
  Progress(FILE* out, bool tty, double pipe_period_s);  // tty forced (tests)
  bool due();                          // time for another update (always false without out)
  void Show(const std::string& line);  // the current state (call when due())
  void Event(const std::string& line); // a line that must appear, whatever the rate
  void Finish();                       // ends a redrawn line
  bool tty() const { return tty_; }

 private:
  FILE* out_;
  bool tty_;
  double period_s_, last_ = -1e300, t0_;
  bool drawn_ = false;
};

// "12.3 M rows, 45.6 MB, 310 MB/s, 0:00:04 left" for a job that reads `bytes` of `total`.
std::string ReadProgressLine(uint64_t rows, uint64_t bytes, uint64_t total, double elapsed_s);
std::string FormatDuration(double s);  // h:mm:ss, "?" when unknown
double ProgressSeconds();               // monotonic clock, s

}  // namespace flt
