#pragma once
// Shared by the real-PX4 tests (sitl_px4_e2e_test, sitl_px4_fly_test): a shell command's exit
// status and output, and why PX4 SITL cannot run here ("" when it can).
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "tests/test_util.h"

namespace flt::test {

inline RunResult RunShell(const std::string& cmd) {
  RunResult r;
  FILE* f = popen((cmd + " 2>&1").c_str(), "r");
  if (!f) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) r.out.append(buf, n);
  const int st = pclose(f);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

inline const std::string& Px4SitlScript() {
  static const std::string s = std::string(FLOAT_SOURCE_DIR) + "/scripts/px4-sitl.sh";
  return s;
}

inline std::string Px4SitlUnavailable() {
  const char* sw = std::getenv("FLOAT_PX4_SITL");
  if (sw && std::string(sw) == "0") return "FLOAT_PX4_SITL=0: the real-PX4 tests are switched off";
  if (!FileExists(std::string(FLOAT_BIN_DIR) + "/float-runtime")) return "float-runtime is not built";
  const RunResult st = RunShell("bash " + Px4SitlScript() + " status");
  if (st.status != 0) return "no PX4 SITL build: " + st.out + " (scripts/px4-sitl.sh build makes it: 12.6 CPU-minutes)";
  if (RunShell("unshare -n true").status != 0)
    return "network namespaces are not permitted here (unshare -n needs root or CAP_SYS_ADMIN)";
  return "";
}

// PX4's EKF2 tuned for SIH's sensors (set after boot, before the runtime starts), for every
// real-PX4 test (the e2e handshake failed once in CI on a geofence from the same drift). With EKF2's
// defaults the height estimate of SIH's vehicle was 0.85 to 1.14 m off the truth in each of 6
// flights with PX4's log kept (mean over the 8-shape; sign at random): the vehicle flew at 2 m,
// or sat on the ground while the estimate said 1 m (one flight in three failed, 4 of 9). The
// height reference is then GNSS altitude, which SIH draws with 0.5 m of white noise (epv 1.78
// m); the barometer, SIH's truth plus 1 Pa (~0.08 m) of noise, is weighted as 3.5 m
// (EKF2_BARO_NOISE) and follows the estimate through its bias state; the conditional range aid
// (EKF2_RNG_CTRL 1) pins the height to the range finder minus a bias whose process noise EKF2
// boosts 1000-fold once its innovations keep one sign (bias_estimator.cpp), so the bias, and the
// height with it, walked off at 0.15 m/s while the range innovations stayed at zero. Here: no
// GNSS altitude (EKF2_GPS_CTRL 5: position and velocity), so the barometer becomes the height
// reference (EKF2_HGT_REF set after boot does not switch a running reference; the fallback
// does), weighted as what SIH draws; no baro ground-effect deadzone (SIH has no ground effect:
// the 4 m deadzone ignored a falling baro whenever the estimate was within 0.5 m of the
// terrain); no range aid. Over 4 flights the height was then within 0.22 m of the truth (mean),
// 0.08 to 0.23 m RMS. The time-sync jumps PX4 logs came in passing flights as often, and in the
// failing ones after the estimate had left the truth. docs/px4.md "Limits" has the evidence.
inline constexpr const char* kSihEkfParams =
    " --param EKF2_GPS_CTRL=5 --param EKF2_BARO_NOISE=0.1 --param EKF2_GND_EFF_DZ=0 --param EKF2_RNG_CTRL=0";

}  // namespace flt::test
