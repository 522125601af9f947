#pragma once
// The identified wrench model flattened for the fast solver's inner loop: the six parts
// (Fz, Tz, Fx_upper at theta1, Fx_lower at theta2, and the same two at delta1, delta2 for the
// y axis): the quadratic part of each as a dense quadratic form over the actuator vector, the
// rest (higher powers, auxiliary channels) as a term list evaluated from tables of powers, so
// that w(u), the Jacobian J = dw/du and, on request, S = sum_k e_k d2w_k/du2 come out of one
// pass.
// Same values as WrenchModel (tests check it); odd symmetry sign(x_v) P(|x_v|) honoured.
// Build() may allocate; Eval() never allocates and never throws.
#include <array>
#include <cstdint>
#include <string>

#include "runtime/model/wrench_model.h"

namespace flt {

class CompiledWrench {
 public:
  bool Build(const WrenchModel& model, std::string* error);
  int num_auxiliary() const { return num_aux_; }
  // `aux`: num_auxiliary() values (may be null when 0). S is computed when e and S are non-null.
  bool Eval(const Vec6& u, const double* aux, Vec6* w, Mat6* J, const Vec6* e, Mat6* S) const noexcept;
  // S alone (the same S as Eval's); without higher-order or auxiliary terms only the signs of
  // the odd variables and e enter, so this costs a fraction of Eval.
  bool Hessian(const Vec6& u, const double* aux, const Vec6& e, Mat6* S) const noexcept;

 private:
  struct Term {
    double coef = 0;
    uint8_t nf = 0;
    std::array<uint8_t, kMaxFactors> var{}, pow{};
    std::array<uint8_t, kMaxFactors> row{};  // power-table row: var, or kMaxVars + var for |x_var|
  };
  struct Part {
    // Terms of degree <= 2 in the six inputs, as c0 + b'y + y'Qy/2 with y = u except
    // y_odd = |u_odd|: dense and branch-free. The rest (higher powers, auxiliary channels)
    // are in terms_[first, first + count).
    double c0 = 0;
    Vec6 b = Vec6::Zero();
    Mat6 Q = Mat6::Zero();
    int first = 0, count = 0;
    int odd = -1;  // variable index the part is odd in, or -1
    int nout = 0;
    std::array<int, 2> out{};
    std::array<double, 2> out_coef{};
  };
  // S += lam * (second derivatives of the part's dense quadratic form), s = sign of its odd
  // variable (1 when none).
  static void AddDenseHessian(const Part& part, double lam, double s, Mat6* S);
  static constexpr int kMaxAllTerms = 6 * kMaxTerms;
  std::array<Term, kMaxAllTerms> terms_{};
  std::array<Part, 6> parts_{};
  int num_aux_ = 0;
  int num_general_ = 0;  // entries of terms_ in use
  int max_pow_ = 1;
  bool built_ = false;
};

}  // namespace flt
