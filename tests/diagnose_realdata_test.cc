// Issue 11 on data the project did not make: the RCbenchmark 1520 exports in
// ../shared/realdata/rcbenchmark-1520 (SOURCE.md there), through the user's path:
// `float-ident import rcbenchmark`, `fit`, `diagnose --json`.
//   3S runs (*_11.csv): the supply is current limited near 11 A, the voltage falls from ~11 V to
//   as low as 7-9 V over the top steps, and the thrust falls with it. Required: the voltage named
//   as the cause in >= 15 of 16, no response (current, power, speed, efficiency) ever named as a
//   cause, and the held-out RMSE of Fz falls (factor printed: geometric mean over the runs of
//   the time-blocked held-out RMSE of the refitted model over that of the extended one).
//   2S runs (*_7.csv): printed, with the voltage span; no response is ever named there either.
// Skipped with a reason when ../shared is absent (FLOAT_SHARED_DIR; the environment variable
// FLOAT_SHARED_DIR overrides it for a worktree that lives elsewhere).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "tests/test_util.h"

namespace flt::test {
namespace {

std::string Shared() {
  if (const char* e = std::getenv("FLOAT_SHARED_DIR"); e && FileExists(std::string(e) + "/DESIGN.md")) return e;
  return SharedDir();
}

bool IsResponse(const std::string& v) {
  return v == "current_a" || v == "electrical_power_w" || v == "motor_electrical_speed_rpm" ||
         v == "motor_optical_speed_rpm" || v == "overall_efficiency_gf_w";
}

struct StandRun {
  std::string name;
  bool voltage = false, response = false;
  int findings = 0;
  double before = 0, after = 0, vspan = 0;
  std::string what;
};

StandRun DiagnoseExport(const std::string& path, TempDir& d) {
  StandRun r;
  r.name = std::filesystem::path(path).filename().string();
  auto res = RunTool("float-ident", "import rcbenchmark '" + path + "' -o " + d.file("b.csv"));
  EXPECT_EQ(res.status, 0) << res.out;
  res = RunTool("float-ident", "fit " + d.file("b.csv") + " -o " + d.file("m.json"));
  EXPECT_EQ(res.status, 0) << res.out;
  res = RunTool("float-ident", "diagnose " + d.file("m.json") + " " + d.file("b.csv") + " --json " + d.file("f.json") +
                                   " -o " + d.file("x.json"));
  EXPECT_EQ(res.status, 0) << res.out;
  const auto j = nlohmann::json::parse(ReadFile(d.file("f.json")));
  for (const auto& f : j["findings"]) {
    ++r.findings;
    bool v = false;
    for (const auto& name : f["variables"]) {
      v |= name == "voltage_v";
      r.response |= IsResponse(name.get<std::string>());
    }
    r.voltage |= v;
    r.what += " " + f["hypothesis"].get<std::string>();
    if (v && f.contains("flight_usable")) {
      EXPECT_TRUE(f["flight_usable"].get<bool>()) << r.name << ": voltage_v is vbat";
    }
  }
  const auto& fz = j["components"]["Fz"];
  r.before = fz["heldout_rmse_model_refit"];
  r.after = fz["heldout_rmse_extended"];
  // The voltage span of the run, from the log itself.
  const std::string log = ReadFile(d.file("b.csv"));
  double lo = 1e9, hi = -1e9;
  size_t pos = log.find("\nt,");
  const size_t vcol = 3;  // t,eta1,Fz,voltage_v,...
  for (pos = log.find('\n', pos + 1); pos != std::string::npos && pos + 1 < log.size(); pos = log.find('\n', pos + 1)) {
    size_t c = pos + 1;
    for (size_t k = 0; k < vcol; ++k) c = log.find(',', c) + 1;
    const double v = std::atof(log.c_str() + c);
    lo = std::min(lo, v), hi = std::max(hi, v);
  }
  r.vspan = hi - lo;
  // The extended model is a model file the runtime accepts, in vbat (the stand's voltage).
  const auto ext = nlohmann::json::parse(ReadFile(d.file("x.json")));
  std::vector<std::string> aux;
  for (const auto& a : ext["auxiliary"]) aux.push_back(a["name"]);
  if (r.voltage) {
    EXPECT_NE(std::find(aux.begin(), aux.end(), "vbat"), aux.end()) << r.name << ": the extension names the runtime channel";
    EXPECT_EQ(std::find(aux.begin(), aux.end(), "voltage_v"), aux.end()) << r.name;
  }
  return r;
}

std::vector<std::string> Exports(const std::string& shared, const std::string& suffix) {
  std::vector<std::string> out;
  const std::string dir = shared + "/realdata/rcbenchmark-1520";
  if (!std::filesystem::exists(dir)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.size() > suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0) out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(DiagnoseRealData, ThreeCellRunsNameTheVoltageNeverAResponse) {
  const std::string shared = Shared();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no RCbenchmark exports (set FLOAT_SHARED_DIR)";
  const auto files = Exports(shared, "_11.csv");
  if (files.empty()) GTEST_SKIP() << shared << "/realdata/rcbenchmark-1520 has no *_11.csv";
  TempDir d;
  int voltage = 0, response = 0;
  double log_ratio = 0;
  for (const auto& f : files) {
    const StandRun r = DiagnoseExport(f, d);
    voltage += r.voltage;
    response += r.response;
    log_ratio += std::log(r.before / r.after);
    std::printf("[realdata] %-10s voltage span %.2f V, held-out RMSE %.3f -> %.3f N:%s\n", r.name.c_str(), r.vspan,
                r.before, r.after, r.what.c_str());
  }
  const double factor = std::exp(log_ratio / files.size());
  std::printf("[realdata] 3S: voltage named in %d/%zu, response named in %d, held-out RMSE falls by %.2fx (geometric mean)\n",
              voltage, files.size(), response, factor);
  EXPECT_EQ(response, 0);
  EXPECT_GE(voltage * 16, 15 * static_cast<int>(files.size()));
  EXPECT_GT(factor, 1.5);
}

TEST(DiagnoseRealData, TwoCellRunsNeverNameAResponse) {
  const std::string shared = Shared();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no RCbenchmark exports (set FLOAT_SHARED_DIR)";
  const auto files = Exports(shared, "_7.csv");
  if (files.empty()) GTEST_SKIP() << shared << "/realdata/rcbenchmark-1520 has no *_7.csv";
  TempDir d;
  int voltage = 0, response = 0;
  for (const auto& f : files) {
    const StandRun r = DiagnoseExport(f, d);
    voltage += r.voltage;
    response += r.response;
    std::printf("[realdata] %-10s voltage span %.2f V, held-out RMSE %.3f -> %.3f N:%s\n", r.name.c_str(), r.vspan,
                r.before, r.after, r.what.empty() ? " no finding" : r.what.c_str());
  }
  std::printf("[realdata] 2S: voltage named in %d/%zu, response named in %d\n", voltage, files.size(), response);
  EXPECT_EQ(response, 0);
}

// The coaxial T-Motor pair (the rotors' speeds as throttles): each rotor's power is a response.
// The role test calls it one for Fz; per component it was a condition of Tz (a monotonic sweep,
// where time order explains it as well) and Tz blamed it. A role belongs to the channel.
TEST(DiagnoseRealData, CoaxialPairNeverNamesARotorsPower) {
  const std::string shared = Shared();
  if (shared.empty()) GTEST_SKIP() << "../shared is absent: no coaxial T-Motor data (set FLOAT_SHARED_DIR)";
  const std::string csv = shared + "/realdata/coaxial-tmotor28/tmotor28_coaxial_data.csv";
  if (!FileExists(csv)) GTEST_SKIP() << csv << " is absent";
  TempDir d;
  auto res = RunTool("float-ident", "import generic '" + csv + "' --map RPM_B=eta1 --map RPM=eta2 --map T_A+T_B=Fz " +
                                        "--map Q_B-Q_A=Tz --rpm-full 3500 -o " + d.file("b.csv"));
  ASSERT_EQ(res.status, 0) << res.out;
  res = RunTool("float-ident", "fit " + d.file("b.csv") + " -o " + d.file("m.json"));
  ASSERT_EQ(res.status, 0) << res.out;
  res = RunTool("float-ident", "diagnose " + d.file("m.json") + " " + d.file("b.csv") + " --json " + d.file("f.json"));
  ASSERT_EQ(res.status, 0) << res.out;
  const auto j = nlohmann::json::parse(ReadFile(d.file("f.json")));
  for (const auto& f : j["findings"])
    for (const auto& name : f["variables"])
      EXPECT_TRUE(name != "p_a_w" && name != "p_b_w") << "a rotor's power named as a cause: " << f.dump();
  for (const char* comp : {"Fz", "Tz"})
    for (const auto& rc : j["components"][comp]["roles"])
      if (rc["name"] == "p_a_w" || rc["name"] == "p_b_w") {
        EXPECT_EQ(rc["role"], "response") << comp << ": " << rc.dump();
      }
}

}  // namespace
}  // namespace flt::test
