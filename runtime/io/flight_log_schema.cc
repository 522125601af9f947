#include "runtime/io/flight_log_schema.h"

#include <iterator>

namespace flt {
namespace {
const char* kW[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
const char* kU[6] = {"eta1", "eta2", "theta1", "theta2", "delta1", "delta2"};
}  // namespace

bool FlightLogTruthOnly(const std::string& name) {
  return name.rfind("wt_", 0) == 0 || name.rfind("act_", 0) == 0 || name == "payload_kg";
}

std::vector<std::string> FlightLogBaseColumns(bool timing) { return FlightLogBaseColumns(timing, {}); }

std::vector<std::string> FlightLogBaseColumns(bool timing, const std::vector<std::string>& actuators) {
  const std::vector<std::string> commands = actuators.empty() ? std::vector<std::string>(std::begin(kU), std::end(kU)) : actuators;
  std::vector<std::string> c = {"t",  "x",  "y",  "z",  "vx", "vy", "vz", "qw", "qx", "qy",
                                "qz", "wx", "wy", "wz", "x_ref", "y_ref", "z_ref", "vx_ref",
                                "vy_ref", "vz_ref", "qw_ref", "qx_ref", "qy_ref", "qz_ref"};
  for (const char* prefix : {"wd_", "sigma_", "wc_", "wa_", "wt_"})
    for (const char* w : kW) c.push_back(std::string(prefix) + w);
  for (const char* prefix : {"u_", "act_"})
    for (const std::string& u : commands) c.push_back(prefix + u);
  for (const char* n : {"alloc_status", "ctrl_status", "alloc_iters"}) c.push_back(n);
  if (timing) c.push_back("solve_us");
  for (const char* n : {"vbat", "h_upper", "h_lower", "payload_kg"}) c.push_back(n);
  return c;
}

std::vector<std::string> FlightLogRuntimeColumns() {
  return {"phase", "failsafe", "cycle_us", "jitter_us", "latency_us", "odom_age_ms", "deadline_miss"};
}

}  // namespace flt
