// Crazyflie uSD binary logs: any bytes must import or fail with a file:offset message, never
// crash. The CRC-32 would stop the fuzzer at the first flipped byte, so each input is tried as
// given and again with its last 4 bytes replaced by the CRC of the rest: the parser behind it is
// reached by every input.
#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/flightlog/flight_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string b(reinterpret_cast<const char*>(data), size);
  flt::flightlog::FlightImport r;
  std::string err;
  flt::flightlog::ImportFlight("cfusd", b, "fuzz.bin", {}, &r, &err);
  if (size >= 4) {
    const uint32_t crc = static_cast<uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(b.data()), static_cast<uInt>(size - 4)));
    for (int i = 0; i < 4; ++i) b[size - 4 + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
    if (flt::flightlog::ImportFlight("cfusd", b, "fuzz.bin", {}, &r, &err))
      for (const auto& c : r.log.cols)
        if (c.size() != r.log.rows()) __builtin_trap();
  }
  return 0;
}
