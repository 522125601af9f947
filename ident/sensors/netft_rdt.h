#pragma once
// ATI Net F/T "Raw Data Transfer" (RDT) over UDP, port 49152.
//
// Request (8 bytes, big-endian): uint16 header 0x1234, uint16 command, uint32 sample count
// (0 = stream until stopped). Commands: 0x0000 stop, 0x0002 start real-time streaming,
// 0x0003 start buffered streaming (several records per datagram), 0x0042 set software bias.
// Record (36 bytes, big-endian): uint32 rdt_sequence, uint32 ft_sequence, uint32 status,
// int32 Fx Fy Fz Tx Ty Tz in counts. A datagram carries one record (real-time) or a whole
// number of records (buffered); anything else is malformed and counted.
// Units: force = counts / counts_per_force (N), torque = counts / counts_per_torque (N*m).
// The device serves its calibration over HTTP (netftapi2.xml, cfgcpf/cfgcpt); pass the values.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/sensors/ft_sensor.h"

namespace flt {

inline constexpr int kRdtPort = 49152;
inline constexpr uint16_t kRdtHeader = 0x1234;
inline constexpr size_t kRdtRequestSize = 8;
inline constexpr size_t kRdtRecordSize = 36;
enum RdtCommand : uint16_t { kRdtStop = 0x0000, kRdtStartRealtime = 0x0002, kRdtStartBuffered = 0x0003, kRdtBias = 0x0042 };

struct RdtRecord {
  uint32_t rdt_sequence = 0, ft_sequence = 0, status = 0;
  int32_t counts[6] = {0, 0, 0, 0, 0, 0};
};

void EncodeRdtRequest(uint16_t command, uint32_t sample_count, uint8_t out[kRdtRequestSize]);
// Decodes a request (for fakes and tests); false if the header is wrong or n != 8.
bool DecodeRdtRequest(const uint8_t* data, size_t n, uint16_t* command, uint32_t* sample_count);
void EncodeRdtRecord(const RdtRecord& r, uint8_t out[kRdtRecordSize]);
// Number of records in a datagram of n bytes, or -1 when n is not a positive multiple of 36.
int RdtRecordCount(size_t n);
// Decodes record i of a datagram (caller checked RdtRecordCount).
RdtRecord DecodeRdtRecord(const uint8_t* datagram, int i);

struct NetFtOptions {
  std::string host;
  int port = kRdtPort;
  double counts_per_force = 1e6;   // counts per N (ATI's default for many calibrations)
  double counts_per_torque = 1e6;  // counts per N*m
  bool buffered = false;           // request buffered streaming (0x0003)
};

class NetFtSensor final : public ForceTorqueSensor {
 public:
  explicit NetFtSensor(NetFtOptions opt);
  ~NetFtSensor() override;
  bool Start(std::string* error) override;
  bool Bias(std::string* error) override;
  ReadStatus Read(FtSample* out, int timeout_ms) override;
  void Stop() override;
  const LinkStats& stats() const override { return stats_; }
  std::string Describe() const override;

 private:
  bool Send(uint16_t cmd, std::string* error);
  NetFtOptions opt_;
  int fd_ = -1;
  LinkStats stats_;
  SequenceTracker seq_;
  uint8_t buf_[kRdtRecordSize * 40 + 1];
  int pending_ = 0, next_ = 0;  // records of the last datagram not yet returned
  double pending_time_ = 0;
};

}  // namespace flt
