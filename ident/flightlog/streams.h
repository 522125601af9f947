#pragma once
// Time-stamped streams of a binary log (one per uSD event type, one per ULog topic instance)
// put on one clock: the rows of a base stream (the one carrying the commands: one row per
// control step), every other stream's channels linearly interpolated at those times. Rows
// outside the span every stream covers are left out (and counted), so no value is invented
// beyond a stream's ends; gaps inside a stream are interpolated over and reported.
#include <string>
#include <vector>

namespace flt::flightlog {

struct Stream {
  std::string name;
  std::vector<double> t;                   // s, non-decreasing
  std::vector<std::string> channels;
  std::vector<std::vector<double>> values;  // [channel][row]
  void add_row(double time, const std::vector<double>& row);
};

struct MergeReport {
  size_t base_rows = 0, kept_rows = 0;     // rows of the base stream, rows in the overlap
  std::vector<std::string> notes;          // per stream: rows, median rate, gaps
};

// base: index into streams. Out: the base stream's times and every stream's channels on them,
// names as the streams name them. False when the streams do not overlap in time.
bool MergeStreams(const std::vector<Stream>& streams, size_t base, std::vector<double>* t,
                  std::vector<std::string>* names, std::vector<std::vector<double>>* cols, MergeReport* report,
                  std::string* error);

}  // namespace flt::flightlog
