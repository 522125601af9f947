#pragma once
// The paper's experiments (Section VII) as simulator scenarios: a reference trajectory, the
// world (payload, tether, table, drawer, mismatch), the evaluation window, a failure
// criterion, scenario-specific metrics, and the paper's own numbers for the table.
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "runtime/control/geometric.h"
#include "runtime/loop/reference.h"
#include "sim/flight/truth_plant.h"

namespace flt::sim {

// What a scenario's metric function sees: one entry per control step (truth, not estimate).
struct FlightTrace {
  std::vector<double> t;
  std::vector<Vec3> p, p_ref;
  std::vector<Mat3> R, R_ref;
  std::vector<double> aux_tether, aux_drawer, h_lower;
};

struct PaperRow {
  std::string status;                      // "success" / "failure" / "" (not reported)
  std::map<std::string, double> metrics;   // by our metric names
};

struct ScenarioOptions {
  bool short_run = false;       // a shortened variant for tests (same physics, less time)
  double pitch_deg = 12.0;      // pitch-transition amplitude (paper: 20; see the note)
  double tether_attach_z = -0.02;  // m, body z of the tether hook point
};

struct Scenario {
  std::string name, summary;
  double duration_s = 10, eval_start_s = 0, eval_end_s = 1e9;
  Vec3 start = Vec3(0, 0, 1);
  double start_yaw = 0;
  std::function<void(double t, ControlReference* r)> reference;
  std::function<void(PlantParams* p)> plant;          // world changes to the default plant
  std::function<void(TruthPlant* plant)> attach;      // tether, drawer
  // Failure: position error beyond fail_pos_m or tilt beyond fail_tilt_deg after fail_after_s.
  double fail_pos_m = 0.5, fail_tilt_deg = 35.0, fail_after_s = 0;
  std::string failure_criterion;  // in words, for the table and JSON
  // Scenario-specific metrics over the trace (added to the generic ones).
  std::function<void(const FlightTrace& tr, std::map<std::string, double>* m)> metrics;
  std::vector<std::string> table_metrics;  // columns of `float-sim table`
  std::map<std::string, PaperRow> paper;   // by controller name
  std::string note;                         // where and why the simulation differs
};

// The paper's scenarios (what float-sim table flies).
std::vector<std::string> ScenarioNames();
// Scenarios for any airframe: "hover", "circle" (MakeScenario knows both kinds).
std::vector<std::string> AirframeScenarioNames();
bool MakeScenario(const std::string& name, const ScenarioOptions& opt, Scenario* out,
                  std::string* error);

// A trajectory (float-runtime --reference traj.csv, runtime/loop/reference.h) as a scenario named
// `name`: flown from its first sample (at rest there), as long as it lasts, evaluated after its
// first second; no world change. False where it lasts under 2 s.
bool TrajectoryScenario(const TrajectoryReference& traj, const std::string& name, Scenario* out, std::string* error);

// Smooth 0 -> 1 over [0, 1] (C2 quintic), with derivatives.
double SmoothStep(double s, double* ds = nullptr, double* dds = nullptr);

}  // namespace flt::sim
