#pragma once
// The attainable wrench of a model: w(u) evaluated on a grid over the input box the model was
// fitted on (each input's range seen in the data; outside it the model extrapolates), so a
// user sees what the vehicle can do.
//   - per Fz bin: the largest +Fx, -Fx, +Fy, -Fy and |(Fx, Fy)| reached, and the range of each
//     torque Tx, Ty, Tz
//   - at a given thrust (hover by default, the paper's 18.1 N): the reachable (Fx, Fy) region
//     as the largest radius per direction, and the same figures as a table
// Auxiliary variables of an extended model are held at the middle of their seen range.
// The grid is exhaustive (levels^inputs points), so extremes are those of the grid: with 9
// levels the deflection step is about 11 deg.
#include <array>
#include <string>
#include <vector>

#include "runtime/model/model_file.h"

namespace flt::report {

struct EnvelopeOptions {
  int levels = 9;  // grid points per input
  int fz_bins = 30;
  double hover_fz_n = 18.1;  // thrust at which the lateral region is shown, N
  double hover_band_n = 0.75;
  int directions = 72;  // angular bins of the (Fx, Fy) region
};

struct WrenchEnvelope {
  std::vector<std::string> box_names;      // inputs swept
  std::vector<std::array<double, 2>> box;  // their ranges
  std::vector<std::string> held;           // "vbat = 15.5 V" for held auxiliaries
  long evaluations = 0;
  std::array<double, 6> min{}, max{};  // over the whole grid, per wrench component
  // Per Fz bin (bins with no sample hold NaN).
  std::vector<double> fz;  // bin centres, N
  std::vector<double> fx_max, fx_min, fy_max, fy_min, lat_max;
  std::array<std::vector<double>, 3> t_min, t_max;  // Tx, Ty, Tz
  // At hover.
  int hover_count = 0;
  std::vector<double> dir_deg, dir_radius;  // largest |F_lat| per direction, N
  std::array<double, 6> hover_min{}, hover_max{};
  double hover_lat_max = 0;
  // Pure force along body x with the roll and pitch torques balanced (delta = 0, theta2 solved
  // for Ty = 0 given eta and theta1): what the vehicle can push without tilting. Per Fz bin,
  // and the largest at hover. By the model's symmetry the same holds along y. Tz is not
  // constrained (the rotors trim it).
  std::vector<double> bal_fx_max, bal_fx_min;
  double hover_bal_fx_max = 0, hover_bal_fx_min = 0;
  int balanced_points = 0;
};

bool ComputeEnvelope(const ModelFile& model, const EnvelopeOptions& opt, WrenchEnvelope* out, std::string* error);

}  // namespace flt::report
