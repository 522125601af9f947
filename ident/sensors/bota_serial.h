#pragma once
// A Bota-style binary force/torque frame over a serial line (Rokubi/SensONE serial sensors in
// binary run mode), and a sensor that reads it.
//
// Frame (37 bytes, little-endian): 0xAA header; uint16 status; float32 Fx Fy Fz (N), Tx Ty Tz
// (N*m); uint32 timestamp (device ticks); float32 temperature (degC); uint16 CRC-16/X-25 over
// the 34 bytes between header and CRC. Status bits: 0 app took too long, 1 over range,
// 2 invalid measurements, 3 raw (uncalibrated) measurements.
// The parser resynchronises on the header byte: a CRC failure discards one byte and searches
// again, so a corrupted stream costs the frames it corrupted, which are counted.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/sensors/ft_sensor.h"

namespace flt {

inline constexpr uint8_t kBotaHeader = 0xAA;
inline constexpr size_t kBotaFrameSize = 37;

struct BotaFrame {
  uint16_t status = 0;
  float w[6] = {0, 0, 0, 0, 0, 0};
  uint32_t timestamp = 0;
  float temperature = 0;
};

void EncodeBotaFrame(const BotaFrame& f, uint8_t out[kBotaFrameSize]);

// Streaming parser: Feed() bytes as they come; complete, CRC-valid frames are returned by Next().
// Fixed buffer, no allocation.
class BotaFrameParser {
 public:
  // Consumes up to n bytes (returns how many it took; feed the rest after draining Next()).
  size_t Feed(const uint8_t* data, size_t n, LinkStats* stats);
  // Extracts the next complete frame, if any.
  bool Next(BotaFrame* out, LinkStats* stats);

 private:
  uint8_t buf_[kBotaFrameSize * 8];
  size_t len_ = 0;
};

struct BotaOptions {
  std::string device;
  int baud = 460800;
  double tick_s = 1e-6;  // timestamp unit, for the sequence (frame count = delta / period)
  double period_s = 0;   // expected frame period for gap counting (0: count CRC errors only)
};

class BotaSerialSensor final : public ForceTorqueSensor {
 public:
  explicit BotaSerialSensor(BotaOptions opt);
  ~BotaSerialSensor() override;
  bool Start(std::string* error) override;
  bool Bias(std::string* error) override;
  ReadStatus Read(FtSample* out, int timeout_ms) override;
  void Stop() override {}
  const LinkStats& stats() const override { return stats_; }
  std::string Describe() const override;

 private:
  BotaOptions opt_;
  int fd_ = -1;
  LinkStats stats_;
  BotaFrameParser parser_;
  uint8_t rx_[512];
  size_t rx_len_ = 0, rx_pos_ = 0;
  uint32_t count_ = 0;
  bool have_last_ = false;
  uint32_t last_ts_ = 0;
};

}  // namespace flt
