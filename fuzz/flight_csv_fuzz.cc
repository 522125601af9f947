// Text flight logs (import-flight nanobench and generic): any text must import or fail with a
// message, never crash; a successful import has columns of one length and a time that rises.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/flightlog/flight_import.h"

static void Check(const flt::flightlog::FlightImport& r) {
  for (const auto& c : r.log.cols)
    if (c.size() != r.log.rows()) __builtin_trap();
  const auto& t = r.log.col("t");
  for (size_t i = 1; i < t.size(); ++i)
    if (!(t[i] >= t[i - 1])) __builtin_trap();
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  flt::flightlog::FlightImport r;
  std::string err;
  flt::flightlog::FlightImportOptions o;
  if (flt::flightlog::ImportFlight("nanobench", text, "fuzz.csv", o, &r, &err)) Check(r);
  o.maps = {"time (ms)=t", "n=x", "e=y", "d=z", "qw=qw", "qx=qx", "qy=qy", "qz=qz", "p*2=wx", "q=wy", "r - p=wz",
            "acc_z (g)=imu_az", "acc_x=imu_ax", "acc_y=imu_ay", "pwm (us)=u_m1", "vb=vbat"};
  o.world = flt::flightlog::WorldFrame::kNed;
  o.body = flt::flightlog::BodyFrame::kFrd;
  o.rates_in_world = true;
  if (flt::flightlog::ImportFlight("generic", text, "fuzz.csv", o, &r, &err)) Check(r);
  return 0;
}
