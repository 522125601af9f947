#pragma once
// The paper's linear baseline allocator (LCA): the closed-form inverse of the linear model of
// ident/fit/linear_baseline.h, whose coefficients the model file carries under
// "linear_baseline" (fitted on the same bench data as the nonlinear model).
//   1. eta from (Fz, Tz): the 2x2 linear system Fz = fz0 + fz1*eta1 + fz2*eta2,
//      Tz = tz0 + tz1*eta1 + tz2*eta2; clipped to its bounds;
//   2. surface gains at those throttles, g_u = cu0 + cu1*eta1 + cu2*eta2, g_l likewise; then
//      Fx = g_u*theta1 + g_l*theta2, Ty = z_u*g_u*theta1 + z_l*g_l*theta2 (a 2x2 system), and
//      Fy = g_u*delta1 + g_l*delta2, -Tx = z_u*g_u*delta1 + z_l*g_l*delta2; clipped to bounds.
// An actuator whose bounds are equal (a fault) keeps that value; the others solve their
// equations as above (the linear model has no way to re-distribute, which is the baseline).
// Parse() may allocate; Solve() never allocates and never throws.
#include <string>

#include "runtime/model/model_file.h"
#include "runtime/model/wrench_model.h"

namespace flt {

class LinearBaseline {
 public:
  // Reads model.extra["linear_baseline"]; fails with a message when it is missing or malformed.
  bool Parse(const ModelFile& model, std::string* error);
  bool ok() const { return ok_; }

  // Closed-form u for wrench command w within [lo, hi] (per actuator); out-of-range values
  // are clipped per actuator (the baseline).
  void Solve(const Vec6& w, const Vec6& lo, const Vec6& hi, Vec6* u) const noexcept;
  // The linear model's own prediction w_lin(u) (for tests and reports).
  Vec6 Wrench(const Vec6& u) const noexcept;

 private:
  bool ok_ = false;
  double fz_[3] = {}, tz_[3] = {}, cu_[3] = {}, cl_[3] = {};  // [1, eta1, eta2] coefficients
  double z_upper_ = 0, z_lower_ = 0;
};

}  // namespace flt
