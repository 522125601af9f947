#pragma once
// The identified 6-DoF wrench model w(u), composed from the fitted parts (DESIGN.md):
//   Fx = Fx_upper(eta, theta1) + Fx_lower(eta, theta2)
//   Fy = Fx_upper(eta, delta1) + Fx_lower(eta, delta2)        (vehicle symmetry)
//   Fz, Tz fitted directly
//   Tx = -(z_upper*Fy_upper + z_lower*Fy_lower),  Ty = z_upper*Fx_upper + z_lower*Fx_lower
// Configure() may allocate; Wrench()/WrenchJacobian() never allocate and never throw.
// u = [eta1, eta2, theta1, theta2, delta1, delta2], throttle as a fraction, deflections in deg.
// If the model uses auxiliary variables (an extended model), their current values must be
// supplied with every evaluation; evaluation without them is refused with a status.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "runtime/model/model_file.h"
#include "runtime/model/polynomial.h"

namespace flt {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

enum class EvalStatus { kOk = 0, kMissingAuxiliary, kNotConfigured };

class WrenchModel {
 public:
  // Requires components Fz, Tz, Fx_upper, Fx_lower; checks that each uses only the inputs the
  // composition allows (Fx_upper: eta1, eta2, theta1; Fx_lower: eta1, eta2, theta2).
  bool Configure(const ModelFile& model, std::string* error);

  int num_auxiliary() const { return num_aux_; }
  const std::vector<std::string>& auxiliary_names() const { return aux_names_; }
  double z_upper() const { return z_upper_; }
  double z_lower() const { return z_lower_; }
  const Polynomial& fz() const { return fz_; }
  const Polynomial& tz() const { return tz_; }
  const Polynomial& fx_upper() const { return fxu_; }
  const Polynomial& fx_lower() const { return fxl_; }

  // w(u). `aux` holds num_auxiliary() values in auxiliary_names() order (may be null when 0).
  template <class T>
  EvalStatus Wrench(const T* u, const double* aux, T* w) const {
    if (!configured_) return EvalStatus::kNotConfigured;
    if (num_aux_ > 0 && aux == nullptr) return EvalStatus::kMissingAuxiliary;
    T x[kMaxVars];
    for (int i = 0; i < kMaxVars; ++i) x[i] = T(0);
    for (int i = 0; i < kNumInputs; ++i) x[i] = u[i];
    for (int i = 0; i < num_aux_; ++i) x[kNumInputs + i] = T(aux[i]);
    const T fxu = fxu_.Eval(x), fxl = fxl_.Eval(x);
    x[kTheta1] = u[kDelta1];
    x[kTheta2] = u[kDelta2];
    const T fyu = fxu_.Eval(x), fyl = fxl_.Eval(x);
    x[kTheta1] = u[kTheta1];
    x[kTheta2] = u[kTheta2];
    w[0] = fxu + fxl;
    w[1] = fyu + fyl;
    w[2] = fz_.Eval(x);
    w[3] = -(T(z_upper_) * fyu + T(z_lower_) * fyl);
    w[4] = T(z_upper_) * fxu + T(z_lower_) * fxl;
    w[5] = tz_.Eval(x);
    return EvalStatus::kOk;
  }

  // w(u) and J = dw/du in one pass (analytic).
  EvalStatus WrenchJacobian(const Vec6& u, const double* aux, Vec6* w, Mat6* J) const;

 private:
  bool configured_ = false;
  Polynomial fz_, tz_, fxu_, fxl_;
  double z_upper_ = 0, z_lower_ = 0;
  int num_aux_ = 0;
  std::vector<std::string> aux_names_;
};

}  // namespace flt
