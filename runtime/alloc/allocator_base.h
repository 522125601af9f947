#pragma once
// What every backend shares (allocator.h is the public contract): the model, the weights, the
// fault table and the previous command; per step the effective box
//   lo_i = max(min_i, u_prev_i - rate_i*dt),  hi_i = min(max_i, u_prev_i + rate_i*dt)
// (actuator bounds win when the two do not intersect), with a failed actuator fixed at
// config.failed_value and a stuck one at its value; then the backend's Solve() and the
// bookkeeping of the result (clip to the box, achieved wrench, cost, saturation, status).
// Backends implement Solve(); everything here is allocation-free after Configure().
#include <array>
#include <chrono>
#include <string>

#include "runtime/alloc/allocator.h"

namespace flt {

class AllocatorBase : public Allocator {
 public:
  AllocStatus Allocate(const Vec6& w_cmd, double dt, AllocationResult* out) noexcept final;
  void Reset(const Vec6& u0) noexcept override;
  AllocStatus SetFault(int actuator, ActuatorFault fault, double stuck_value) noexcept override;
  AllocStatus SetAuxiliary(const double* values, int n) noexcept override;

  const WrenchModel& model() const { return model_; }
  const AllocatorConfig& config() const { return config_; }

 protected:
  struct Step {
    Vec6 w_cmd, lo, hi, start;  // start: previous command, clipped into [lo, hi]
    const double* aux;
    std::chrono::steady_clock::time_point t0;  // when Allocate() was entered
  };
  struct Outcome {
    Vec6 u;
    int iterations = 0;
    bool deadline_hit = false;
    bool has_achieved = false;  // `achieved` holds the model's wrench at u (saves an evaluation)
    Vec6 achieved = Vec6::Zero();
  };
  // Validates the config against the model (may allocate); call from the backend's factory.
  bool ConfigureBase(const ModelFile& model, const AllocatorConfig& config, std::string* error);
  virtual Outcome Solve(const Step& step) noexcept = 0;
  // Called by Reset() after the previous command is set (backend warm-start state).
  virtual void OnReset() noexcept {}

  WrenchModel model_;
  AllocatorConfig config_;
  Vec6 scale_ = Vec6::Ones();  // actuator ranges, for the solvers' conditioning

 private:
  bool configured_ = false;
  Vec6 prev_ = Vec6::Zero();
  std::array<ActuatorFault, 6> fault_{};
  Vec6 stuck_ = Vec6::Zero();
  const double* aux_ = nullptr;
  int aux_n_ = -1;
};

}  // namespace flt
