// float-bench-alloc: solve time and optimality of the allocator backends (runtime/alloc).
//
// A generated 100 Hz command sequence (hover, lateral force ramps past the limit, torque
// doublets, mixed manoeuvres, commands outside the attainable set) runs through every backend
// in the same run, interleaved step by step (the order rotates per step). By default all
// backends solve the same problem at each step: the same command and the same previous
// actuator command (the fast backend's previous answer, given with Reset()), so the rate box
// and the warm start are identical and the costs are comparable; --own-state lets each
// backend follow its own trajectory instead.
// Per backend: mean, p50, p99 and max wall time of Allocate() in us; mean residual (the
// weighted wrench error norm sqrt(sum w_i e_i^2), with e = model(u) - command); frac_worse,
// the fraction of steps whose cost exceeds the best backend's by more than 1e-6 relative
// (plus an absolute floor of 1e-10, far below sensor noise, so exact fits compare equal); and
// the time ratio to the fast backend. Wall times suffer when the machine is loaded (other
// processes preempt the solve); so a second pass replays the same steps (command and previous
// command) through each backend alone and reports the mean thread CPU time per solve as well.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <random>
#include <vector>

#include <time.h>

#include "runtime/alloc/allocator.h"
#include "runtime/io/atomic_file.h"
#include "runtime/model/model_file.h"

using namespace flt;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kDt = 0.01;        // 100 Hz
constexpr double kHoverFz = 18.15;  // 1.85 kg * 9.81 m/s^2

// The command sequence: five kinds of segment, cycled, each a few seconds long.
std::vector<Vec6> MakeCommands(int steps, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<Vec6> out;
  out.reserve(steps);
  const Vec6 hover = (Vec6() << 0, 0, kHoverFz, 0, 0, 0).finished();
  const Vec6 noise = (Vec6() << 0.05, 0.05, 0.1, 0.003, 0.003, 0.002).finished();  // controller jitter
  int kind = 0;
  while (static_cast<int>(out.size()) < steps) {
    const int len = 300 + static_cast<int>(u01(rng) * 300);  // 3..6 s
    const double amp = u01(rng);
    const double dir = u01(rng) * 2 * M_PI;
    const int axis = static_cast<int>(u01(rng) * 3);
    Vec6 f, ph;
    for (int i = 0; i < 6; ++i) f[i] = 0.1 + 0.9 * u01(rng), ph[i] = u01(rng) * 2 * M_PI;
    for (int k = 0; k < len && static_cast<int>(out.size()) < steps; ++k) {
      const double t = k * kDt, s = static_cast<double>(k) / len;
      Vec6 w = hover;
      switch (kind) {
        case 0:  // hover
          break;
        case 1: {  // lateral force ramp up to 6 N (past the ~4.3 N limit) and back, any direction
          const double F = 6.0 * (s < 0.5 ? 2 * s : 2 - 2 * s);
          w[0] = F * std::cos(dir);
          w[1] = F * std::sin(dir);
          break;
        }
        case 2: {  // torque doublet on one axis: +A, -A, 0 (A up to 0.5 N*m roll/pitch, 0.08 yaw)
          const double A = axis == 2 ? 0.08 * amp : 0.5 * amp;
          const double v = s < 1.0 / 3 ? A : s < 2.0 / 3 ? -A : 0.0;
          w[axis == 2 ? 5 : 3 + axis] = v;
          break;
        }
        case 3:  // mixed manoeuvre: every axis moving
          w[0] = 2.5 * amp * std::sin(2 * M_PI * f[0] * t + ph[0]);
          w[1] = 2.5 * amp * std::sin(2 * M_PI * f[1] * t + ph[1]);
          w[2] = kHoverFz + 3.0 * std::sin(2 * M_PI * f[2] * t + ph[2]);
          w[3] = 0.15 * std::sin(2 * M_PI * f[3] * t + ph[3]);
          w[4] = 0.15 * std::sin(2 * M_PI * f[4] * t + ph[4]);
          w[5] = 0.04 * std::sin(2 * M_PI * f[5] * t + ph[5]);
          break;
        case 4: {  // outside the attainable set: a new random command every 0.5 s
          std::mt19937 r2(seed * 7919u + static_cast<unsigned>(out.size() / 50));
          std::uniform_real_distribution<double> a(-1, 1);
          w << 8 * a(r2), 8 * a(r2), 18 + 12 * a(r2), 0.8 * a(r2), 0.8 * a(r2), 0.2 * a(r2);
          break;
        }
      }
      for (int i = 0; i < 6; ++i) w[i] += noise[i] * n01(rng);
      out.push_back(w);
    }
    kind = (kind + 1) % 5;
  }
  return out;
}

struct Stats {
  std::vector<double> us, cost;
  double residual_sum = 0;
  int worse = 0, ok = 0, saturated = 0, deadline = 0, other = 0;
  long iterations = 0;
};

// CPU time of this thread, s: unaffected by the other processes of a loaded machine.
double ThreadCpuSeconds() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5));
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"float-bench-alloc: solve time and optimality of the allocator backends, same run"};
  app.footer(
      "Runs a generated 100 Hz command sequence through every backend, interleaved, and prints per\n"
      "backend mean/p50/p99/max solve time (us), mean weighted residual, frac_worse (steps whose cost\n"
      "exceeds the best backend's by > 1e-6 relative + 1e-10 absolute) and the time ratio to fast.\n"
      "Build Release with -DFLOAT_SANITIZE=OFF for meaningful times.");
  std::string model_path = "data/model.json", json_path;
  int steps = 20000;
  unsigned seed = 1;
  bool own_state = false;
  std::vector<std::string> names = {"fast", "ipopt", "lca"};
  app.add_option("--model", model_path, "model file (with \"linear_baseline\" for lca)")->capture_default_str();
  app.add_option("--steps", steps, "number of 10 ms steps")->capture_default_str()->check(CLI::Range(1, 10000000));
  app.add_option("--seed", seed, "seed of the generated sequence")->capture_default_str();
  app.add_option("--backends", names, "backends to run (fast first: the time ratios refer to it)")
      ->delimiter(',')
      ->capture_default_str();
  app.add_flag("--own-state", own_state, "each backend follows its own trajectory (default: shared previous command)");
  app.add_option("--json", json_path, "also write the figures as JSON");
  CLI11_PARSE(app, argc, argv);

  ModelFile model;
  std::string err;
  if (!LoadModelFile(model_path, &model, &err)) {
    std::fprintf(stderr, "float-bench-alloc: %s\n", err.c_str());
    return 1;
  }
  AllocatorConfig cfg;
  cfg.limits = DefaultLimits(model);
  std::vector<std::unique_ptr<Allocator>> alloc;
  for (const auto& n : names) {
    alloc.push_back(MakeAllocator(n, model, cfg, &err));
    if (!alloc.back()) {
      std::fprintf(stderr, "float-bench-alloc: %s: %s\n", n.c_str(), err.c_str());
      return 1;
    }
  }
  const int nb = static_cast<int>(alloc.size());
  // Start at the hover solution (no rate bound for this one), then warm up every backend.
  AllocationResult r;
  alloc[0]->Allocate((Vec6() << 0, 0, kHoverFz, 0, 0, 0).finished(), INFINITY, &r);
  const Vec6 u_hover = r.u;
  const std::vector<Vec6> cmds = MakeCommands(steps, seed);
  for (auto& a : alloc) {
    a->Reset(u_hover);
    for (int k = 0; k < 200; ++k) a->Allocate(cmds[k % 100], kDt, &r);
    a->Reset(u_hover);
  }
  std::printf("model %s; %d steps at 100 Hz, backends interleaved, %s\n", model_path.c_str(), steps,
              own_state ? "each on its own trajectory" : "same previous command for all");
  std::printf("limits: eta [%.3g, %.3g] [%.3g, %.3g], deflection +-%.3g deg; rate %.3g /s, %.3g deg/s\n",
              cfg.limits.min[0], cfg.limits.max[0], cfg.limits.min[1], cfg.limits.max[1], cfg.limits.max[2],
              cfg.limits.rate[0], cfg.limits.rate[2]);

  std::vector<Stats> st(nb);
  for (auto& s : st) s.us.reserve(steps), s.cost.reserve(steps);
  std::vector<AllocationResult> res(nb);
  Vec6 u_shared = u_hover;
  std::vector<Vec6> prev_of_step(steps);
  for (int k = 0; k < steps; ++k) {
    prev_of_step[k] = u_shared;
    for (int j = 0; j < nb; ++j) {
      const int b = (j + k) % nb;
      if (!own_state) alloc[b]->Reset(u_shared);
      const auto t0 = Clock::now();
      alloc[b]->Allocate(cmds[k], kDt, &res[b]);
      st[b].us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    }
    double best = INFINITY;
    for (int b = 0; b < nb; ++b) best = std::min(best, res[b].cost);
    for (int b = 0; b < nb; ++b) {
      Stats& s = st[b];
      s.cost.push_back(res[b].cost);
      s.residual_sum += std::sqrt(res[b].cost);
      s.worse += res[b].cost > best * (1 + 1e-6) + 1e-10;
      s.iterations += res[b].iterations;
      switch (res[b].status) {
        case AllocStatus::kOk: ++s.ok; break;
        case AllocStatus::kSaturated: ++s.saturated; break;
        case AllocStatus::kDeadline: ++s.deadline; break;
        default: ++s.other;
      }
    }
    u_shared = res[0].u;
  }

  // CPU pass: the same problems, one backend at a time.
  std::vector<double> cpu_us(nb, 0.0);
  if (!own_state) {
    for (int b = 0; b < nb; ++b) {
      const double c0 = ThreadCpuSeconds();
      for (int k = 0; k < steps; ++k) {
        alloc[b]->Reset(prev_of_step[k]);
        alloc[b]->Allocate(cmds[k], kDt, &r);
      }
      cpu_us[b] = (ThreadCpuSeconds() - c0) / steps * 1e6;
    }
  }

  nlohmann::json doc;
  doc["steps"] = steps;
  doc["seed"] = seed;
  doc["state"] = own_state ? "own" : "shared";
  const double fast_mean = [&] {
    double m = 0;
    for (double v : st[0].us) m += v;
    return m / steps;
  }();
  std::printf("\n%-6s %9s %9s %9s %9s %13s %10s %9s %7s %6s %6s %6s %9s %9s\n", "backend", "mean_us", "p50_us",
              "p99_us", "max_us", "mean_residual", "frac_worse", "x_fast", "iter", "ok%", "sat%", "ddl%", "cpu_us",
              "cpu_x_fast");
  for (int b = 0; b < nb; ++b) {
    const Stats& s = st[b];
    double mean = 0;
    for (double v : s.us) mean += v;
    mean /= steps;
    const double p50 = Percentile(s.us, 0.5), p99 = Percentile(s.us, 0.99);
    const double mx = *std::max_element(s.us.begin(), s.us.end());
    const double frac = static_cast<double>(s.worse) / steps;
    std::printf("%-7s %9.2f %9.2f %9.2f %9.1f %13.5g %10.4f %9.1f %7.2f %6.1f %6.1f %6.1f %9.2f %9.1f\n",
                alloc[b]->name(), mean, p50, p99, mx, s.residual_sum / steps, frac, mean / fast_mean,
                static_cast<double>(s.iterations) / steps, 100.0 * s.ok / steps, 100.0 * s.saturated / steps,
                100.0 * s.deadline / steps, cpu_us[b], cpu_us[0] > 0 ? cpu_us[b] / cpu_us[0] : 0.0);
    doc["backends"][alloc[b]->name()] = {{"mean_us", mean},
                                         {"p50_us", p50},
                                         {"p99_us", p99},
                                         {"max_us", mx},
                                         {"mean_residual", s.residual_sum / steps},
                                         {"frac_worse", frac},
                                         {"time_ratio_to_fast", mean / fast_mean},
                                         {"mean_iterations", static_cast<double>(s.iterations) / steps},
                                         {"frac_ok", static_cast<double>(s.ok) / steps},
                                         {"frac_saturated", static_cast<double>(s.saturated) / steps},
                                         {"frac_deadline", static_cast<double>(s.deadline) / steps},
                                         {"cpu_mean_us", cpu_us[b]}};
  }
  std::printf("\nresidual: sqrt(sum_i w_i (model(u) - command)_i^2), weights [Fx Fy Fz Tx Ty Tz] = [%g %g %g %g %g %g]\n",
              cfg.weights[0], cfg.weights[1], cfg.weights[2], cfg.weights[3], cfg.weights[4], cfg.weights[5]);
  if (!json_path.empty()) {
    if (!WriteFileAtomically(json_path, doc.dump(2) + "\n", &err)) {
      std::fprintf(stderr, "float-bench-alloc: %s\n", err.c_str());
      return 1;
    }
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}
