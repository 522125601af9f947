#include "runtime/alloc/compiled_wrench.h"

#include <algorithm>
#include <cmath>

namespace flt {

bool CompiledWrench::Build(const WrenchModel& model, std::string* error) {
  built_ = false;
  const double zu = model.z_upper(), zl = model.z_lower();
  struct Src {
    const Polynomial* poly;
    bool y_axis;  // theta slots carry delta
    int nout;
    int out[2];
    double oc[2];
  } src[6] = {
      {&model.fz(), false, 1, {2, 0}, {1, 0}},
      {&model.tz(), false, 1, {5, 0}, {1, 0}},
      {&model.fx_upper(), false, 2, {0, 4}, {1, zu}},
      {&model.fx_lower(), false, 2, {0, 4}, {1, zl}},
      {&model.fx_upper(), true, 2, {1, 3}, {1, -zu}},
      {&model.fx_lower(), true, 2, {1, 3}, {1, -zl}},
  };
  auto map = [](int v, bool y) { return !y ? v : v == kTheta1 ? kDelta1 : v == kTheta2 ? kDelta2 : v; };
  int n = 0;
  for (int p = 0; p < 6; ++p) {
    const Polynomial& poly = *src[p].poly;
    Part& part = parts_[p];
    part = Part{};
    part.first = n;
    part.odd = poly.odd_var < 0 ? -1 : map(poly.odd_var, src[p].y_axis);
    part.nout = src[p].nout;
    for (int k = 0; k < 2; ++k) part.out[k] = src[p].out[k], part.out_coef[k] = src[p].oc[k];
    for (int k = 0; k < poly.num_terms; ++k) {
      const Monomial& m = poly.monomial[k];
      const double c = poly.coef[k];
      int degree = 0;
      bool inputs_only = true;
      for (int i = 0; i < m.num_factors; ++i) {
        degree += m.pow[i];
        inputs_only = inputs_only && m.var[i] < kNumInputs;
      }
      if (inputs_only && degree <= 2) {
        const int a = m.num_factors > 0 ? map(m.var[0], src[p].y_axis) : 0;
        if (degree == 0) {
          part.c0 += c;
        } else if (degree == 1) {
          part.b[a] += c;
        } else if (m.num_factors == 1) {
          part.Q(a, a) += 2 * c;
        } else {
          const int b = map(m.var[1], src[p].y_axis);
          part.Q(a, b) += c;
          part.Q(b, a) += c;
        }
        continue;
      }
      if (n >= kMaxAllTerms) {
        *error = "wrench model has too many terms";
        return false;
      }
      ++part.count;
      Term& t = terms_[n++];
      t.coef = c;
      t.nf = m.num_factors;
      for (int i = 0; i < m.num_factors; ++i) {
        if (m.pow[i] > kMaxPower) {
          *error = "a monomial power exceeds " + std::to_string(kMaxPower);
          return false;
        }
        t.var[i] = static_cast<uint8_t>(map(m.var[i], src[p].y_axis));
        t.pow[i] = m.pow[i];
        t.row[i] = static_cast<uint8_t>(t.var[i] == part.odd ? kMaxVars + t.var[i] : t.var[i]);
        max_pow_ = std::max<int>(max_pow_, m.pow[i]);
      }
    }
  }
  num_aux_ = model.num_auxiliary();
  num_general_ = n;
  built_ = true;
  return true;
}

void CompiledWrench::AddDenseHessian(const Part& part, double lam, double s, Mat6* S) {
  // s * lam * Q, except that entries mixing the odd variable with another take lam (s * s = 1).
  *S += (lam * s) * part.Q;
  if (s > 0 || part.odd < 0 || part.odd >= kNumInputs) return;
  for (int b = 0; b < kNumInputs; ++b) {
    if (b == part.odd) continue;
    const double v = 2 * lam * part.Q(part.odd, b);
    (*S)(part.odd, b) += v;
    (*S)(b, part.odd) += v;
  }
}

bool CompiledWrench::Hessian(const Vec6& u, const double* aux, const Vec6& e, Mat6* S) const noexcept {
  if (num_general_ > 0) {
    Vec6 w;
    Mat6 J;
    return Eval(u, aux, &w, &J, &e, S);
  }
  if (!built_) return false;
  S->setZero();
  for (const Part& part : parts_) {
    double lam = 0;
    for (int o = 0; o < part.nout; ++o) lam += e[part.out[o]] * part.out_coef[o];
    const bool negative = part.odd >= 0 && part.odd < kNumInputs && u[part.odd] < 0;
    AddDenseHessian(part, lam, negative ? -1.0 : 1.0, S);
  }
  return true;
}

bool CompiledWrench::Eval(const Vec6& u, const double* aux, Vec6* w, Mat6* J, const Vec6* e, Mat6* S) const noexcept {
  if (!built_ || (num_aux_ > 0 && aux == nullptr)) return false;
  // T[v][k] = x_v^k and T[kMaxVars + v][k] = |x_v|^k; column 0 is 1, and T[.][-1] reads as 0
  // through the offset (so p * x^(p-1) and p(p-1) x^(p-2) need no branch).
  constexpr int kOff = 2;
  double T[2 * kMaxVars][kMaxPower + 1 + kOff];
  double sgn[kMaxVars];
  for (int v = 0; v < kNumInputs; ++v) sgn[v] = u[v] < 0 ? -1.0 : 1.0;
  const int nv = num_general_ > 0 ? kNumInputs + num_aux_ : 0;  // tables only for the term list
  for (int v = 0; v < nv; ++v) {
    const double x = v < kNumInputs ? u[v] : aux[v - kNumInputs];
    const double a = std::abs(x);
    sgn[v] = x < 0 ? -1.0 : 1.0;
    double* t = T[v];
    double* ta = T[kMaxVars + v];
    t[0] = t[1] = ta[0] = ta[1] = 0;
    t[kOff] = ta[kOff] = 1;
    for (int k = 1; k <= max_pow_; ++k) t[kOff + k] = t[kOff + k - 1] * x, ta[kOff + k] = ta[kOff + k - 1] * a;
  }
  const bool hess = e != nullptr && S != nullptr;
  w->setZero();
  J->setZero();
  if (hess) S->setZero();
  for (const Part& part : parts_) {
    const double s = part.odd >= 0 ? sgn[part.odd] : 1.0;
    double g[kMaxVars] = {};
    // Second derivatives go straight into S, weighted by lam = sum_o e_out * out_coef and by
    // the odd symmetry: s * P_ab, except s * s = 1 when exactly one of a, b is the odd variable.
    double lam = 0;
    if (hess)
      for (int o = 0; o < part.nout; ++o) lam += (*e)[part.out[o]] * part.out_coef[o];
    const bool do_h = hess && lam != 0;
    const double lam_s = lam * s;
    // Dense quadratic part.
    Vec6 y = u;
    if (part.odd >= 0 && part.odd < kNumInputs) y[part.odd] = std::abs(y[part.odd]);
    const Vec6 qy = part.Q * y;
    double val = part.c0 + part.b.dot(y) + 0.5 * y.dot(qy);
    const Vec6 gy = part.b + qy;
    if (do_h) AddDenseHessian(part, lam, s, S);
    auto addh = [&](int a, int b, double v) {
      if (a >= kNumInputs || b >= kNumInputs) return;
      v *= (a == part.odd) != (b == part.odd) ? lam : lam_s;
      (*S)(a, b) += v;
      if (a != b) (*S)(b, a) += v;
    };
    for (int k = part.first; k < part.first + part.count; ++k) {
      const Term& t = terms_[k];
      const double c = t.coef;
      if (t.nf == 0) {
        val += c;
      } else if (t.nf == 1) {
        const double* r = T[t.row[0]] + kOff;
        const int p = t.pow[0];
        val += c * r[p];
        g[t.var[0]] += c * p * r[p - 1];
        if (do_h) addh(t.var[0], t.var[0], c * p * (p - 1) * r[p - 2]);
      } else if (t.nf == 2) {
        const double* r0 = T[t.row[0]] + kOff;
        const double* r1 = T[t.row[1]] + kOff;
        const int p0 = t.pow[0], p1 = t.pow[1];
        const double f0 = r0[p0], f1 = r1[p1], d0 = p0 * r0[p0 - 1], d1 = p1 * r1[p1 - 1];
        val += c * f0 * f1;
        g[t.var[0]] += c * d0 * f1;
        g[t.var[1]] += c * f0 * d1;
        if (do_h) {
          addh(t.var[0], t.var[0], c * p0 * (p0 - 1) * r0[p0 - 2] * f1);
          addh(t.var[1], t.var[1], c * f0 * p1 * (p1 - 1) * r1[p1 - 2]);
          addh(t.var[0], t.var[1], c * d0 * d1);
        }
      } else {
        double f[kMaxFactors], d[kMaxFactors], dd[kMaxFactors];
        double prod = c;
        for (int i = 0; i < t.nf; ++i) {
          const double* r = T[t.row[i]] + kOff;
          const int p = t.pow[i];
          f[i] = r[p];
          d[i] = p * r[p - 1];
          dd[i] = p * (p - 1) * r[p - 2];
          prod *= f[i];
        }
        val += prod;
        for (int i = 0; i < t.nf; ++i) {
          double gi = c * d[i];
          for (int j = 0; j < t.nf; ++j)
            if (j != i) gi *= f[j];
          g[t.var[i]] += gi;
          if (!do_h) continue;
          for (int j = i; j < t.nf; ++j) {
            double h = c * (i == j ? dd[i] : d[i] * d[j]);
            for (int q = 0; q < t.nf; ++q)
              if (q != i && q != j) h *= f[q];
            addh(t.var[i], t.var[j], h);
          }
        }
      }
    }
    // Odd part: value s*P, gradient s*P_i except P_v (the odd variable's own).
    val *= s;
    for (int v = 0; v < kNumInputs; ++v) {
      g[v] += gy[v];
      if (v != part.odd) g[v] *= s;
    }
    for (int o = 0; o < part.nout; ++o) {
      const double co = part.out_coef[o];
      (*w)[part.out[o]] += co * val;
      for (int v = 0; v < kNumInputs; ++v) (*J)(part.out[o], v) += co * g[v];
    }
  }
  return true;
}

}  // namespace flt
