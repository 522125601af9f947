// Serial byte streams: Bota-style F/T frames and FLOAT actuator frames/acks. Any stream, fed in
// any chunking, must only ever yield CRC-valid frames and never overrun the parser's buffer.
#include <cstddef>
#include <cstdint>

#include "runtime/io/actuator_link.h"
#include "ident/sensors/bota_serial.h"
#include "runtime/io/wire.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const size_t chunk = 1 + data[0] % 64;  // the first byte picks the chunk size
  flt::BotaFrameParser p;
  flt::LinkStats s;
  size_t pos = 1;
  while (pos < size) {
    const size_t n = size - pos < chunk ? size - pos : chunk;
    size_t used = 0;
    while (used < n) {
      used += p.Feed(data + pos + used, n - used, &s);
      flt::BotaFrame f;
      while (p.Next(&f, &s)) {
        uint8_t b[flt::kBotaFrameSize];
        flt::EncodeBotaFrame(f, b);  // a parsed frame re-encodes to a CRC-valid frame
        if (flt::wire::Crc16X25(b + 1, 34) != flt::wire::GetLe16(b + 35)) __builtin_trap();
      }
    }
    pos += n;
  }
  flt::ActuatorFrame a;
  uint8_t flags;
  uint32_t seq;
  for (size_t i = 0; i + 1 < size; ++i) {
    flt::DecodeActuatorFrame(data + i, size - i, &a);
    flt::DecodeActuatorAck(data + i, size - i, &flags, &seq);
  }
  return 0;
}
