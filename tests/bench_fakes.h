#pragma once
// Loopback fakes for the bench tests: an ATI Net F/T that streams RDT records over UDP (with
// injected loss, reordering, device-flagged samples and an outage), and an actuator sink that
// acknowledges FLOAT actuator frames. Both run on 127.0.0.1 with ephemeral ports, in a thread
// with bounded loops (they stop by themselves after max_run_s).
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <mutex>
#include <random>
#include <set>
#include <thread>
#include <vector>

#include "runtime/io/actuator_link.h"
#include "runtime/io/io_fd.h"
#include "ident/sensors/netft_rdt.h"

namespace flt::test {

inline int BindLoopbackUdp(int* port) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  *port = ntohs(a.sin_port);
  return fd;
}

class FakeActuatorSink {
 public:
  FakeActuatorSink() {
    fd_ = BindLoopbackUdp(&port_);
    th_ = std::thread([this] { Run(); });
  }
  ~FakeActuatorSink() {
    stop_ = true;
    th_.join();
    ::close(fd_);
  }
  int port() const { return port_; }
  std::vector<ActuatorFrame> frames() const {
    std::lock_guard<std::mutex> l(mu_);
    return frames_;
  }
  ActuatorFrame last() const {
    std::lock_guard<std::mutex> l(mu_);
    return frames_.empty() ? ActuatorFrame{} : frames_.back();
  }
  int bad() const { return bad_; }

 private:
  void Run() {
    const double end = MonotonicSeconds() + 60;
    while (!stop_ && MonotonicSeconds() < end) {
      if (WaitReadable(fd_, 5) <= 0) continue;
      uint8_t b[128];
      sockaddr_in from{};
      socklen_t fl = sizeof from;
      const ssize_t n = ::recvfrom(fd_, b, sizeof b, 0, reinterpret_cast<sockaddr*>(&from), &fl);
      ActuatorFrame f;
      if (n <= 0 || !DecodeActuatorFrame(b, static_cast<size_t>(n), &f)) {
        ++bad_;
        continue;
      }
      {
        std::lock_guard<std::mutex> l(mu_);
        frames_.push_back(f);
      }
      uint8_t ack[kActuatorAckSize];
      EncodeActuatorAck(f.flags, f.sequence, ack);
      ::sendto(fd_, ack, sizeof ack, 0, reinterpret_cast<sockaddr*>(&from), fl);
    }
  }
  int fd_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> bad_{0};
  mutable std::mutex mu_;
  std::vector<ActuatorFrame> frames_;
  std::thread th_;
};

struct FakeNetFtConfig {
  double rate_hz = 1000;
  uint32_t first_seq = 1000;
  int drop_mod = 0;          // withhold seq when seq % drop_mod == 0 (after the first 50)
  int swap_mod = 0;          // send seq+1 before seq when seq % swap_mod == 0
  int flag_mod = 0;          // status word nonzero when seq % flag_mod == 0
  double outage_at_s = -1;   // withhold everything for outage_s, starting this long after start
  double outage_s = 0;
  double noise_n = 0.05;     // Gaussian noise on every channel (N, N*m)
  double counts_per_force = 1e6, counts_per_torque = 1e6;
  std::function<void(double w[6])> wrench;  // the true wrench now (e.g. from the sink's command)
};

class FakeNetFt {
 public:
  explicit FakeNetFt(FakeNetFtConfig c) : cfg_(std::move(c)) {
    fd_ = BindLoopbackUdp(&port_);
    th_ = std::thread([this] { Run(); });
  }
  ~FakeNetFt() {
    stop_ = true;
    th_.join();
    ::close(fd_);
  }
  int port() const { return port_; }
  std::set<uint32_t> delivered() const {
    std::lock_guard<std::mutex> l(mu_);
    return delivered_;
  }
  std::set<uint32_t> withheld() const {
    std::lock_guard<std::mutex> l(mu_);
    return withheld_;
  }
  std::set<uint32_t> swapped() const {  // the late seq of each swap
    std::lock_guard<std::mutex> l(mu_);
    return swapped_;
  }
  std::vector<uint32_t> send_order() const {  // every delivered seq, in the order sent
    std::lock_guard<std::mutex> l(mu_);
    return send_order_;
  }
  int starts() const { return starts_; }
  int stops() const { return stops_; }
  int biases() const { return biases_; }

 private:
  void Send(uint32_t seq, const sockaddr_in& to) {
    double w[6] = {0, 0, 0, 0, 0, 0};
    if (cfg_.wrench) cfg_.wrench(w);
    RdtRecord r;
    r.rdt_sequence = seq;
    r.ft_sequence = seq * 4;
    r.status = cfg_.flag_mod && seq % cfg_.flag_mod == 0 ? 0x80000000u : 0;
    for (int i = 0; i < 6; ++i) {
      const double v = w[i] - bias_[i] + cfg_.noise_n * n01_(rng_);
      r.counts[i] = static_cast<int32_t>(std::lround(v * (i < 3 ? cfg_.counts_per_force : cfg_.counts_per_torque)));
    }
    uint8_t b[kRdtRecordSize];
    EncodeRdtRecord(r, b);
    ::sendto(fd_, b, sizeof b, 0, reinterpret_cast<const sockaddr*>(&to), sizeof to);
    std::lock_guard<std::mutex> l(mu_);
    delivered_.insert(seq);
    send_order_.push_back(seq);
  }
  void Run() {
    const double end = MonotonicSeconds() + 60;
    bool streaming = false;
    sockaddr_in client{};
    uint32_t seq = cfg_.first_seq;
    double t_start = 0, next = 0;
    while (!stop_ && MonotonicSeconds() < end) {
      const double now = MonotonicSeconds();
      const int wait_ms = streaming ? std::max(0, static_cast<int>(1e3 * (next - now))) : 5;
      if (WaitReadable(fd_, wait_ms) > 0) {
        uint8_t b[64];
        sockaddr_in from{};
        socklen_t fl = sizeof from;
        const ssize_t n = ::recvfrom(fd_, b, sizeof b, 0, reinterpret_cast<sockaddr*>(&from), &fl);
        uint16_t cmd;
        uint32_t count;
        if (n > 0 && DecodeRdtRequest(b, static_cast<size_t>(n), &cmd, &count)) {
          if (cmd == kRdtStartRealtime) {
            ++starts_;
            client = from;
            if (!streaming) t_start = next = MonotonicSeconds();
            streaming = true;
          } else if (cmd == kRdtStop) {
            ++stops_;
            streaming = false;
          } else if (cmd == kRdtBias) {
            ++biases_;
            if (cfg_.wrench) cfg_.wrench(bias_);
          }
        }
      }
      if (!streaming) continue;
      // Catch up with the clock, one record per datagram. The device's time is the records'
      // nominal time (next), not when this thread got to run: a stall of this thread delays
      // the records' delivery (as a network would), never what the device measured or withheld.
      for (int burst = 0; burst < 2000 && MonotonicSeconds() >= next; ++burst) {
        const double t = next - t_start;
        next += 1.0 / cfg_.rate_hz;
        const bool outage = cfg_.outage_at_s >= 0 && t >= cfg_.outage_at_s && t < cfg_.outage_at_s + cfg_.outage_s;
        const bool late_ok = seq - cfg_.first_seq > 50;
        auto dropped = [&](uint32_t s) { return late_ok && cfg_.drop_mod && s % cfg_.drop_mod == 0; };
        if (outage || dropped(seq)) {
          std::lock_guard<std::mutex> l(mu_);
          withheld_.insert(seq++);
          continue;
        }
        if (late_ok && cfg_.swap_mod && seq % cfg_.swap_mod == 0 && !dropped(seq + 1)) {
          Send(seq + 1, client);
          Send(seq, client);
          {
            std::lock_guard<std::mutex> l(mu_);
            swapped_.insert(seq);
          }
          seq += 2;
          next += 1.0 / cfg_.rate_hz;
          continue;
        }
        Send(seq++, client);
      }
    }
  }
  FakeNetFtConfig cfg_;
  int fd_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<int> starts_{0}, stops_{0}, biases_{0};
  double bias_[6] = {0, 0, 0, 0, 0, 0};
  std::mt19937_64 rng_{7};
  std::normal_distribution<double> n01_{0.0, 1.0};
  mutable std::mutex mu_;
  std::set<uint32_t> delivered_, withheld_, swapped_;
  std::vector<uint32_t> send_order_;
  std::thread th_;
};

}  // namespace flt::test
