#include "ident/sensors/bota_serial.h"

#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "runtime/io/io_fd.h"
#include "runtime/io/wire.h"

namespace flt {

void EncodeBotaFrame(const BotaFrame& f, uint8_t out[kBotaFrameSize]) {
  out[0] = kBotaHeader;
  wire::PutLe16(out + 1, f.status);
  for (int i = 0; i < 6; ++i) wire::PutLeFloat(out + 3 + 4 * i, f.w[i]);
  wire::PutLe32(out + 27, f.timestamp);
  wire::PutLeFloat(out + 31, f.temperature);
  wire::PutLe16(out + 35, wire::Crc16X25(out + 1, 34));
}

size_t BotaFrameParser::Feed(const uint8_t* data, size_t n, LinkStats*) {
  const size_t take = n < sizeof buf_ - len_ ? n : sizeof buf_ - len_;
  std::memcpy(buf_ + len_, data, take);
  len_ += take;
  return take;
}

bool BotaFrameParser::Next(BotaFrame* out, LinkStats* stats) {
  size_t pos = 0;
  bool found = false;
  while (pos < len_) {
    if (buf_[pos] != kBotaHeader) {
      ++pos;
      ++stats->skipped_bytes;
      continue;
    }
    if (len_ - pos < kBotaFrameSize) break;  // wait for the rest
    const uint8_t* f = buf_ + pos;
    if (wire::Crc16X25(f + 1, 34) != wire::GetLe16(f + 35)) {
      ++stats->crc_errors;
      ++pos;  // not a frame start after all: hunt on
      ++stats->skipped_bytes;
      continue;
    }
    out->status = wire::GetLe16(f + 1);
    for (int i = 0; i < 6; ++i) out->w[i] = wire::GetLeFloat(f + 3 + 4 * i);
    out->timestamp = wire::GetLe32(f + 27);
    out->temperature = wire::GetLeFloat(f + 31);
    pos += kBotaFrameSize;
    found = true;
    break;
  }
  std::memmove(buf_, buf_ + pos, len_ - pos);
  len_ -= pos;
  return found;
}

BotaSerialSensor::BotaSerialSensor(BotaOptions opt) : opt_(std::move(opt)) {}
BotaSerialSensor::~BotaSerialSensor() {
  if (fd_ >= 0) ::close(fd_);
}

std::string BotaSerialSensor::Describe() const {
  return "Bota-style serial F/T on " + opt_.device + " at " + std::to_string(opt_.baud) + " baud";
}

bool BotaSerialSensor::Start(std::string* error) {
  if (fd_ < 0) {
    fd_ = OpenSerial(opt_.device, opt_.baud, error);
    if (fd_ < 0) return false;
  }
  have_last_ = false;
  return true;
}

bool BotaSerialSensor::Bias(std::string* error) {
  *error = "the serial frame protocol has no bias command (configure the sensor's offset, or bias in post-processing)";
  return false;
}

ReadStatus BotaSerialSensor::Read(FtSample* out, int timeout_ms) {
  if (fd_ < 0) return ReadStatus::kError;
  const double deadline = MonotonicSeconds() + 1e-3 * timeout_ms;
  BotaFrame f;
  for (;;) {
    for (;;) {  // drain what was read into the parser, frame by frame
      if (parser_.Next(&f, &stats_)) {
        out->host_time_s = MonotonicSeconds();
        // The device counts time, not frames: derive a frame count when the period is known.
        if (have_last_ && opt_.period_s > 0) {
          const double dt = static_cast<double>(f.timestamp - last_ts_) * opt_.tick_s;
          const long k = std::lround(dt / opt_.period_s);
          count_ += static_cast<uint32_t>(k > 0 ? k : 1);
          if (k > 1) stats_.lost += static_cast<uint64_t>(k - 1);
        } else {
          ++count_;
        }
        have_last_ = true;
        last_ts_ = f.timestamp;
        out->sequence = count_;
        out->status = f.status;
        for (int i = 0; i < 6; ++i) out->w[i] = f.w[i];
        if (f.status != 0) ++stats_.flagged;
        ++stats_.received;
        return ReadStatus::kSample;
      }
      if (rx_pos_ >= rx_len_) break;
      rx_pos_ += parser_.Feed(rx_ + rx_pos_, rx_len_ - rx_pos_, &stats_);
    }
    const double left_ms = 1e3 * (deadline - MonotonicSeconds());
    const int w = WaitReadable(fd_, left_ms > 0 ? static_cast<int>(left_ms + 0.999) : 0);
    if (w < 0) return ReadStatus::kError;
    if (w == 0) {
      if (MonotonicSeconds() >= deadline) return ReadStatus::kTimeout;
      continue;
    }
    const ssize_t n = ::read(fd_, rx_, sizeof rx_);
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) continue;
      return ReadStatus::kError;
    }
    if (n == 0) {  // hang-up (pty closed): nothing more will come until reopened
      if (MonotonicSeconds() >= deadline) return ReadStatus::kTimeout;
      ::usleep(1000);
      continue;
    }
    rx_len_ = static_cast<size_t>(n);
    rx_pos_ = 0;
  }
}

}  // namespace flt
