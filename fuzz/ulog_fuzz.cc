// PX4 ULog files: any bytes must read or fail with a file:offset message, never crash or hang
// (nested formats, appended-data offsets, truncated messages); a successful import has columns
// of one length.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/flightlog/flight_import.h"
#include "ident/flightlog/ulog_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view b(reinterpret_cast<const char*>(data), size);
  flt::flightlog::UlogFile f;
  std::string err;
  if (flt::flightlog::ReadUlog(b, "fuzz.ulg", {"actuator_motors", "vehicle_odometry", "sensor_combined", "a", "t"}, nullptr,
                               &f, &err))
    for (const auto& t : f.topics)
      for (const auto& v : t.values)
        if (v.size() != t.timestamp_us.size()) __builtin_trap();
  flt::flightlog::FlightImport r;
  if (flt::flightlog::ImportFlight("ulog", b, "fuzz.ulg", {}, &r, &err))
    for (const auto& c : r.log.cols)
      if (c.size() != r.log.rows()) __builtin_trap();
  return 0;
}
