#pragma once
// Steady-state extraction from a raw bench time series.
//
// A segment is a run of consecutive rows with the same commanded inputs (and the same 'step',
// when the log has the recorder's step column: two equal consecutive setpoints stay apart).
// From each segment the settling rows are dropped: the rows the log marks in its 'settling'
// column (the recorder's), otherwise the first settle_s seconds (the actuators' and the rig's
// transient). The rest (or the last window_s seconds of it) is averaged per measured channel,
// with its standard deviation and sample count. A segment is rejected when it is too short, or
// when a channel has not settled: the means of the window's two halves differ by more than
// drift_sigma standard errors (computed with the effective sample count of autocorrelated
// noise). Rows flagged in an 'out_of_range' column are left out of the channel statistics.
// Output: one row per kept setpoint: inputs, each channel and "<channel>_sd", "samples",
// "t" (window centre, s), and the window mean of every auxiliary channel.
// Rig: a "# rig: vertical|lateral" comment (the recorder's) selects the rig's channels, Fz
// and Tz (vertical) or Fx (lateral; the sensor channel named by "# lateral channel: ..."), and
// the steady table carries the same comment, so that 'fit' takes the rows for the right rig.
//
// The extraction streams: SteadyExtractor takes the rows as they arrive and keeps only the
// current segment, so memory is bounded by the longest segment, not by the log.
// ExtractSteady (a table in memory) and ExtractSteadyFromFile both run it.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/io/csv_table.h"

namespace flt {

struct SteadyOptions {
  double settle_s = 0.5;
  double window_s = 0.0;  // 0: everything after the settling time
  int min_samples = 20;
  double drift_sigma = 6.0;
  bool settle_from_log = true;  // use the log's 'settling' column when it has one (settle_s unused)
};

struct SteadyDrop {
  int first_line = 0;  // source line where the segment starts
  std::string reason;
};

struct SteadyReport {
  int segments = 0;
  int kept = 0;
  std::vector<SteadyDrop> dropped;
  uint64_t rows = 0;                 // raw rows read
  size_t longest_segment_rows = 0;   // what the extraction held at most
  std::string rig;                   // from the "# rig:" comment; empty when absent
};

class SteadyExtractor {
 public:
  // names: the raw log's columns; comments: its '#' lines (the rig lines).
  bool Begin(const std::vector<std::string>& names, const std::vector<std::string>& comments,
             const std::string& source, const SteadyOptions& opt, std::string* error);
  // One raw row: a value for every column of `names` (NaN: empty).
  void Add(const double* row, int line);
  // Ends the last segment. drop_columns: columns to leave out of the output (text columns).
  bool Finish(const std::vector<bool>& drop_columns, CsvTable* steady, SteadyReport* report, std::string* error);
  uint64_t rows() const { return rep_.rows; }

 private:
  void CloseSegment();

  SteadyOptions opt_;
  std::string source_;
  std::vector<int> in_cols_, meas_cols_, aux_cols_;
  std::vector<std::string> meas_names_;
  int t_col_ = -1, step_col_ = -1, settling_col_ = -1, oor_col_ = -1;
  // The current segment: first row's inputs and step, then its rows column by column.
  std::vector<double> seg_inputs_;
  double seg_step_ = 0;
  int seg_line_ = 0;
  std::vector<double> seg_t_, seg_settling_, seg_oor_;
  std::vector<std::vector<double>> seg_meas_, seg_aux_;
  CsvTable out_;
  SteadyReport rep_;
};

bool ExtractSteady(const CsvTable& raw, const SteadyOptions& opt, CsvTable* steady, SteadyReport* report,
                   std::string* error);

// Streams a raw log file (plain, .gz or .zst) through the extractor: one pass, the parse on a
// `threads` worker threads when threads > 1 (the extraction on this one). The file is checked as ReadBenchLog checks it. progress (or
// nullptr) is called after every block with the rows and file bytes read so far.
bool ExtractSteadyFromFile(const std::string& path, const SteadyOptions& opt, int threads,
                           const std::function<void(uint64_t rows, uint64_t bytes, uint64_t file_size)>& progress,
                           CsvTable* steady, SteadyReport* report, std::string* error);
// The same from a reader that has not read its header yet (the file's size for progress: 0).
class CsvReader;
bool ExtractSteadyFromReader(CsvReader* reader, const SteadyOptions& opt, int threads, uint64_t file_size,
                             const std::function<void(uint64_t rows, uint64_t bytes, uint64_t file_size)>& progress,
                             CsvTable* steady, SteadyReport* report, std::string* error);

}  // namespace flt
