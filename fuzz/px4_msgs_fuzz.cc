// PX4 DDS payloads (runtime/io/px4/px4_msgs): every incoming message type is decoded from any
// bytes; the first byte picks the type. A decoded message must re-encode, and the re-encoded
// bytes decode to the same message (bit for bit, NaNs included), and decoding must never read
// outside the buffer (ASan).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "runtime/io/px4/px4_msgs.h"

namespace {
template <typename T>
void RoundTrip(const uint8_t* data, size_t size) {
  T m;
  if (!flt::px4::Decode(data, size, &m)) return;
  uint8_t buf[256];
  size_t n;
  // vehicle_status: re-encoded in the release its length says (v1.15 from 4 + 82 bytes on).
  [[maybe_unused]] const flt::px4::Px4Version v = flt::px4::VehicleStatusVersionOfLength(size);
  if constexpr (std::is_same_v<T, flt::px4::VehicleStatus>) n = flt::px4::Encode(m, v, buf, sizeof buf);
  else n = flt::px4::Encode(m, buf, sizeof buf);
  if (n == 0) __builtin_trap();
  T back;
  if (!flt::px4::Decode(buf, n, &back)) __builtin_trap();
  uint8_t buf2[256];
  size_t n2;
  if constexpr (std::is_same_v<T, flt::px4::VehicleStatus>) n2 = flt::px4::Encode(back, v, buf2, sizeof buf2);
  else n2 = flt::px4::Encode(back, buf2, sizeof buf2);
  if (n2 != n || std::memcmp(buf, buf2, n) != 0) __builtin_trap();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  // A copy of exactly the remaining bytes, so ASan sees any read past the end.
  std::vector<uint8_t> payload(data + 1, data + size);
  const uint8_t* p = payload.empty() ? nullptr : payload.data();
  switch (data[0] % 7) {
    case 0: RoundTrip<flt::px4::OffboardControlMode>(p, payload.size()); break;
    case 1: RoundTrip<flt::px4::VehicleCommand>(p, payload.size()); break;
    case 2: RoundTrip<flt::px4::ActuatorMotors>(p, payload.size()); break;
    case 3: RoundTrip<flt::px4::ActuatorServos>(p, payload.size()); break;
    case 4: RoundTrip<flt::px4::VehicleOdometry>(p, payload.size()); break;
    case 5: RoundTrip<flt::px4::VehicleStatus>(p, payload.size()); break;
    case 6: RoundTrip<flt::px4::VehicleThrustSetpoint>(p, payload.size()); break;
  }
  return 0;
}
