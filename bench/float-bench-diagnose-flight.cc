// float-bench-diagnose-flight: the battery of diagnose-flight (ident/diagnose/flight_battery.h).
// Flights that each change one plant key by a random size (1 to 10 times the size at which it
// first matters for that flight), in a random scenario and seed, logged as a vehicle logs (the
// estimator's state), each diagnosed as `float-ident diagnose-flight` does and scored; clean
// flights too. Prints one line per flight (--verbose) and the table per kind, and checks the
// goals: confidently wrong at most 2 % of the effect flights and none of the clean flights;
// right or ambiguous with the truth at least 90 % per kind for effects 3 times the floor or more
// (on the clean flight and as flown: BatteryFlight::seen_ratio).
//   float-bench-diagnose-flight [--flights N] [--clean N] [--seed S] [--kinds SUBSTRING] [--short]
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>

#include "ident/diagnose/flight_battery.h"

using namespace flt;
using diagnose::BatteryOutcome;

int main(int argc, char** argv) {
  CLI::App app{"The battery of float-ident diagnose-flight: one plant key changed per flight, scored"};
  int flights = 10, clean = 20;
  uint64_t seed = 2026;
  std::string only, source = FLOAT_SOURCE_DIR;
  bool short_run = false, verbose = false, reports = false;
  app.add_option("--flights", flights, "flights per kind")->capture_default_str();
  app.add_option("--clean", clean, "clean flights (nothing changed)")->capture_default_str();
  app.add_option("--seed", seed, "the battery's seed (draws of scenario, flight seed, size, sign)")->capture_default_str();
  app.add_option("--kinds", only, "only the kinds whose key contains this");
  app.add_option("--source", source, "the source tree (data/model.json, vehicle.json, plant.json)")->capture_default_str();
  app.add_flag("--short", short_run, "the scenarios' short variants");
  app.add_flag("-v,--verbose", verbose, "one line per flight");
  app.add_flag("--reports", reports, "with -v: each flight's diagnosis as float-ident prints it, with its notes");
  CLI11_PARSE(app, argc, argv);

  diagnose::BatteryInputs in;
  std::string err;
  if (!diagnose::LoadBatteryInputs(source, &in, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  in.short_run = short_run;
  std::vector<diagnose::BatteryKind> kinds;
  if (clean > 0) kinds.push_back({});
  for (const auto& k : diagnose::BatteryKinds())
    if (only.empty() || k.key.find(only) != std::string::npos) kinds.push_back(k);
  const auto t0 = std::chrono::steady_clock::now();
  diagnose::BatteryRng rng(seed);
  constexpr int kOutcomes = 8;
  struct Row {
    int n = 0, skipped = 0, big = 0, big_ok = 0;
    int count[kOutcomes] = {};
  };
  std::vector<Row> rows(kinds.size());
  int done = 0;
  const int total = static_cast<int>(kinds.size() - (clean > 0)) * flights + clean;
  for (size_t ki = 0; ki < kinds.size(); ++ki) {
    const int n = kinds[ki].key.empty() ? clean : flights;
    for (int f = 0; f < n; ++f) {
      const std::vector<std::string> scenarios = rng.Scenarios();
      const uint64_t fseed = 1 + static_cast<uint64_t>(rng.Uniform() * 1e6);
      const double u = rng.Uniform(), su = rng.Uniform();
      diagnose::BatteryFlight b;
      if (!diagnose::RunBatteryFlight(in, kinds[ki], scenarios, fseed, u, su, &b, &err)) {
        std::fprintf(stderr, "%s\n", err.c_str());
        return 1;
      }
      ++done;
      Row& r = rows[ki];
      if (b.skipped) {
        ++r.skipped;
        if (verbose) std::printf("%-26s skipped: %s\n", b.kind.c_str(), b.named.empty() ? "matters in no scenario" : b.named.c_str());
        continue;
      }
      ++r.n;
      ++r.count[static_cast<int>(b.outcome)];
      if (std::min(b.ratio, b.seen_ratio) >= 3) {
        ++r.big;
        r.big_ok += b.outcome == BatteryOutcome::kRight || b.outcome == BatteryOutcome::kAmbiguousRight;
      }
      if (verbose)
        std::printf("%-26s %-17s seed %6llu size %+10.4g (%4.1fx the floor, %4.1fx as flown): %-27s %s\n", b.kind.c_str(),
                    b.scenario.c_str(), static_cast<unsigned long long>(b.seed), b.size, b.ratio, b.seen_ratio,
                    diagnose::BatteryOutcomeName(b.outcome), b.named.c_str());
      if (verbose && reports) std::printf("%s\n", b.report.c_str());
      else
        std::fprintf(stderr, "\r%d/%d flights", done, total);
      std::fflush(stdout);
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "\n");
  std::printf("\n%-26s %5s %5s %6s %6s %6s %6s %6s %6s %6s %6s   %s\n", "kind", "n", ">=3x", "right", "amb+", "sizeoff", "missed", "unexpl",
              "amb-", "WRONG", "skip", "right or amb+ at >=3x");
  Row all;
  int effect_n = 0, effect_wrong = 0, clean_wrong = 0;
  bool goal_kinds = true;
  for (size_t ki = 0; ki < kinds.size(); ++ki) {
    const Row& r = rows[ki];
    const int* c = r.count;
    using O = BatteryOutcome;
    auto at = [&](O o) { return c[static_cast<int>(o)]; };
    const std::string name = kinds[ki].key.empty() ? "clean (nothing: right)" : kinds[ki].key;
    std::printf("%-26s %5d %5d %6d %6d %6d %6d %6d %6d %6d %6d   ", name.c_str(), r.n, r.big,
                kinds[ki].key.empty() ? at(O::kNothing) : at(O::kRight), at(O::kAmbiguousRight), at(O::kSizeOff), at(O::kMissed),
                at(O::kUnexplained), at(O::kAmbiguousWrong), at(O::kWrong), r.skipped);
    if (r.big) std::printf("%d/%d = %.0f %%", r.big_ok, r.big, 100.0 * r.big_ok / r.big);
    std::printf("\n");
    if (kinds[ki].key.empty()) {
      clean_wrong += at(O::kWrong);
    } else {
      effect_n += r.n, effect_wrong += at(O::kWrong);
      if (r.big && r.big_ok < 0.9 * r.big) goal_kinds = false;
    }
  }
  std::printf("\nconfidently wrong: %d of %d effect flights (%.1f %%; goal <= 2 %%), %d of %d clean flights (goal 0)\n", effect_wrong,
              effect_n, effect_n ? 100.0 * effect_wrong / effect_n : 0.0, clean_wrong, rows.empty() || kinds[0].key.empty() ? rows[0].n : 0);
  std::printf("right or ambiguous with the truth >= 90 %% for effects >= 3x the floor, every kind: %s\n", goal_kinds ? "yes" : "NO");
  std::printf("wall %.0f s (%s scenarios, seed %llu)\n", wall, short_run ? "short" : "full", static_cast<unsigned long long>(seed));
  return 0;
}
