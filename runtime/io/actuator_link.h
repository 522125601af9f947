#pragma once
// The actuator driver layer: how commands u = [eta1, eta2, theta1, theta2, delta1, delta2]
// (throttle fraction 0..1, deflections in degrees) reach the hardware. The bench recorder
// and the vehicle share this one driver (runtime/io: Send never allocates, never
// throws, always returns a status; it depends on nothing but the C library).
//
// Wire protocol "FLOAT actuator frame" v1 (little-endian), the same bytes over UDP (one frame
// per datagram) or a serial line (a stream; the CRC resynchronises):
//   command (34 bytes): 'F' 'A' | u8 version=1 | u8 flags (bit0 armed: 0 = rotors must stop,
//                       surfaces to 0) | u32 sequence | 6 x float32 u | u16 CRC-16/X-25 of bytes 0..31
//   ack (10 bytes):     'F' 'K' | u8 version=1 | u8 flags echoed | u32 sequence | u16 CRC of 0..7
// A sink (the actuator board) applies a command and answers with its ack. The sink must stop
// the rotors on its own when commands stop arriving (its watchdog); the driver keeps sending.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

namespace flt {

inline constexpr size_t kActuatorFrameSize = 34;
inline constexpr size_t kActuatorAckSize = 10;
inline constexpr uint8_t kActuatorArmed = 0x01;

struct ActuatorFrame {
  uint8_t flags = 0;
  uint32_t sequence = 0;
  float u[6] = {0, 0, 0, 0, 0, 0};
};

void EncodeActuatorFrame(const ActuatorFrame& f, uint8_t out[kActuatorFrameSize]) noexcept;
// false when the magic, version or CRC is wrong.
bool DecodeActuatorFrame(const uint8_t* p, size_t n, ActuatorFrame* f) noexcept;
void EncodeActuatorAck(uint8_t flags, uint32_t sequence, uint8_t out[kActuatorAckSize]) noexcept;
bool DecodeActuatorAck(const uint8_t* p, size_t n, uint8_t* flags, uint32_t* sequence) noexcept;

enum class ActuatorStatus { kOk, kIoError, kNotOpen, kRejected };
const char* ActuatorStatusName(ActuatorStatus s) noexcept;

class ActuatorDriver {
 public:
  virtual ~ActuatorDriver() = default;
  // Commands u (armed). Inputs are clamped to the physical range (throttle 0..1, |deflection|
  // <= 90 deg); NaN is rejected (kRejected) and nothing is sent.
  virtual ActuatorStatus Send(const double u[6]) noexcept = 0;
  // Rotors to zero, surfaces to zero, disarmed.
  virtual ActuatorStatus SendZero() noexcept = 0;
  // Reads pending acknowledgements without blocking; returns the newest acknowledged sequence.
  virtual uint32_t PollAcks() noexcept = 0;
  virtual uint32_t last_sent() const noexcept = 0;
};

// Opens "udp://HOST:PORT" or "serial:/dev/ttyX[@BAUD]". nullptr and *error on failure.
// (Configuration: may allocate.)
std::unique_ptr<ActuatorDriver> OpenActuatorDriver(const std::string& uri, std::string* error);

// Sends SendZero() and waits for its acknowledgement, re-sending every 50 ms for up to
// timeout_s. True when the sink confirmed it.
bool ZeroAndConfirm(ActuatorDriver* d, double timeout_s) noexcept;

}  // namespace flt
