#include "runtime/alloc/lca.h"

#include <algorithm>
#include <cmath>

namespace flt {

namespace {

// Coefficients of [1, eta1, eta2] (times `deflection` when >= 0) in a "terms" array.
bool ReadTerms(const nlohmann::json& comp, const std::string& where, int deflection, double* c, std::string* error) {
  if (!comp.is_object() || !comp.contains("terms") || !comp["terms"].is_array()) {
    *error = where + ": missing 'terms' array";
    return false;
  }
  auto index_of = [](std::string_view n) {
    for (int i = 0; i < kNumInputs; ++i)
      if (n == kInputNames[i]) return i;
    return -1;
  };
  c[0] = c[1] = c[2] = 0;
  for (size_t k = 0; k < comp["terms"].size(); ++k) {
    const auto& t = comp["terms"][k];
    const std::string tw = where + ".terms[" + std::to_string(k) + "]";
    if (!t.is_object() || !t.contains("monomial") || !t["monomial"].is_string() || !t.contains("coef") ||
        !t["coef"].is_number() || !std::isfinite(t["coef"].get<double>())) {
      *error = tw + ": a term needs a string 'monomial' and a finite number 'coef'";
      return false;
    }
    Monomial m;
    std::string why;
    if (!ParseMonomial(t["monomial"].get<std::string>(), index_of, &m, &why)) {
      *error = tw + ": " + why;
      return false;
    }
    int slot = -1;
    for (int s = 0; s < 3 && slot < 0; ++s) {
      Monomial want = s == 0 ? Monomial{} : MakeMonomial({{s == 1 ? kEta1 : kEta2, 1}});
      if (deflection >= 0) {
        want = s == 0 ? MakeMonomial({{deflection, 1}})
                      : MakeMonomial({{s == 1 ? kEta1 : kEta2, 1}, {deflection, 1}});
      }
      if (m == want) slot = s;
    }
    if (slot < 0) {
      *error = tw + ": term '" + t["monomial"].get<std::string>() + "' is not part of the linear baseline (" +
               (deflection >= 0 ? std::string(kInputNames[deflection]) + "*(1, eta1, eta2)" : "1, eta1, eta2") + ")";
      return false;
    }
    c[slot] += t["coef"].get<double>();
  }
  return true;
}

// Solves [a b; c d] x = r; false when singular.
bool Solve2(double a, double b, double c, double d, double r0, double r1, double* x0, double* x1) {
  const double det = a * d - b * c;
  if (!(std::abs(det) > 1e-12 * (std::abs(a * d) + std::abs(b * c)) ) || !std::isfinite(det)) return false;
  *x0 = (d * r0 - b * r1) / det;
  *x1 = (a * r1 - c * r0) / det;
  return true;
}

}  // namespace

bool LinearBaseline::Parse(const ModelFile& model, std::string* error) {
  ok_ = false;
  auto it = model.extra.find("linear_baseline");
  if (it == model.extra.end()) {
    *error = "model file has no \"linear_baseline\" (the coefficients of the lca baseline); refit it with "
             "float-ident fit, which writes them from the same bench data";
    return false;
  }
  const nlohmann::json& lb = *it;
  if (!lb.is_object() || !lb.contains("format") || lb["format"] != "float-linear-baseline" ||
      !lb.contains("version") || lb["version"] != 1 || !lb.contains("components") || !lb["components"].is_object()) {
    *error = "linear_baseline: expected {\"format\": \"float-linear-baseline\", \"version\": 1, \"components\": {...}}";
    return false;
  }
  const auto& comps = lb["components"];
  struct Want {
    const char* name;
    int deflection;
    double* c;
  } wants[] = {{"Fz", -1, fz_}, {"Tz", -1, tz_}, {"Fx_upper", kTheta1, cu_}, {"Fx_lower", kTheta2, cl_}};
  for (const Want& w : wants) {
    if (!comps.contains(w.name)) {
      *error = std::string("linear_baseline.components: missing '") + w.name + "'";
      return false;
    }
    if (!ReadTerms(comps[w.name], std::string("linear_baseline.components.") + w.name, w.deflection, w.c, error))
      return false;
  }
  double e1, e2;
  if (!Solve2(fz_[1], fz_[2], tz_[1], tz_[2], 0, 0, &e1, &e2)) {
    *error = "linear_baseline: Fz and Tz do not determine the throttles (the 2x2 throttle map is singular)";
    return false;
  }
  if (!(std::abs(model.z_upper_m - model.z_lower_m) > 1e-6)) {
    *error = "linear_baseline: z_upper equals z_lower, so forces and torques cannot be separated";
    return false;
  }
  z_upper_ = model.z_upper_m;
  z_lower_ = model.z_lower_m;
  ok_ = true;
  return true;
}

void LinearBaseline::Solve(const Vec6& w, const Vec6& lo, const Vec6& hi, Vec6* u) const noexcept {
  auto clip = [&](int i, double v) { return std::clamp(std::isfinite(v) ? v : 0.5 * (lo[i] + hi[i]), lo[i], hi[i]); };
  double e1 = 0.5 * (lo[0] + hi[0]), e2 = 0.5 * (lo[1] + hi[1]);
  if (ok_) {
    // A fixed throttle (lo == hi) leaves one unknown: Fz alone decides the other one.
    if (lo[0] == hi[0] && lo[1] != hi[1]) {
      e1 = lo[0];
      if (fz_[2] != 0) e2 = (w[2] - fz_[0] - fz_[1] * e1) / fz_[2];
    } else if (lo[1] == hi[1] && lo[0] != hi[0]) {
      e2 = lo[1];
      if (fz_[1] != 0) e1 = (w[2] - fz_[0] - fz_[2] * e2) / fz_[1];
    } else {
      Solve2(fz_[1], fz_[2], tz_[1], tz_[2], w[2] - fz_[0], w[5] - tz_[0], &e1, &e2);
    }
  }
  (*u)[0] = clip(0, e1);
  (*u)[1] = clip(1, e2);
  const double gu = cu_[0] + cu_[1] * (*u)[0] + cu_[2] * (*u)[1];
  const double gl = cl_[0] + cl_[1] * (*u)[0] + cl_[2] * (*u)[1];
  // Surfaces of one axis: force f and torque t (t = z_u*g_u*a + z_l*g_l*b).
  auto axis = [&](double f, double t, int iu, int il) {
    double a = 0, b = 0;
    if (lo[iu] == hi[iu] && lo[il] != hi[il]) {  // upper fixed: the lower one keeps the torque
      a = lo[iu];
      b = gl != 0 ? (t - z_upper_ * gu * a) / (z_lower_ * gl) : 0;
    } else if (lo[il] == hi[il] && lo[iu] != hi[iu]) {
      b = lo[il];
      a = gu != 0 ? (t - z_lower_ * gl * b) / (z_upper_ * gu) : 0;
    } else if (!Solve2(gu, gl, z_upper_ * gu, z_lower_ * gl, f, t, &a, &b)) {
      a = b = 0;
    }
    (*u)[iu] = clip(iu, a);
    (*u)[il] = clip(il, b);
  };
  axis(w[0], w[4], kTheta1, kTheta2);
  axis(w[1], -w[3], kDelta1, kDelta2);
}

Vec6 LinearBaseline::Wrench(const Vec6& u) const noexcept {
  const double gu = cu_[0] + cu_[1] * u[0] + cu_[2] * u[1];
  const double gl = cl_[0] + cl_[1] * u[0] + cl_[2] * u[1];
  const double fxu = gu * u[kTheta1], fxl = gl * u[kTheta2], fyu = gu * u[kDelta1], fyl = gl * u[kDelta2];
  Vec6 w;
  w << fxu + fxl, fyu + fyl, fz_[0] + fz_[1] * u[0] + fz_[2] * u[1], -(z_upper_ * fyu + z_lower_ * fyl),
      z_upper_ * fxu + z_lower_ * fxl, tz_[0] + tz_[1] * u[0] + tz_[2] * u[1];
  return w;
}

}  // namespace flt
