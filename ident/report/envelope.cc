#include "ident/report/envelope.h"

#include <cmath>
#include <limits>

#include "runtime/model/wrench_model.h"

namespace flt::report {

bool ComputeEnvelope(const ModelFile& model, const EnvelopeOptions& opt, WrenchEnvelope* out, std::string* error) {
  *out = WrenchEnvelope{};
  WrenchModel wm;
  if (!wm.Configure(model, error)) return false;
  if (opt.levels < 2 || opt.fz_bins < 1 || opt.directions < 4) {
    *error = "envelope: levels must be >= 2, bins >= 1, directions >= 4";
    return false;
  }
  // Input box: the range of each input in the data (inputs absent from the model stay at 0).
  std::array<double, kNumInputs> lo{}, hi{};
  std::array<int, kNumInputs> steps{};
  for (int i = 0; i < kNumInputs; ++i) steps[i] = 1;
  for (const auto& v : model.inputs) {
    const int i = model.index_of(v.name);
    if (i < 0 || i >= kNumInputs || !std::isfinite(v.seen_min) || !std::isfinite(v.seen_max)) continue;
    lo[i] = v.seen_min;
    hi[i] = v.seen_max;
    steps[i] = v.seen_max > v.seen_min ? opt.levels : 1;
    out->box_names.push_back(v.name);
    out->box.push_back({v.seen_min, v.seen_max});
  }
  std::vector<double> aux;
  for (const auto& a : model.auxiliary) {
    const double mid = std::isfinite(a.seen_min) && std::isfinite(a.seen_max) ? 0.5 * (a.seen_min + a.seen_max) : 0.0;
    aux.push_back(mid);
    char b[96];
    std::snprintf(b, sizeof b, " = %.4g %s", mid, a.unit.c_str());
    out->held.push_back(a.name + b);
  }
  const double inf = std::numeric_limits<double>::infinity();
  out->min.fill(inf);
  out->max.fill(-inf);
  out->hover_min.fill(inf);
  out->hover_max.fill(-inf);

  // Pass 1 fixes the Fz range (for the bins); pass 2 fills the bins. Both walk the same grid.
  std::array<int, kNumInputs> idx{};
  auto for_grid = [&](auto&& fn) {
    idx.fill(0);
    double u[kNumInputs], w[6];
    for (;;) {
      for (int i = 0; i < kNumInputs; ++i)
        u[i] = steps[i] > 1 ? lo[i] + (hi[i] - lo[i]) * idx[i] / double(steps[i] - 1) : lo[i];
      if (wm.Wrench(u, aux.empty() ? nullptr : aux.data(), w) == EvalStatus::kOk) fn(w);
      int k = 0;
      while (k < kNumInputs && ++idx[k] >= steps[k]) idx[k++] = 0;
      if (k == kNumInputs) break;
    }
  };
  for_grid([&](const double* w) {
    ++out->evaluations;
    for (int j = 0; j < 6; ++j) {
      out->min[j] = std::min(out->min[j], w[j]);
      out->max[j] = std::max(out->max[j], w[j]);
    }
  });
  if (out->evaluations == 0) {
    *error = "envelope: the model could not be evaluated";
    return false;
  }
  const int nb = opt.fz_bins;
  const double fz0 = out->min[2], fz1 = out->max[2];
  const double width = fz1 > fz0 ? (fz1 - fz0) / nb : 1.0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int b = 0; b < nb; ++b) out->fz.push_back(fz0 + (b + 0.5) * width);
  for (auto* v : {&out->fx_max, &out->fy_max, &out->lat_max}) v->assign(nb, -inf);
  for (auto* v : {&out->fx_min, &out->fy_min}) v->assign(nb, inf);
  for (int j = 0; j < 3; ++j) {
    out->t_min[j].assign(nb, inf);
    out->t_max[j].assign(nb, -inf);
  }
  out->dir_radius.assign(opt.directions, 0.0);
  for (int d = 0; d < opt.directions; ++d) out->dir_deg.push_back((d + 0.5) * 360.0 / opt.directions);
  for_grid([&](const double* w) {
    const int b = std::clamp(int((w[2] - fz0) / width), 0, nb - 1);
    const double lat = std::hypot(w[0], w[1]);
    out->fx_max[b] = std::max(out->fx_max[b], w[0]);
    out->fx_min[b] = std::min(out->fx_min[b], w[0]);
    out->fy_max[b] = std::max(out->fy_max[b], w[1]);
    out->fy_min[b] = std::min(out->fy_min[b], w[1]);
    out->lat_max[b] = std::max(out->lat_max[b], lat);
    for (int j = 0; j < 3; ++j) {
      out->t_min[j][b] = std::min(out->t_min[j][b], w[3 + j]);
      out->t_max[j][b] = std::max(out->t_max[j][b], w[3 + j]);
    }
    if (std::abs(w[2] - opt.hover_fz_n) <= opt.hover_band_n) {
      ++out->hover_count;
      for (int j = 0; j < 6; ++j) {
        out->hover_min[j] = std::min(out->hover_min[j], w[j]);
        out->hover_max[j] = std::max(out->hover_max[j], w[j]);
      }
      out->hover_lat_max = std::max(out->hover_lat_max, lat);
      double a = std::atan2(w[1], w[0]) * 180.0 / M_PI;
      if (a < 0) a += 360.0;
      const int d = std::clamp(int(a / (360.0 / opt.directions)), 0, opt.directions - 1);
      out->dir_radius[d] = std::max(out->dir_radius[d], lat);
    }
  });
  // Torque-balanced pure Fx: theta2 from a scan for a sign change of Ty, then bisection.
  out->bal_fx_max.assign(nb, -inf);
  out->bal_fx_min.assign(nb, inf);
  out->hover_bal_fx_max = -inf;
  out->hover_bal_fx_min = inf;
  {
    const int fine = 4 * opt.levels;
    double u[kNumInputs] = {0, 0, 0, 0, 0, 0}, w[6];
    const double* ax = aux.empty() ? nullptr : aux.data();
    auto ty = [&](double th2) {
      u[kTheta2] = th2;
      wm.Wrench(u, ax, w);
      return w[4];
    };
    for (int a = 0; a < steps[kEta1]; ++a)
      for (int b = 0; b < steps[kEta2]; ++b)
        for (int c = 0; c <= fine; ++c) {
          u[kEta1] = steps[kEta1] > 1 ? lo[kEta1] + (hi[kEta1] - lo[kEta1]) * a / double(steps[kEta1] - 1) : lo[kEta1];
          u[kEta2] = steps[kEta2] > 1 ? lo[kEta2] + (hi[kEta2] - lo[kEta2]) * b / double(steps[kEta2] - 1) : lo[kEta2];
          u[kTheta1] = lo[kTheta1] + (hi[kTheta1] - lo[kTheta1]) * c / double(fine);
          u[kDelta1] = u[kDelta2] = 0;
          double prev_x = lo[kTheta2], prev = ty(prev_x);
          for (int k = 1; k <= fine; ++k) {
            const double x1 = lo[kTheta2] + (hi[kTheta2] - lo[kTheta2]) * k / double(fine);
            const double f1 = ty(x1);
            // A root exactly on a grid point (the box edge) must not be lost to rounding.
            const double eps = 1e-12;
            if ((prev <= eps && f1 >= -eps) || (prev >= -eps && f1 <= eps)) {
              double l = prev_x, h = x1, fl = prev;
              for (int it = 0; it < 40; ++it) {
                const double m = 0.5 * (l + h), fm = ty(m);
                if ((fl <= 0) == (fm <= 0)) {
                  l = m;
                  fl = fm;
                } else {
                  h = m;
                }
              }
              ty(0.5 * (l + h));  // leaves w at the balanced point
              ++out->balanced_points;
              const int bin = std::clamp(int((w[2] - fz0) / width), 0, nb - 1);
              out->bal_fx_max[bin] = std::max(out->bal_fx_max[bin], w[0]);
              out->bal_fx_min[bin] = std::min(out->bal_fx_min[bin], w[0]);
              if (std::abs(w[2] - opt.hover_fz_n) <= opt.hover_band_n) {
                out->hover_bal_fx_max = std::max(out->hover_bal_fx_max, w[0]);
                out->hover_bal_fx_min = std::min(out->hover_bal_fx_min, w[0]);
              }
            }
            prev_x = x1;
            prev = f1;
          }
        }
  }
  if (!std::isfinite(out->hover_bal_fx_max)) out->hover_bal_fx_max = nan;
  if (!std::isfinite(out->hover_bal_fx_min)) out->hover_bal_fx_min = nan;
  auto clean = [&](std::vector<double>* v) {
    for (double& x : *v)
      if (!std::isfinite(x)) x = nan;
  };
  for (auto* v :
       {&out->fx_max, &out->fx_min, &out->fy_max, &out->fy_min, &out->lat_max, &out->bal_fx_max, &out->bal_fx_min})
    clean(v);
  for (int j = 0; j < 3; ++j) {
    clean(&out->t_min[j]);
    clean(&out->t_max[j]);
  }
  if (out->hover_count == 0) {
    out->hover_min.fill(nan);
    out->hover_max.fill(nan);
    out->hover_lat_max = nan;
  }
  return true;
}

}  // namespace flt::report
