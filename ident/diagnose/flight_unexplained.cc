#include "ident/diagnose/flight_unexplained.h"

#include <algorithm>
#include <cmath>
#include <map>

namespace flt::diagnose {
namespace {
constexpr double kFloorBias = 1.2;
}  // namespace

bool EstimateNoiseFloor(const FlightContext& ctx, const std::vector<int>& used, FlightRows* rows, std::string* error) {
  const FlightReplay& r = ctx.replay;
  const double sg = KernelSigmaRows(r.t, r.smooth_hz);
  for (int a = 0; a < 6; ++a) rows->noise[a] = 0;
  rows->dof_rows = 1;
  if (!(sg > 0) || used.empty()) return true;
  FlightReplay raw;
  if (!ReplayFlight(ctx.log, ctx.plant, &raw, error, 0.0)) return false;
  Eigen::MatrixXd low = raw.residual;
  SmoothRows(&low, r.t, r.smooth_hz);
  const Eigen::MatrixXd high = raw.residual - low;
  // The kernel (as SmoothRows) and its gains for differenced white noise.
  const int h = static_cast<int>(std::ceil(4 * sg));
  std::vector<double> g(2 * h + 1);
  double sum = 0;
  for (int j = -h; j <= h; ++j) sum += g[j + h] = std::exp(-0.5 * j * j / (sg * sg));
  for (double& v : g) v /= sum;
  std::vector<double> lp(2 * h + 2, 0.0), hp(2 * h + 2, 0.0);  // (kernel) * [1, -1] and (delta - kernel) * [1, -1]
  for (int j = 0; j <= 2 * h + 1; ++j) {
    const double gj = j <= 2 * h ? g[j] : 0.0, gp = j > 0 ? g[j - 1] : 0.0;
    const double dj = j == h ? 1.0 : 0.0, dp = j == h + 1 ? 1.0 : 0.0;
    lp[j] = gj - gp;
    hp[j] = (dj - gj) - (dp - gp);
  }
  double slp = 0, shp = 0;
  for (size_t j = 0; j < lp.size(); ++j) slp += lp[j] * lp[j], shp += hp[j] * hp[j];
  const double ratio = slp / shp;
  for (int a = 0; a < 6; ++a) {
    double s = 0;
    for (int k : used) s += high(k, a) * high(k, a);
    rows->noise[a] = std::sqrt(ratio * s / used.size());
  }
  double tau = 1;
  for (size_t l = 1; l < lp.size(); ++l) {
    double c = 0;
    for (size_t j = 0; j + l < lp.size(); ++j) c += lp[j] * lp[j + l];
    tau += 2 * std::pow(c / slp, 2);
  }
  rows->dof_rows = tau;
  return true;
}

void FindUnexplained(const FlightContext& ctx, const std::vector<FlightHypothesis>& ps, const FlightRows& rows,
                     const CauseFit& fit, FlightDiagnosis* d) {
  const FlightReplay& r = ctx.replay;
  if (!(r.smooth_hz > 0)) {  // no band above which the noise could be measured
    d->notes.push_back("without the low-pass (--smooth-hz 0) the noise floor is not estimated: no residual is reported as unexplained");
    return;
  }
  const double n_eff = std::max(2.0, rows.held.size() / rows.dof_rows);
  // The variables a residual may follow: every hypothesis's named variable, once.
  std::map<std::string, const Eigen::VectorXd*> vars;
  for (const FlightHypothesis& P : ps)
    if (P.x.size() == r.n && !vars.count(P.var)) vars[P.var] = &P.x;
  for (int a = 0; a < 6; ++a) {
    const double rms = fit.held_rms[a], noise = rows.noise[a];
    const double excess = std::sqrt(std::max(rms * rms - noise * noise, 0.0));
    // The held-out mean square of noise alone scatters by sqrt(2 / n_eff) of itself (3 of those),
    // and the floor's estimate is itself off by up to 20 % of the mean square (on clean simulated
    // flights: 0.85 to 1.17 times the held-out RMS).
    if (excess < 0.5 * rows.floor[a] || rms * rms <= noise * noise * (kFloorBias + 3 * std::sqrt(2.0 / n_eff))) continue;
    const char* u = a < 3 ? " N" : " N*m";
    // When: the 1 s block (fitted or held out) with the largest RMS.
    std::map<int, std::pair<double, int>> block;
    for (const std::vector<int>* rs : {&rows.train, &rows.held})
      for (int k : *rs) {
        auto& b = block[static_cast<int>(std::floor(r.t[k] - r.t.front()))];
        b.first += fit.e(k, a) * fit.e(k, a), b.second += 1;
      }
    int when = 0;
    double when_rms = 0;
    for (const auto& [b, v] : block)
      if (v.second && std::sqrt(v.first / v.second) > when_rms) when_rms = std::sqrt(v.first / v.second), when = b;
    // What it correlates with, on the held-out rows.
    std::string with;
    double best = 0;
    for (const auto& [name, x] : vars) {
      double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
      const double m = static_cast<double>(rows.held.size());
      for (int k : rows.held) {
        const double xv = (*x)[k], yv = fit.e(k, a);
        sx += xv, sy += yv, sxx += xv * xv, syy += yv * yv, sxy += xv * yv;
      }
      const double vx = sxx - sx * sx / m, vy = syy - sy * sy / m;
      if (!(vx > 0) || !(vy > 0)) continue;
      const double c = (sxy - sx * sy / m) / std::sqrt(vx * vy);
      if (std::abs(c) > std::abs(best)) best = c, with = name;
    }
    FlightUnexplained un;
    un.axis = kFlightAxis[a];
    un.rms = rms;
    un.noise_rms = noise;
    un.note = std::string(kFlightAxis[a]) + ": " + FmtG(rms, "%.3g") + u + " RMS on the held-out blocks against a noise floor of " +
              FmtG(noise, "%.3g") + u + " (" + FmtG(excess, "%.3g") + u + " above it) that no hypothesis explains with a held-out gain " +
              "worth a finding; largest at " + FmtG(r.t.front() + when, "%.0f") + "-" + FmtG(r.t.front() + when + 1, "%.0f") + " s (" +
              FmtG(when_rms, "%.3g") + u + " RMS)" +
              (with.empty() ? std::string() : "; correlates most with " + with + " (r = " + FmtG(best, "%+.2f") + ")");
    d->unexplained.push_back(un);
  }
}

}  // namespace flt::diagnose
