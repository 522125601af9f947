#include "ident/sensors/netft_rdt.h"

#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "runtime/io/io_fd.h"
#include "runtime/io/wire.h"

namespace flt {

void EncodeRdtRequest(uint16_t command, uint32_t sample_count, uint8_t out[kRdtRequestSize]) {
  wire::PutBe16(out, kRdtHeader);
  wire::PutBe16(out + 2, command);
  wire::PutBe32(out + 4, sample_count);
}

bool DecodeRdtRequest(const uint8_t* data, size_t n, uint16_t* command, uint32_t* sample_count) {
  if (n != kRdtRequestSize || wire::GetBe16(data) != kRdtHeader) return false;
  *command = wire::GetBe16(data + 2);
  *sample_count = wire::GetBe32(data + 4);
  return true;
}

void EncodeRdtRecord(const RdtRecord& r, uint8_t out[kRdtRecordSize]) {
  wire::PutBe32(out, r.rdt_sequence);
  wire::PutBe32(out + 4, r.ft_sequence);
  wire::PutBe32(out + 8, r.status);
  for (int i = 0; i < 6; ++i) wire::PutBe32(out + 12 + 4 * i, static_cast<uint32_t>(r.counts[i]));
}

int RdtRecordCount(size_t n) {
  if (n == 0 || n % kRdtRecordSize != 0) return -1;
  return static_cast<int>(n / kRdtRecordSize);
}

RdtRecord DecodeRdtRecord(const uint8_t* d, int i) {
  const uint8_t* p = d + static_cast<size_t>(i) * kRdtRecordSize;
  RdtRecord r;
  r.rdt_sequence = wire::GetBe32(p);
  r.ft_sequence = wire::GetBe32(p + 4);
  r.status = wire::GetBe32(p + 8);
  for (int k = 0; k < 6; ++k) r.counts[k] = static_cast<int32_t>(wire::GetBe32(p + 12 + 4 * k));
  return r;
}

NetFtSensor::NetFtSensor(NetFtOptions opt) : opt_(std::move(opt)) {}
NetFtSensor::~NetFtSensor() {
  Stop();
  if (fd_ >= 0) ::close(fd_);
}

std::string NetFtSensor::Describe() const {
  return "ATI Net F/T RDT at " + opt_.host + ":" + std::to_string(opt_.port) + " (" +
         std::to_string(opt_.counts_per_force) + " counts/N, " + std::to_string(opt_.counts_per_torque) + " counts/N*m)";
}

bool NetFtSensor::Send(uint16_t cmd, std::string* error) {
  uint8_t req[kRdtRequestSize];
  EncodeRdtRequest(cmd, 0, req);
  if (::send(fd_, req, sizeof req, 0) != static_cast<ssize_t>(sizeof req)) {
    if (error) *error = "Net F/T " + opt_.host + ": cannot send RDT request: " + std::strerror(errno);
    return false;
  }
  return true;
}

bool NetFtSensor::Start(std::string* error) {
  if (opt_.counts_per_force <= 0 || opt_.counts_per_torque <= 0) {
    *error = "Net F/T: counts per force/torque must be positive";
    return false;
  }
  if (fd_ < 0) {
    fd_ = OpenUdpClient(opt_.host, opt_.port, error);
    if (fd_ < 0) return false;
    // The kernel's receive time of each datagram: a sample's time is when it arrived, however
    // late this process reads it (a stall while a file is synced, a busy host).
    const int on = 1;
    ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);
  }
  // The sequence tracker is kept: packets missed while the link was down count as lost (a
  // device that renumbers on restart shows up as a resync).
  pending_ = next_ = 0;
  return Send(opt_.buffered ? kRdtStartBuffered : kRdtStartRealtime, error);
}

bool NetFtSensor::Bias(std::string* error) {
  if (fd_ < 0) {
    *error = "Net F/T: not started";
    return false;
  }
  return Send(kRdtBias, error);
}

void NetFtSensor::Stop() {
  if (fd_ >= 0) Send(kRdtStop, nullptr);
}

ReadStatus NetFtSensor::Read(FtSample* out, int timeout_ms) {
  if (fd_ < 0) return ReadStatus::kError;
  const double deadline = MonotonicSeconds() + 1e-3 * timeout_ms;
  for (;;) {
    while (next_ < pending_) {
      const RdtRecord r = DecodeRdtRecord(buf_, next_++);
      if (!seq_.Observe(r.rdt_sequence, &stats_)) continue;  // duplicate: counted, not recorded twice
      out->host_time_s = pending_time_;
      out->sequence = r.rdt_sequence;
      out->status = r.status;
      for (int k = 0; k < 3; ++k) out->w[k] = r.counts[k] / opt_.counts_per_force;
      for (int k = 3; k < 6; ++k) out->w[k] = r.counts[k] / opt_.counts_per_torque;
      if (r.status != 0) ++stats_.flagged;
      ++stats_.received;
      return ReadStatus::kSample;
    }
    const double left_ms = 1e3 * (deadline - MonotonicSeconds());
    const int w = WaitReadable(fd_, left_ms > 0 ? static_cast<int>(left_ms + 0.999) : 0);
    if (w < 0) return ReadStatus::kError;
    if (w == 0) {
      if (MonotonicSeconds() >= deadline) return ReadStatus::kTimeout;
      continue;
    }
    iovec iov{buf_, sizeof buf_};
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) continue;
      if (errno == ECONNREFUSED) continue;  // ICMP from a device not (yet) listening
      return ReadStatus::kError;
    }
    const int count = RdtRecordCount(static_cast<size_t>(n));
    if (count < 0) {
      ++stats_.malformed;
      continue;
    }
    pending_ = count;
    next_ = 0;
    pending_time_ = MonotonicSeconds();
    for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c; c = CMSG_NXTHDR(&msg, c))
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec arrived, real_now;
        std::memcpy(&arrived, CMSG_DATA(c), sizeof arrived);
        ::clock_gettime(CLOCK_REALTIME, &real_now);
        // CLOCK_REALTIME to the monotonic clock: the receive happened this long before now.
        const double ago = (real_now.tv_sec - arrived.tv_sec) + 1e-9 * (real_now.tv_nsec - arrived.tv_nsec);
        if (ago >= 0 && ago < 10) pending_time_ -= ago;
      }
  }
}

}  // namespace flt
