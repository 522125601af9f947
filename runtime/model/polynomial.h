#pragma once
// Sparse polynomials over a fixed, small set of variables, evaluated without allocation.
//
// A monomial is "1" or factors "name" / "name^k" joined by '*' (DESIGN.md, "Model file").
// Variables are indexed: the six actuator inputs first (kInputNames), then any auxiliary
// channels a model uses. A polynomial may be declared odd in one variable v: it is then
// evaluated as sign(x_v) * P(x with |x_v|), which is how a surface force model honours
// F(-d) = -F(d) (every term must then contain v, so P(0) = 0 and the result is continuous with
// a continuous gradient). TermValue below is that rule for one term; the fit builds its design
// matrix from it, so data of both signs of d are fitted as the runtime evaluates them.
//
// Evaluation is templated on the scalar type so that tests can differentiate it with
// ceres::Jet; the analytic gradient is computed in the same pass as the value.
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace flt {

inline constexpr int kNumInputs = 6;
inline constexpr int kMaxVars = 16;    // inputs + auxiliary channels
inline constexpr int kMaxFactors = 4;  // distinct variables in one term
inline constexpr int kMaxTerms = 48;
inline constexpr int kMaxPower = 6;
inline constexpr std::array<const char*, kNumInputs> kInputNames = {"eta1",   "eta2",   "theta1",
                                                                     "theta2", "delta1", "delta2"};
enum InputIndex { kEta1 = 0, kEta2, kTheta1, kTheta2, kDelta1, kDelta2 };

struct Monomial {
  uint8_t num_factors = 0;
  std::array<uint8_t, kMaxFactors> var{};
  std::array<uint8_t, kMaxFactors> pow{};

  int degree() const;
  int power_of(int v) const;  // 0 when v does not appear
  bool operator==(const Monomial& o) const;
  bool operator<(const Monomial& o) const;  // by degree, then lexicographic on (var, pow)
};

// Parses a monomial; `index_of` maps a variable name to its index or -1. Repeated factors
// are merged (x*x == x^2). Returns false with a message on error.
bool ParseMonomial(std::string_view text, const std::function<int(std::string_view)>& index_of,
                   Monomial* out, std::string* error);
std::string FormatMonomial(const Monomial& m, const std::vector<std::string>& names);
Monomial MakeMonomial(std::initializer_list<std::pair<int, int>> var_pow);

// The one definition of a term's value in a component odd in variable `odd_var` (-1: none):
//   sign(x_odd) * prod_i y_i^p_i,  y_i = |x_i| for the odd variable, x_i otherwise,
// so an even power of the odd variable (theta2^2) is the odd function sign(theta2)*theta2^2.
// The fit's design matrix, its CV and pruning, the linear baseline, the report, diagnose and
// Polynomial::Eval all evaluate terms through these; sign(0) is +1 (every term of an odd
// component contains the odd variable, so the value at 0 is 0 either way).
template <class T>
T OddSign(T x_odd) {
  return x_odd < T(0) ? T(-1) : T(1);
}
// One factor x^pow of a term; `is_odd_var`: x is the odd variable and enters as |x|.
template <class T>
T FactorValue(T x, int pow, bool is_odd_var) {
  using std::abs;
  const T b = is_odd_var ? T(abs(x)) : x;
  T v = T(1);
  for (int e = 0; e < pow; ++e) v = v * b;
  return v;
}
// Value of monomial m (coefficient 1) at x[0..kMaxVars) in a component odd in odd_var.
template <class T>
T TermValue(const Monomial& m, const T* x, int odd_var) {
  T v = T(1);
  for (int i = 0; i < m.num_factors; ++i) v = v * FactorValue(x[m.var[i]], m.pow[i], m.var[i] == odd_var);
  return odd_var >= 0 ? OddSign(x[odd_var]) * v : v;
}

struct Polynomial {
  std::array<Monomial, kMaxTerms> monomial{};
  std::array<double, kMaxTerms> coef{};
  int num_terms = 0;
  int odd_var = -1;  // -1: no symmetry imposed

  bool Add(const Monomial& m, double c);  // false when full
  bool Uses(int v) const;

  template <class T>
  T Eval(const T* x) const {
    return EvalImpl<T, false>(x, nullptr);
  }
  // Value and gradient; grad[0..kMaxVars) is overwritten.
  template <class T>
  T EvalGrad(const T* x, T* grad) const {
    return EvalImpl<T, true>(x, grad);
  }

 private:
  template <class T, bool kGrad>
  T EvalImpl(const T* x_in, T* grad) const {
    using std::abs;
    std::array<T, kMaxVars> x;
    for (int i = 0; i < kMaxVars; ++i) x[i] = x_in[i];
    // The value is TermValue's (sign(x_odd) * P(|x_odd|)), computed with the gradient in one pass.
    T sign = T(1);
    if (odd_var >= 0) {
      sign = OddSign(x[odd_var]);
      x[odd_var] = abs(x[odd_var]);
    }
    if constexpr (kGrad)
      for (int i = 0; i < kMaxVars; ++i) grad[i] = T(0);
    T value = T(0);
    for (int k = 0; k < num_terms; ++k) {
      const Monomial& m = monomial[k];
      std::array<T, kMaxFactors> f;
      std::array<T, kMaxFactors> df;  // d f_i / d x_{var_i}
      T prod = T(coef[k]);
      for (int i = 0; i < m.num_factors; ++i) {
        const T xi = x[m.var[i]];
        T p = xi;
        T pm1 = T(1);
        for (int e = 1; e < m.pow[i]; ++e) {
          pm1 = p;
          p = p * xi;
        }
        f[i] = p;
        df[i] = T(double(m.pow[i])) * pm1;
        prod = prod * p;
      }
      value = value + prod;
      if constexpr (kGrad) {
        for (int i = 0; i < m.num_factors; ++i) {
          T g = T(coef[k]) * df[i];
          for (int j = 0; j < m.num_factors; ++j)
            if (j != i) g = g * f[j];
          grad[m.var[i]] = grad[m.var[i]] + g;
        }
      }
    }
    if (odd_var >= 0) {
      value = sign * value;
      if constexpr (kGrad)
        for (int i = 0; i < kMaxVars; ++i)
          if (i != odd_var) grad[i] = sign * grad[i];
      // d/dx [s P(|x|)] = s * P'(|x|) * s = P'(|x|): the odd variable's entry is unchanged.
    }
    return value;
  }
};

}  // namespace flt
