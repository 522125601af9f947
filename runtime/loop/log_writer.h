#pragma once
// The flight log as a stream that survives a crash: the loop pushes one row of numbers per
// cycle into a fixed ring (no allocation, no lock, no system call); a writer thread formats
// the rows as CSV and write(2)s them every flush_s and fdatasync()s every sync_s. So an
// abort of the process loses at most the rows of the last flush_s (0.1 s by default, the ring
// is in memory), and a power loss at most those of the last sync_s (0.5 s by default; what
// the kernel had not written to the medium). A row the ring cannot hold (writer more than
// capacity rows behind) is dropped and counted, never waited for.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

namespace flt {

inline constexpr int kLogMaxColumns = 128;

struct LogWriterOptions {
  double flush_s = 0.1;
  double sync_s = 0.5;
  int capacity_rows = 1024;  // ~10 s at 100 Hz
  // Simulated time only (the in-process simulator runs far faster than real time): Push()
  // waits for the writer instead of dropping. Never on the vehicle.
  bool wait_when_full = false;
};

class LogWriter {
 public:
  LogWriter() = default;
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  // Creates (truncates) the file, writes the comment lines and the header, starts the thread.
  bool Open(const std::string& path, const std::vector<std::string>& columns,
            const std::vector<std::string>& comments, const LogWriterOptions& opt, std::string* error);
  // Real-time side: copies n = columns().size() numbers (NaN = empty cell). Never blocks.
  bool Push(const double* row) noexcept;
  // Drains the ring, syncs and closes the file; joins the thread. Idempotent.
  bool Close(std::string* error);

  bool is_open() const { return fd_ >= 0; }
  size_t columns() const { return ncols_; }
  uint64_t rows_written() const { return written_.load(); }
  uint64_t rows_dropped() const { return dropped_.load(); }

 private:
  void Run();
  bool Drain(std::string* buf);
  int fd_ = -1;
  size_t ncols_ = 0;
  LogWriterOptions opt_;
  std::vector<double> ring_;  // capacity_rows x kLogMaxColumns
  std::atomic<uint64_t> head_{0}, tail_{0}, written_{0}, dropped_{0};
  std::atomic<bool> stop_{false}, io_error_{false};
  std::thread thread_;
};

}  // namespace flt
