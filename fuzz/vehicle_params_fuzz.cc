// libFuzzer harness: vehicle.json (runtime/control/vehicle_params, with its failsafe and
// px4_outputs sections). Accepted parameters satisfy the documented invariants.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "runtime/control/vehicle_params.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  flt::VehicleParams p;
  std::string err;
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (!flt::ParseVehicleParams(text, "fuzz.json", &p, &err)) {
    if (err.empty()) std::abort();
    return 0;
  }
  const auto& m = p.px4_outputs;
  if (m.motor_index[0] == m.motor_index[1]) std::abort();
  for (int i = 0; i < 4; ++i) {
    if (m.servo_index[i] < 0 || m.servo_index[i] > 7 || !(m.servo_full_scale_deg[i] > 0)) std::abort();
    if (m.servo_sign[i] != 1.0 && m.servo_sign[i] != -1.0) std::abort();
  }
  for (int i = 0; i < 3; ++i)
    if (!(p.failsafe.geofence_min_m[i] < p.failsafe.geofence_max_m[i])) std::abort();
  return 0;
}
