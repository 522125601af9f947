#pragma once
// The differential split of the lateral rig (paper, Section V-C): with the lower surface
// unchanged and the upper deflection reversed, F+ and F- give
//   F_upper(|d|) = (F+ - F-)/2,   F_lower = (F+ + F-)/2,
// which is exact when the upper surface force is odd in its deflection. Rows pair when their
// commands match except for theta1 -> -theta1 (within a tolerance); the nearest partner in
// measurement order is taken. Rows with theta1 = 0 measure the lower force directly (if the
// upper force is odd, F_upper(0) = 0): they, and pairs sharing a lower setting at different
// |d|, check the oddness assumption; the check is reported, not silently trusted. The lower
// force is fitted odd in theta2 too: settings that repeat a lower deflection with the other
// sign at the same throttles check that (LowerSymmetry). Rows pair by the signed theta2, so
// negative lower deflections pair like positive ones.
#include <string>
#include <vector>

#include "runtime/io/csv_table.h"

namespace flt {

struct SplitPair {
  int row_plus = -1, row_minus = -1;  // row indices into the log
  double eta1 = 0, eta2 = 0, theta1 = 0, theta2 = 0;  // theta1 = |d|
  double upper = 0, lower = 0;        // N
  std::vector<double> aux;            // mean of the two rows, per auxiliary channel
};

// The lower surface's odd symmetry, measured where the log has one lower setting with both
// signs of theta2 at the same throttles: F_lower(-theta2) against -F_lower(theta2), each the
// mean of that setting's lower-force estimates (pairs and the theta1 = 0 row).
struct LowerSymmetry {
  double eta1 = 0, eta2 = 0, theta2 = 0;   // theta2 = |theta2| > 0
  double lower_plus = 0, lower_minus = 0;  // N, mean F_lower at +theta2 and at -theta2
  int n_plus = 0, n_minus = 0;             // estimates behind each mean
  double deviation() const { return lower_minus + lower_plus; }  // F(-t) - (-F(t)), N
};

struct SplitResult {
  std::vector<SplitPair> pairs;
  std::vector<int> unpaired_rows;     // rows with Fx and theta1 != 0 and no partner
  std::vector<int> zero_rows;         // rows with Fx and theta1 == 0
  std::vector<std::string> aux_names;
  // Oddness check: deviation of lower-force estimates from the others of the same lower
  // setting (other pairs and the theta1 = 0 row). rms and max in N; n_checks compared values.
  int n_checks = 0;
  double odd_rms = 0, odd_max = 0;
  // Lower symmetry check (empty when no |theta2| is measured with both signs): rms and max of
  // the deviations, N. Noise alone gives sigma * sqrt(1/n_plus + 1/n_minus) each, sigma the
  // spread of one lower-force estimate (odd_rms above); sym_noise is that rms over the settings.
  std::vector<LowerSymmetry> symmetry;
  double sym_rms = 0, sym_max = 0, sym_noise = 0;
};

// `column` is the measured lateral force column ("Fx"); `tol` the command-match tolerance.
bool SplitLateral(const CsvTable& log, const std::string& column, double tol, SplitResult* out, std::string* error);

}  // namespace flt
