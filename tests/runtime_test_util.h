#pragma once
// Shared by the runtime-loop tests: the loop flying a scenario in process against the
// flight simulator (sim/link), in simulated time.
#include <gtest/gtest.h>

#include <atomic>
#include <string>

#include "runtime/loop/runtime_loop.h"
#include "sim/link/sim_vehicle_link.h"
#include "tests/sim_test_model.h"

namespace flt::test {

struct LoopRun {
  sim::SimVehicleLink link;
  RuntimeLoop loop;
  LoopSummary summary;
  sim::Scenario scenario;
};

// Flies `scenario` (short variant) with `controller` through the runtime loop.
// `edit` adjusts the loop configuration (failsafe thresholds, allocator maker, ...).
template <typename Edit>
void FlyLoop(const std::string& scenario, const std::string& controller, const sim::SimLinkOptions& so,
             Edit edit, LoopRun* run, bool short_run = true) {
  ModelFile model;
  VehicleParams params;
  std::string err;
  ASSERT_TRUE(LoadSimTestInputs(&model, &params, &err)) << err;
  sim::ScenarioOptions opt;
  opt.short_run = short_run;
  ASSERT_TRUE(sim::MakeScenario(scenario, opt, &run->scenario, &err)) << err;
  LoopConfig c;
  ASSERT_TRUE(ParseControllerKind(controller, &c.kind, &err)) << err;
  c.params = params;
  c.model = model;
  c.allocator_deadline = false;  // as float-sim run: deterministic
  ASSERT_TRUE(sim::ScenarioTrajectory(run->scenario, params.control_rate_hz, &c.reference, &err)) << err;
  c.params.failsafe.end_action = FailsafeAction::kMotorsOff;  // compare the reference window only
  edit(&c);
  ASSERT_TRUE(run->link.Configure(run->scenario, c.params, model, so, &err)) << err;
  ASSERT_TRUE(run->loop.Configure(c, &run->link, &run->link, &err)) << err;
  run->summary = run->loop.Run();
}

}  // namespace flt::test
