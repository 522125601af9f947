#include "runtime/io/actuator_link.h"

#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include "runtime/io/io_fd.h"
#include "runtime/io/wire.h"

namespace flt {

void EncodeActuatorFrame(const ActuatorFrame& f, uint8_t out[kActuatorFrameSize]) noexcept {
  out[0] = 'F';
  out[1] = 'A';
  out[2] = 1;
  out[3] = f.flags;
  wire::PutLe32(out + 4, f.sequence);
  for (int i = 0; i < 6; ++i) wire::PutLeFloat(out + 8 + 4 * i, f.u[i]);
  wire::PutLe16(out + 32, wire::Crc16X25(out, 32));
}

bool DecodeActuatorFrame(const uint8_t* p, size_t n, ActuatorFrame* f) noexcept {
  if (n < kActuatorFrameSize || p[0] != 'F' || p[1] != 'A' || p[2] != 1) return false;
  if (wire::Crc16X25(p, 32) != wire::GetLe16(p + 32)) return false;
  f->flags = p[3];
  f->sequence = wire::GetLe32(p + 4);
  for (int i = 0; i < 6; ++i) f->u[i] = wire::GetLeFloat(p + 8 + 4 * i);
  return true;
}

void EncodeActuatorAck(uint8_t flags, uint32_t sequence, uint8_t out[kActuatorAckSize]) noexcept {
  out[0] = 'F';
  out[1] = 'K';
  out[2] = 1;
  out[3] = flags;
  wire::PutLe32(out + 4, sequence);
  wire::PutLe16(out + 8, wire::Crc16X25(out, 8));
}

bool DecodeActuatorAck(const uint8_t* p, size_t n, uint8_t* flags, uint32_t* sequence) noexcept {
  if (n < kActuatorAckSize || p[0] != 'F' || p[1] != 'K' || p[2] != 1) return false;
  if (wire::Crc16X25(p, 8) != wire::GetLe16(p + 8)) return false;
  *flags = p[3];
  *sequence = wire::GetLe32(p + 4);
  return true;
}

const char* ActuatorStatusName(ActuatorStatus s) noexcept {
  switch (s) {
    case ActuatorStatus::kOk: return "ok";
    case ActuatorStatus::kIoError: return "I/O error";
    case ActuatorStatus::kNotOpen: return "not open";
    case ActuatorStatus::kRejected: return "rejected (NaN command)";
  }
  return "?";
}

namespace {

// One driver for both transports: a datagram socket or a byte stream on a file descriptor.
class FdActuatorDriver final : public ActuatorDriver {
 public:
  FdActuatorDriver(int fd, bool stream) : fd_(fd), stream_(stream) {}
  ~FdActuatorDriver() override {
    SendZero();
    ::close(fd_);
  }
  ActuatorStatus Send(const double u[6]) noexcept override {
    ActuatorFrame f;
    f.flags = kActuatorArmed;
    for (int i = 0; i < 6; ++i) {
      if (std::isnan(u[i])) return ActuatorStatus::kRejected;
      const double lo = i < 2 ? 0.0 : -90.0, hi = i < 2 ? 1.0 : 90.0;
      f.u[i] = static_cast<float>(u[i] < lo ? lo : (u[i] > hi ? hi : u[i]));
    }
    return Write(&f);
  }
  ActuatorStatus SendZero() noexcept override {
    ActuatorFrame f;
    return Write(&f);
  }
  uint32_t PollAcks() noexcept override {
    for (int guard = 0; guard < 64; ++guard) {
      uint8_t b[256];
      const ssize_t n = stream_ ? ::read(fd_, b, sizeof b) : ::recv(fd_, b, sizeof b, MSG_DONTWAIT);
      if (n <= 0) break;
      if (!stream_) {
        Accept(b, static_cast<size_t>(n));
        continue;
      }
      for (ssize_t i = 0; i < n; ++i) {  // stream: slide a 10-byte window over the bytes
        if (ack_len_ == kActuatorAckSize) {
          std::memmove(ack_, ack_ + 1, kActuatorAckSize - 1);
          --ack_len_;
        }
        ack_[ack_len_++] = b[i];
        if (ack_len_ == kActuatorAckSize && Accept(ack_, ack_len_)) ack_len_ = 0;
      }
    }
    return acked_;
  }
  uint32_t last_sent() const noexcept override { return seq_; }

 private:
  bool Accept(const uint8_t* p, size_t n) noexcept {
    uint8_t flags;
    uint32_t s;
    if (!DecodeActuatorAck(p, n, &flags, &s)) return false;
    if (static_cast<int32_t>(s - acked_) > 0) acked_ = s;
    return true;
  }
  ActuatorStatus Write(ActuatorFrame* f) noexcept {
    if (fd_ < 0) return ActuatorStatus::kNotOpen;
    f->sequence = ++seq_;
    uint8_t b[kActuatorFrameSize];
    EncodeActuatorFrame(*f, b);
    const ssize_t n = stream_ ? ::write(fd_, b, sizeof b) : ::send(fd_, b, sizeof b, MSG_NOSIGNAL);
    // UDP to a sink that is not listening yet reports ECONNREFUSED on a later call: not fatal.
    if (n < 0 && !stream_ && errno == ECONNREFUSED) return ActuatorStatus::kOk;
    return n == static_cast<ssize_t>(sizeof b) ? ActuatorStatus::kOk : ActuatorStatus::kIoError;
  }
  int fd_;
  bool stream_;
  uint32_t seq_ = 0, acked_ = 0;
  uint8_t ack_[kActuatorAckSize];
  size_t ack_len_ = 0;
};

}  // namespace

std::unique_ptr<ActuatorDriver> OpenActuatorDriver(const std::string& uri, std::string* error) {
  if (uri.rfind("udp://", 0) == 0) {
    std::string host;
    int port = 0;
    if (!SplitHostPort(uri.substr(6), &host, &port) || port == 0) {
      *error = "actuator URI '" + uri + "': expected udp://HOST:PORT";
      return nullptr;
    }
    const int fd = OpenUdpClient(host, port, error);
    if (fd < 0) return nullptr;
    return std::make_unique<FdActuatorDriver>(fd, false);
  }
  if (uri.rfind("serial:", 0) == 0) {
    std::string path;
    int baud = 115200;
    if (!SplitPathBaud(uri.substr(7), &path, &baud)) {
      *error = "actuator URI '" + uri + "': expected serial:/dev/ttyX[@BAUD]";
      return nullptr;
    }
    const int fd = OpenSerial(path, baud, error);
    if (fd < 0) return nullptr;
    return std::make_unique<FdActuatorDriver>(fd, true);
  }
  *error = "actuator URI '" + uri + "': unknown scheme (use udp://HOST:PORT or serial:/dev/ttyX[@BAUD])";
  return nullptr;
}

bool ZeroAndConfirm(ActuatorDriver* d, double timeout_s) noexcept {
  const double end = MonotonicSeconds() + timeout_s;
  do {
    if (d->SendZero() != ActuatorStatus::kOk) return false;
    const uint32_t want = d->last_sent();
    const double next = MonotonicSeconds() + 0.05;
    while (MonotonicSeconds() < next) {
      if (static_cast<int32_t>(d->PollAcks() - want) >= 0) return true;
      ::usleep(2000);
    }
  } while (MonotonicSeconds() < end);
  return false;
}

}  // namespace flt
