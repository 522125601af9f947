// float-bench-sim: the flight simulator's real-time factor on the full 8-shape, per
// controller, with the allocator's wall-clock deadline as on the drone. The baseline in the
// same run is the truth plant alone (physics at 1 kHz, hover command, no controller): the
// ratio shows what the controller + allocator cost on top of the world.
//   float-bench-sim [--model data/model.json] [--params data/vehicle.json] [--repeat 3]
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>

#include "runtime/model/model_file.h"
#include "sim/flight/flight_sim.h"
#include "sim/flight/stand_in_allocator.h"

using namespace flt;

int main(int argc, char** argv) {
  CLI::App app{"float-bench-sim: real-time factor of float-sim on the 8-shape, per controller"};
  std::string model_path = "data/model.json", params_path = "data/vehicle.json", backend = "fast";
  int repeat = 3;
  app.add_option("--model", model_path, "wrench model")->capture_default_str();
  app.add_option("--params", params_path, "vehicle parameters")->capture_default_str();
  app.add_option("--backend", backend, "nonlinear backend: fast | ipopt")->capture_default_str();
  app.add_option("--repeat", repeat, "runs per controller (best is reported)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  ModelFile model;
  VehicleParams params;
  std::string err;
  if (!LoadModelFile(model_path, &model, &err) || !LoadVehicleParams(params_path, &params, &err)) {
    std::fprintf(stderr, "float-bench-sim: %s\n", err.c_str());
    return 1;
  }
  sim::Scenario sc;
  sim::MakeScenario("8-shape", sim::ScenarioOptions{}, &sc, &err);

  // Baseline: the plant alone over the same simulated time.
  double plant_best = 1e9;
  {
    WrenchModel wm;
    wm.Configure(model, &err);
    const Vec6 u0 = sim::HoverCommand(wm, params.mass_kg * params.gravity);
    for (int r = 0; r < repeat; ++r) {
      sim::PlantParams pp;
      sim::TruthPlant plant(pp);
      sim::BodyState s;
      s.p = Vec3(0, 0, 1);
      plant.Reset(s, u0);
      const auto t0 = std::chrono::steady_clock::now();
      const int n = static_cast<int>(sc.duration_s * 1000);
      for (int k = 0; k < n; ++k) plant.Step(u0, k * 1e-3, 1e-3);
      plant_best = std::min(plant_best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
  }
  std::printf("8-shape: %.1f s simulated, physics 1 kHz, control 100 Hz, nonlinear backend %s\n",
              sc.duration_s, backend.c_str());
  std::printf("  %-22s %10s %14s %14s %12s\n", "configuration", "wall_s", "real_time_x", "solve_us_mean", "vs_plant");
  std::printf("  %-22s %10.4f %14.0f %14s %12s\n", "plant only (baseline)", plant_best, sc.duration_s / plant_best, "--", "1.00");
  for (const char* name : kControllerNames) {
    ControllerKind kind;
    ParseControllerKind(name, &kind, &err);
    double best = 1e9, solve = 0;
    for (int r = 0; r < repeat; ++r) {
      sim::FlightOptions fo;
      fo.log = false;
      fo.deterministic_allocator = false;  // the drone's deadline
      fo.allocator = sim::DefaultAllocatorFactory(backend);
      sim::FlightResult res;
      if (!sim::RunFlight(sc, kind, params, model, fo, &res, &err)) {
        std::fprintf(stderr, "float-bench-sim: %s\n", err.c_str());
        return 1;
      }
      if (res.wall_s < best) {
        best = res.wall_s;
        solve = res.solve_us_mean;
      }
    }
    std::printf("  %-22s %10.4f %14.0f %14.1f %12.2f\n", name, best, sc.duration_s / best, solve, best / plant_best);
  }
  return 0;
}
