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

}  // namespace flt::test
