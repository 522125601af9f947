#pragma once
// Sweep plans for the static force bench (paper, Section V-C): which setpoints to measure and
// in which order.
//
// Envelope (paper defaults): throttle 40..60 % on both rotors, deflection magnitude 0..45 deg.
// Vertical rig (Fz, Tz): a full factorial grid over the six inputs (levels per input, signed
//   deflections -max..max), each point once, in random order.
// Lateral rig (Fx): "settings" (eta1, eta2, theta2; delta = 0) from a grid with theta2 in
//   -max..max (levels symmetric about 0, so every |theta2| is measured with both signs at the
//   same throttles: the lower surface's odd symmetry is checked, not assumed); per setting one theta1 = 0 row and, for every |theta1| level, the reversed pair
//   (+d, -d) measured back to back (random which sign first), so that the differential split
//   (ident/split.h) pairs every row. Settings are randomised and the rows of a setting are
//   kept together (the lower surface moves once per setting).
// Centre points (drift, hysteresis, noise floor): the envelope centre is measured at the start,
//   at the end and after every `centre_every` setpoints (lateral: a centre pair between
//   settings), so drift is visible and the repeat spread measures the noise floor.
// Budget designs (--budget N): N rows chosen from the full grid for the fitted basis
//   (SecondOrderBasis of ident/fit/component_fit.h): D-optimal or A-optimal (exchange
//   algorithm, see doptimal.h), or a random subset for comparison. Vertical: the Fz/Tz basis in all six
//   inputs. Lateral: pairs are the unit; the criterion sums the log-determinants of the
//   Fx_upper (eta1, eta2, |theta1|, odd) and Fx_lower (eta1, eta2, theta2, odd) information.
// Every design reports the expected coefficient variance, var(c_k) / sigma^2 =
// diag((X^T X)^-1) with inputs scaled to [-1, 1] by their envelope bound, next to the full grid's.
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/io/csv_table.h"

namespace flt {

enum class Rig { kVertical, kLateral };
enum class DesignKind { kFull, kDOptimal, kAOptimal, kRandom };

struct PlanOptions {
  Rig rig = Rig::kVertical;
  double eta_min = 0.40, eta_max = 0.60;
  double deflection_max_deg = 45.0;
  int eta_levels = 3;         // grid levels per throttle
  int deflection_levels = 3;  // vertical: per signed deflection (odd: includes 0)
  int lateral_theta2_levels = 7;   // lateral: lower deflection levels in -max..max (both signs)
  int lateral_theta1_levels = 3;   // lateral: |theta1| levels in (0, max]
  int centre_every = 25;      // setpoints between centre points (0: none)
  DesignKind design = DesignKind::kFull;
  int budget = 0;             // rows of a budget design (excluding centre points)
  uint64_t seed = 1;
};

struct PlanPoint {
  double u[6] = {0, 0, 0, 0, 0, 0};  // eta1 eta2 theta1 theta2 delta1 delta2
  bool centre = false;
  int pair = -1;     // lateral: id shared by the two rows of a reversed pair
  int setting = -1;  // lateral: id of the (eta1, eta2, theta2) setting
};

struct VarianceSummary {
  std::string label;
  int rows = 0;                // design rows used (centre points excluded)
  std::vector<double> var;     // var(c_k) / sigma^2 per basis term (scaled units)
  double mean_var = 0, max_var = 0;
  double log_det = 0;          // log det of the information matrix (sum over blocks)
};

struct Plan {
  Rig rig = Rig::kVertical;
  std::vector<PlanPoint> points;  // in measurement order
  std::vector<std::string> basis;  // monomials the variance refers to (lateral: "upper:"/"lower:")
  std::vector<VarianceSummary> variance;  // this design first, then the full grid (and random)
  std::vector<std::string> notes;
};

bool MakePlan(const PlanOptions& opt, Plan* plan, std::string* error);

// The plan as a CSV: step, the six inputs, centre (0/1), pair, setting (-1: none); comments
// carry the rig, the options and the variance report.
std::string FormatPlanCsv(const Plan& plan, const PlanOptions& opt);
// Reads a plan CSV (as written by FormatPlanCsv; extra columns ignored).
bool ParsePlanCsv(std::string_view text, const std::string& source, Plan* plan, std::string* error);

// The variance report as text lines.
std::vector<std::string> FormatVarianceReport(const Plan& plan);

const char* RigName(Rig r);

}  // namespace flt
