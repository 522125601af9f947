#include "sim/bench/bench_simulator.h"

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

namespace flt {

namespace {

struct Setpoint {
  std::array<double, 6> u{};
  bool lateral = false;
};

// Deflections and throttles are commanded with the resolution a servo driver takes.
double Quantize(double v, double step) { return std::round(v / step) * step; }

std::vector<Setpoint> MakePlan(const BenchOptions& opt, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> eta(opt.eta_min, opt.eta_max);
  std::uniform_real_distribution<double> defl(-opt.deflection_max_deg, opt.deflection_max_deg);
  std::uniform_real_distribution<double> mag(5.0, opt.deflection_max_deg);
  std::vector<Setpoint> plan;
  for (int i = 0; i < opt.vertical_samples; ++i) {
    Setpoint s;
    s.u = {Quantize(eta(rng), 0.001), Quantize(eta(rng), 0.001), Quantize(defl(rng), 0.1),
           Quantize(defl(rng), 0.1),  Quantize(defl(rng), 0.1),  Quantize(defl(rng), 0.1)};
    plan.push_back(s);
  }
  // Lower deflections of both signs: every second setting mirrors the one before it (same
  // throttles, -theta2), so the split and the report can check F_lower(-d) = -F_lower(d).
  std::uniform_real_distribution<double> lower(0.0, opt.deflection_max_deg);
  double e1 = 0, e2 = 0, th2 = 0;
  for (int k = 0; k < opt.lateral_settings; ++k) {
    if (k % 2 == 0) {
      e1 = Quantize(eta(rng), 0.001);
      e2 = Quantize(eta(rng), 0.001);
      th2 = Quantize(lower(rng), 0.1);
    } else {
      th2 = -th2;
    }
    Setpoint z;
    z.lateral = true;
    z.u = {e1, e2, 0.0, th2, 0.0, 0.0};
    plan.push_back(z);
    for (int j = 0; j < 3; ++j) {
      const double d = Quantize(mag(rng), 0.1);
      for (double sgn : {1.0, -1.0}) {
        Setpoint s = z;
        s.u[2] = sgn * d;
        plan.push_back(s);
      }
    }
  }
  return plan;
}

CsvTable MakeTable(bool raw) {
  CsvTable t;
  t.source = "simulate-bench";
  for (const char* n : {"t", "eta1", "eta2", "theta1", "theta2", "delta1", "delta2", "Fx", "Fz", "Tz", "vbat", "temp"})
    t.add_column(n, {});
  (void)raw;
  return t;
}

void Push(CsvTable* t, double time, const std::array<double, 6>& u, double fx, double fz, double tz, double vbat,
          double temp, int line) {
  const double vals[] = {time, u[0], u[1], u[2], u[3], u[4], u[5], fx, fz, tz, vbat, temp};
  for (size_t c = 0; c < t->names.size(); ++c) t->cols[c].push_back(vals[c]);
  t->line_of_row.push_back(line);
}

}  // namespace

CsvTable SimulateSteadyBench(const FloatAero& aero, const BenchOptions& opt) {
  std::mt19937_64 rng(opt.seed);
  std::vector<Setpoint> plan = MakePlan(opt, rng);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CsvTable t = MakeTable(false);
  double time = 0;
  // Vertical rig first in a shuffled order (order is data: keep it as measured).
  std::vector<Setpoint> vertical(plan.begin(), plan.begin() + opt.vertical_samples);
  std::shuffle(vertical.begin(), vertical.end(), rng);
  std::copy(vertical.begin(), vertical.end(), plan.begin());
  int line = 2;
  for (const auto& s : plan) {
    time += opt.settle_s + opt.record_s;
    double w[6];
    aero.Wrench(s.u.data(), w);
    const double load = (w[2] > 0 ? w[2] : 0) / 18.0;
    const double vbat = 16.0 - 0.35 * load + 0.01 * n01(rng);
    const double temp = 22.0 + 1.5 * (1 - std::exp(-time / 600.0)) + 0.05 * n01(rng);
    if (s.lateral)
      Push(&t, time, s.u, w[0] + opt.force_noise_n * n01(rng), nan, nan, vbat, temp, line++);
    else
      Push(&t, time, s.u, nan, w[2] + opt.force_noise_n * n01(rng), w[5] + opt.torque_noise_nm * n01(rng), vbat, temp,
           line++);
  }
  return t;
}

CsvTable SimulateRawBench(const FloatAero& aero, const BenchOptions& opt) {
  std::mt19937_64 rng(opt.seed);
  std::vector<Setpoint> plan = MakePlan(opt, rng);
  std::normal_distribution<double> n01(0.0, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CsvTable t = MakeTable(true);
  const double dt = 1.0 / opt.rate_hz;
  const int per = static_cast<int>(std::lround((opt.settle_s + opt.record_s) * opt.rate_hz));
  double prev[6] = {0, 0, 0, 0, 0, 0};
  double time = 0;
  int line = 2;
  const double fn = opt.force_noise_n * opt.raw_noise_scale, tn = opt.torque_noise_nm * opt.raw_noise_scale;
  for (size_t k = 0; k < plan.size(); ++k) {
    const auto& s = plan[k];
    double target[6];
    aero.Wrench(s.u.data(), target);
    const bool drift = opt.unsettled_every > 0 && static_cast<int>(k % opt.unsettled_every) == opt.unsettled_every - 1;
    double cur[6] = {0, 0, 0, 0, 0, 0};
    for (int i = 0; i < per; ++i) {
      const double tt = i * dt;
      const double a = std::exp(-tt / opt.tau_s);
      for (int c = 0; c < 6; ++c) cur[c] = target[c] + (prev[c] - target[c]) * a;
      if (drift) {
        cur[0] += 0.8 * tt;
        cur[2] += 1.5 * tt;
        cur[5] += 0.05 * tt;
      }
      const double vbat = 16.0 - 0.35 * std::max(cur[2], 0.0) / 18.0 + 0.01 * n01(rng);
      const double temp = 22.0 + 1.5 * (1 - std::exp(-time / 600.0)) + 0.05 * n01(rng);
      if (s.lateral)
        Push(&t, time, s.u, cur[0] + fn * n01(rng), nan, nan, vbat, temp, line++);
      else
        Push(&t, time, s.u, nan, cur[2] + fn * n01(rng), cur[5] + tn * n01(rng), vbat, temp, line++);
      time += dt;
    }
    for (int c = 0; c < 6; ++c) prev[c] = cur[c];
  }
  return t;
}

}  // namespace flt
