#include "sim/bench/effects.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace flt {

BenchTruth AeroTruth(const FloatAero& aero) {
  return [aero](const std::array<double, 6>& u) {
    double w[6];
    std::array<UnitForces, 2> units;
    aero.Wrench(u.data(), w, &units);
    return BenchForces{w[2], w[5], units[0].lift_x, units[1].lift_x};
  };
}

BenchTruth ModelTruth(const WrenchModel& model) {
  return [&model](const std::array<double, 6>& u) {
    double x[kMaxVars] = {};
    for (int i = 0; i < 6; ++i) x[i] = u[i];
    return BenchForces{model.fz().Eval(x), model.tz().Eval(x), model.fx_upper().Eval(x), model.fx_lower().Eval(x)};
  };
}

const char* HiddenEffectName(HiddenEffect e) {
  switch (e) {
    case HiddenEffect::kNone: return "none";
    case HiddenEffect::kBatterySag: return "battery_sag";
    case HiddenEffect::kStall: return "stall";
    case HiddenEffect::kCoupling: return "coupling";
    case HiddenEffect::kTempDrift: return "temp_drift";
    case HiddenEffect::kTimeDrift: return "time_drift";
    case HiddenEffect::kHysteresis: return "hysteresis";
    case HiddenEffect::kSupplyLimited: return "supply_limited";
    case HiddenEffect::kBacklashTheta1: return "backlash_theta1";
    case HiddenEffect::kBacklashTheta2: return "backlash_theta2";
  }
  return "?";
}

namespace {

double Quantize(double v, double step) { return std::round(v / step) * step; }

// The supply-limited stand's current draw for a total thrust (about 22 A at 18 N).
double SupplyCurrent(double fz) { return 22.0 * std::pow(std::max(fz, 0.0) / 18.0, 1.5); }
constexpr double kVRef = 15.7;  // V: the voltage at which the supply form leaves eta unchanged

// The commands the rig really applies: throttles scaled by the supply (gain k on
// vbat/v_ref - 1), surfaces b degrees behind the command against their last move (dir1, dir2).
std::array<double, 6> Effective(std::array<double, 6> u, double k, double vbat, double b1, double dir1, double b2,
                                double dir2) {
  const double s = 1.0 + k * (vbat / kVRef - 1.0);
  u[0] *= s;
  u[1] *= s;
  u[2] -= b1 * dir1;
  u[3] -= b2 * dir2;
  return u;
}

// RMS of the part of e (over `rows`) that a least-squares fit on the basis does not absorb.
double VisibleRms(const std::vector<double>& e, const std::vector<int>& rows,
                  const std::function<std::vector<double>(int)>& basis) {
  if (rows.empty()) return 0;
  const int k = static_cast<int>(basis(rows[0]).size());
  Eigen::MatrixXd X(rows.size(), k);
  Eigen::VectorXd v(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto b = basis(rows[i]);
    for (int j = 0; j < k; ++j) X(i, j) = b[j];
    v[i] = e[rows[i]];
  }
  const Eigen::VectorXd c = X.colPivHouseholderQr().solve(v);
  return std::sqrt((v - X * c).squaredNorm() / rows.size());
}

std::vector<double> Quadratic(const std::vector<double>& z) {
  std::vector<double> b = {1.0};
  for (size_t i = 0; i < z.size(); ++i) b.push_back(z[i]);
  for (size_t i = 0; i < z.size(); ++i)
    for (size_t j = i; j < z.size(); ++j) b.push_back(z[i] * z[j]);
  return b;
}

}  // namespace

CsvTable SimulateEffectBench(const BenchTruth& truth, const EffectLogOptions& opt, EffectLogInfo* info) {
  std::mt19937_64 rng(opt.seed);
  const bool supply_stand = opt.supply_stand || opt.effect == HiddenEffect::kSupplyLimited;
  const bool approach_both = opt.approach_both || (!opt.shipped_plan && (opt.effect == HiddenEffect::kBacklashTheta1 ||
                                                                          opt.effect == HiddenEffect::kBacklashTheta2));
  std::uniform_real_distribution<double> eta(opt.eta_min, opt.eta_max);
  std::uniform_real_distribution<double> defl(-opt.deflection_max_deg, opt.deflection_max_deg);
  std::uniform_real_distribution<double> mag(5.0, opt.deflection_max_deg);
  std::uniform_real_distribution<double> lower(0.0, opt.deflection_max_deg);
  std::uniform_real_distribution<double> pack(14.9, 16.6);
  std::uniform_real_distribution<double> phase(0.0, 2 * M_PI);
  std::normal_distribution<double> n01(0.0, 1.0);

  std::vector<std::array<double, 6>> plan;
  std::vector<bool> lateral;
  for (int i = 0; i < opt.vertical_samples; ++i) {
    plan.push_back({Quantize(eta(rng), 0.001), Quantize(eta(rng), 0.001), Quantize(defl(rng), 0.1),
                    Quantize(defl(rng), 0.1), Quantize(defl(rng), 0.1), Quantize(defl(rng), 0.1)});
    lateral.push_back(false);
  }
  for (int k = 0; k < opt.lateral_settings; ++k) {
    const double e1 = Quantize(eta(rng), 0.001), e2 = Quantize(eta(rng), 0.001), th2 = Quantize(lower(rng), 0.1);
    plan.push_back({e1, e2, 0.0, th2, 0.0, 0.0});
    lateral.push_back(true);
    std::vector<double> th1s;
    for (int j = 0; j < 3; ++j) {
      const double d = Quantize(mag(rng), 0.1);
      for (double s : {1.0, -1.0}) th1s.push_back(s * d);
    }
    if (approach_both) std::shuffle(th1s.begin(), th1s.end(), rng);
    for (double th1 : th1s) {
      plan.push_back({e1, e2, th1, th2, 0.0, 0.0});
      lateral.push_back(true);
    }
  }
  const int n = static_cast<int>(plan.size());
  const double dt = 1.6, duration = dt * n;
  const double room_phase = phase(rng);
  std::vector<BenchForces> f(n);
  std::vector<double> t(n), vbat(n), temp(n), noise(n), tnoise(n);
  double level = pack(rng);
  for (int i = 0; i < n; ++i) {
    f[i] = truth(plan[i]);
    t[i] = dt * (i + 1);
    if (i % 20 == 0) level = pack(rng);
    const double base = opt.one_battery ? 16.6 - 1.5 * t[i] / duration : level;
    vbat[i] = base - 0.35 * std::max(f[i].fz, 0.0) / 18.0 + 0.01 * n01(rng);
    if (supply_stand) {  // a bench supply: set point per block, sag with the current, a current limit
      const double amps = SupplyCurrent(f[i].fz);
      vbat[i] = level - 0.06 * amps - (amps > 28.0 ? 0.5 * (amps - 28.0) : 0.0) + 0.01 * n01(rng);
    }
    temp[i] = 22.0 + 1.5 * (1 - std::exp(-t[i] / 600.0)) + 0.6 * std::sin(2 * M_PI * t[i] / 300.0 + room_phase) +
              0.05 * n01(rng);
    noise[i] = n01(rng);
    tnoise[i] = n01(rng);
  }

  // Effect shapes at unit amplitude: on Fz/Tz (vertical rows) and on Fx (lateral rows).
  std::vector<double> efz(n, 0.0), etz(n, 0.0), efx(n, 0.0);
  std::vector<int> vrows, lrows;
  for (int i = 0; i < n; ++i) (lateral[i] ? lrows : vrows).push_back(i);
  std::string comp;
  double prev_eta1 = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < n; ++i) {
    const auto& u = plan[i];
    switch (opt.effect) {
      case HiddenEffect::kNone: break;
      case HiddenEffect::kBatterySag:
        efz[i] = (vbat[i] - 15.8) * f[i].fz;
        etz[i] = (vbat[i] - 15.8) * f[i].tz;
        efx[i] = (vbat[i] - 15.8) * (f[i].fx_upper + f[i].fx_lower);
        comp = "Fz";
        break;
      case HiddenEffect::kStall:
        efx[i] = -u[2] * u[2] * u[2];
        comp = "Fx_upper";
        break;
      case HiddenEffect::kCoupling:
        efz[i] = -u[0] * u[4] * u[4];
        comp = "Fz";
        break;
      case HiddenEffect::kTempDrift:
        efz[i] = temp[i] - 22.0;
        comp = "Fz";
        break;
      case HiddenEffect::kTimeDrift:
        efz[i] = t[i];
        comp = "Fz";
        break;
      case HiddenEffect::kSupplyLimited:
      case HiddenEffect::kBacklashTheta1:
      case HiddenEffect::kBacklashTheta2:
        break;  // below: from the truth at the effective commands
      case HiddenEffect::kHysteresis:
        if (!lateral[i]) {
          const double d = std::isnan(prev_eta1) ? 0.0 : u[0] - prev_eta1;
          efz[i] = d > 0 ? 1.0 : (d < 0 ? -1.0 : 0.0);
          prev_eta1 = u[0];
        }
        comp = "Fz";
        break;
    }
  }
  // Effects of the rig's effective commands: shapes at unit size (k = 1, b = 1 deg), then the
  // amplitude from the visible RMS, then the forces again at that amplitude (not linearised).
  std::vector<double> dir1(n, 0.0), dir2(n, 0.0);
  for (int i = 1; i < n; ++i) {
    const double d1 = plan[i][2] - plan[i - 1][2], d2 = plan[i][3] - plan[i - 1][3];
    dir1[i] = d1 > 0 ? 1.0 : (d1 < 0 ? -1.0 : dir1[i - 1]);
    dir2[i] = d2 > 0 ? 1.0 : (d2 < 0 ? -1.0 : dir2[i - 1]);
  }
  const bool effective = opt.effect == HiddenEffect::kSupplyLimited || opt.effect == HiddenEffect::kBacklashTheta1 ||
                         opt.effect == HiddenEffect::kBacklashTheta2;
  auto effective_forces = [&](int i, double a) {
    const bool sup = opt.effect == HiddenEffect::kSupplyLimited;
    const double b1 = opt.effect == HiddenEffect::kBacklashTheta1 ? a : 0.0;
    const double b2 = opt.effect == HiddenEffect::kBacklashTheta2 ? a : 0.0;
    return truth(Effective(plan[i], sup ? a : 0.0, vbat[i], b1, dir1[i], b2, dir2[i]));
  };
  auto set_shapes = [&](double a) {
    for (int i = 0; i < n; ++i) {
      const BenchForces g = effective_forces(i, a);
      efz[i] = (g.fz - f[i].fz) / a;
      etz[i] = (g.tz - f[i].tz) / a;
      efx[i] = (g.fx_upper + g.fx_lower - f[i].fx_upper - f[i].fx_lower) / a;
    }
  };
  if (effective) {
    set_shapes(1.0);
    comp = opt.effect == HiddenEffect::kSupplyLimited ? "Fz" : "Fx";
  }
  double amp = 0, vis = 0;
  if (comp == "Fx") {  // the raw lateral rows, against the composed model's basis, at the row noise
    vis = VisibleRms(efx, lrows, [&](int r) {
      const double th = plan[r][2], t2 = plan[r][3];
      std::vector<double> b = Quadratic({plan[r][0], plan[r][1], t2});
      for (double v : {th, th * std::abs(th), plan[r][0] * th, plan[r][1] * th, t2 * std::abs(t2)}) b.push_back(v);
      return b;
    });
    if (vis > 0) amp = opt.size * opt.force_noise_n / vis;
  } else if (comp == "Fz") {
    vis = VisibleRms(efz, vrows, [&](int r) {
      return Quadratic({plan[r][0], plan[r][1], plan[r][2], plan[r][3], plan[r][4], plan[r][5]});
    });
    if (vis > 0) amp = opt.size * opt.force_noise_n / vis;
  } else if (comp == "Fx_upper") {
    vis = VisibleRms(efx, lrows, [&](int r) {
      const double th = plan[r][2];
      std::vector<double> b = Quadratic({plan[r][0], plan[r][1], plan[r][3]});
      for (double v : {th, th * std::abs(th), plan[r][0] * th, plan[r][1] * th}) b.push_back(v);
      return b;
    });
    if (vis > 0) amp = opt.size * opt.force_noise_n / std::sqrt(2.0) / vis;
  }
  if (effective && amp > 0) set_shapes(amp);  // exact forces at the chosen size
  if (info) *info = {comp, amp, amp * vis};

  CsvTable tab;
  tab.source = std::string("effect-bench(") + HiddenEffectName(opt.effect) + ", seed " + std::to_string(opt.seed) + ")";
  for (const char* c : {"t", "eta1", "eta2", "theta1", "theta2", "delta1", "delta2", "Fx", "Fz", "Tz", "vbat", "temp"})
    tab.add_column(c, {});
  const std::vector<std::string> responses = {"current_a", "power_w", "speed_rpm", "efficiency_gf_w"};
  if (supply_stand)
    for (const auto& c : responses) tab.add_column(c, {});
  tab.comments.push_back(std::string("roles: t=condition, vbat=condition, temp=condition") +
                         (supply_stand ? ", current_a=response, power_w=response, speed_rpm=response, efficiency_gf_w=response" : ""));
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int i = 0; i < n; ++i) {
    const auto& u = plan[i];
    double fx = nan, fz = nan, tz = nan;
    if (lateral[i]) {
      fx = f[i].fx_upper + f[i].fx_lower + amp * efx[i] + opt.force_noise_n * noise[i];
    } else {
      fz = f[i].fz + amp * efz[i] + opt.force_noise_n * noise[i];
      tz = f[i].tz + amp * etz[i] + opt.torque_noise_nm * tnoise[i];
    }
    std::vector<double> vals = {t[i], u[0], u[1], u[2], u[3], u[4], u[5], fx, fz, tz, vbat[i], temp[i]};
    if (supply_stand) {
      // What the rotors really produce (the effect included), measured with its own noise.
      const double thrust = std::max(f[i].fz + amp * efz[i], 0.0);
      const double amps = SupplyCurrent(thrust) + 0.05 * n01(rng);
      const double watts = vbat[i] * amps;
      vals.push_back(amps);
      vals.push_back(watts);
      vals.push_back(1500.0 * std::sqrt(thrust) + 5.0 * n01(rng));
      vals.push_back(watts > 0 ? thrust / 9.80665e-3 / watts : 0.0);
    }
    for (size_t c = 0; c < tab.names.size(); ++c) tab.cols[c].push_back(vals[c]);
    tab.line_of_row.push_back(i + 2);
  }
  return tab;
}

CsvTable SimulateEffectPlan(const BenchTruth& truth, const std::vector<std::array<double, 6>>& plan,
                            const EffectLogOptions& opt, double amplitude) {
  CsvTable tab;
  tab.source = std::string("effect-plan(") + HiddenEffectName(opt.effect) + ", seed " + std::to_string(opt.seed) + ")";
  const bool stall = opt.effect == HiddenEffect::kStall, b1 = opt.effect == HiddenEffect::kBacklashTheta1,
             b2 = opt.effect == HiddenEffect::kBacklashTheta2;
  if (opt.effect != HiddenEffect::kNone && !stall && !b1 && !b2) return tab;
  std::mt19937_64 rng(opt.seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::uniform_real_distribution<double> pack(14.9, 16.6), phase(0.0, 2 * M_PI);
  for (const char* c : {"t", "eta1", "eta2", "theta1", "theta2", "delta1", "delta2", "Fx", "vbat", "temp"})
    tab.add_column(c, {});
  tab.comments.push_back("roles: t=condition, vbat=condition, temp=condition");
  const double dt = 1.6, room_phase = phase(rng);
  double level = pack(rng), dir1 = 0, dir2 = 0;
  for (size_t i = 0; i < plan.size(); ++i) {
    const auto& u = plan[i];
    if (i > 0) {
      const double d1 = u[2] - plan[i - 1][2], d2 = u[3] - plan[i - 1][3];
      dir1 = d1 > 0 ? 1.0 : (d1 < 0 ? -1.0 : dir1);
      dir2 = d2 > 0 ? 1.0 : (d2 < 0 ? -1.0 : dir2);
    }
    const BenchForces f = truth(Effective(u, 0.0, kVRef, b1 ? amplitude : 0.0, dir1, b2 ? amplitude : 0.0, dir2));
    double fx = f.fx_upper + f.fx_lower;
    if (stall) fx -= amplitude * u[2] * u[2] * u[2];
    const double t = dt * (i + 1);
    if (i % 20 == 0) level = pack(rng);
    const double vbat = level - 0.35 * std::max(truth(u).fz, 0.0) / 18.0 + 0.01 * n01(rng);
    const double temp = 22.0 + 1.5 * (1 - std::exp(-t / 600.0)) + 0.6 * std::sin(2 * M_PI * t / 300.0 + room_phase) +
                        0.05 * n01(rng);
    fx += opt.force_noise_n * n01(rng);
    const std::vector<double> vals = {t, u[0], u[1], u[2], u[3], u[4], u[5], fx, vbat, temp};
    for (size_t c = 0; c < tab.names.size(); ++c) tab.cols[c].push_back(vals[c]);
    tab.line_of_row.push_back(static_cast<int>(i) + 2);
  }
  return tab;
}

}  // namespace flt
