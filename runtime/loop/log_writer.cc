#include "runtime/loop/log_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include "runtime/io/csv_table.h"

namespace flt {

LogWriter::~LogWriter() {
  std::string ignored;
  Close(&ignored);
}

bool LogWriter::Open(const std::string& path, const std::vector<std::string>& columns,
                     const std::vector<std::string>& comments, const LogWriterOptions& opt,
                     std::string* error) {
  if (columns.empty() || columns.size() > kLogMaxColumns) {
    *error = "the flight log needs 1.." + std::to_string(kLogMaxColumns) + " columns";
    return false;
  }
  if (opt.capacity_rows < 2 || !(opt.flush_s > 0) || !(opt.sync_s >= opt.flush_s)) {
    *error = "log writer: capacity >= 2 rows and 0 < flush_s <= sync_s";
    return false;
  }
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    *error = path + ": cannot create the flight log: " + std::strerror(errno);
    return false;
  }
  ncols_ = columns.size();
  opt_ = opt;
  ring_.assign(static_cast<size_t>(opt.capacity_rows) * kLogMaxColumns, 0.0);
  std::string head;
  for (const std::string& c : comments) head += "# " + c + "\n";
  for (size_t i = 0; i < columns.size(); ++i) head += (i ? "," : "") + columns[i];
  head += "\n";
  if (::write(fd_, head.data(), head.size()) != static_cast<ssize_t>(head.size())) {
    *error = path + ": cannot write the flight log header: " + std::strerror(errno);
    ::close(fd_);
    fd_ = -1;
    return false;
  }
  stop_ = false;
  thread_ = std::thread([this] { Run(); });
  return true;
}

bool LogWriter::Push(const double* row) noexcept {
  if (fd_ < 0) return false;
  const uint64_t h = head_.load(std::memory_order_relaxed);
  while (opt_.wait_when_full && !io_error_.load() &&
         h - tail_.load(std::memory_order_acquire) >= static_cast<uint64_t>(opt_.capacity_rows))
    std::this_thread::yield();
  if (h - tail_.load(std::memory_order_acquire) >= static_cast<uint64_t>(opt_.capacity_rows)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  std::memcpy(&ring_[(h % opt_.capacity_rows) * kLogMaxColumns], row, ncols_ * sizeof(double));
  head_.store(h + 1, std::memory_order_release);
  return true;
}

bool LogWriter::Drain(std::string* buf) {
  buf->clear();
  const uint64_t h = head_.load(std::memory_order_acquire);
  uint64_t t = tail_.load(std::memory_order_relaxed);
  const uint64_t n = h - t;
  for (; t < h; ++t) {
    const double* row = &ring_[(t % opt_.capacity_rows) * kLogMaxColumns];
    for (size_t c = 0; c < ncols_; ++c) {
      if (c) buf->push_back(',');
      AppendNumber(buf, row[c]);
    }
    buf->push_back('\n');
  }
  tail_.store(h, std::memory_order_release);
  size_t off = 0;
  while (off < buf->size()) {
    const ssize_t w = ::write(fd_, buf->data() + off, buf->size() - off);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      io_error_ = true;
      return false;
    }
    off += static_cast<size_t>(w);
  }
  written_.fetch_add(n);
  return true;
}

void LogWriter::Run() {
  std::string buf;
  buf.reserve(1 << 16);
  auto last_sync = std::chrono::steady_clock::now(), last_flush = last_sync;
  while (!stop_.load()) {
    // Short naps so that Close() never waits a whole flush period.
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last_flush).count() < opt_.flush_s) continue;
    last_flush = now;
    Drain(&buf);
    if (std::chrono::duration<double>(now - last_sync).count() >= opt_.sync_s) {
      ::fdatasync(fd_);
      last_sync = now;
    }
  }
}

bool LogWriter::Close(std::string* error) {
  if (fd_ < 0) return true;
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  std::string buf;
  Drain(&buf);
  bool ok = !io_error_.load();
  if (::fsync(fd_) != 0) ok = false;
  if (::close(fd_) != 0) ok = false;
  fd_ = -1;
  if (!ok) *error = std::string("the flight log could not be written completely: ") + std::strerror(errno);
  return ok;
}

}  // namespace flt
