#pragma once
// The controller the drone runs: geometric control -> (optional) L1 compensation -> allocator.
// Four configurations of the paper, by name, sharing gains within a comparison:
//   "lca"       geometric + linear allocation
//   "l1-lca"    geometric + L1 + linear allocation
//   "nlca"      geometric + nonlinear (model-based) allocation
//   "proposed"  geometric + L1 + nonlinear allocation
// Configure() may allocate; Step() never allocates, never throws and returns a status.
// The allocator's saturation report drives the rate PID's anti-windup (torque channels whose
// achieved value differs from the requested one) and the L1 predictor's input
// (l1.predictor_input in vehicle.json):
//   "achieved"                 always the allocator's achieved (model-predicted) wrench;
//   "requested"                always w_c, as in the paper's predictor equation;
//   "achieved-when-saturated"  (default) achieved while any actuator sits on a bound, else w_c.
// Why not always "achieved": for the linear allocator the identified model's prediction at u
// differs from w_c even unsaturated (that is the linear model's error), and feeding it hides
// exactly that allocation error from L1, which the paper counts as part of sigma. Feeding w_c
// while saturated instead makes L1 learn the saturation as a disturbance and wind up.
#include <memory>
#include <string>

#include "runtime/alloc/allocator.h"
#include "runtime/control/l1_adaptive.h"

namespace flt {

struct ControllerKind {
  std::string name;
  bool l1 = false;
  bool nonlinear = false;  // nonlinear (model-based) allocation; else the linear baseline
};
// Fails (false, *error lists the valid names) for an unknown configuration name.
bool ParseControllerKind(const std::string& name, ControllerKind* out, std::string* error);
inline constexpr const char* kControllerNames[] = {"lca", "l1-lca", "nlca", "proposed"};

struct ControlOutput {
  Vec6 w_d = Vec6::Zero();        // nominal wrench of the geometric controller
  Vec6 sigma_hat = Vec6::Zero();  // L1 estimate (unfiltered)
  Vec6 w_c = Vec6::Zero();        // command sent to the allocator (w_d - C(s) sigma_hat)
  AllocationResult alloc;         // u, requested/achieved wrench, saturation, solver figures
  Vec3 attitude_error = Vec3::Zero();
  ControlStatus status = ControlStatus::kNotConfigured;
};

class FlightController {
 public:
  // Takes ownership of the allocator (built for the kind by the caller, e.g. MakeAllocator).
  bool Configure(const ControllerKind& kind, const VehicleParams& params,
                 std::unique_ptr<Allocator> allocator, std::string* error);
  // Clears integrators and estimates; starts the allocator at u0 and the predictor at x.
  void Reset(const ControlState& x, const Vec6& u0) noexcept;
  ControlStatus Step(const ControlState& x, const ControlReference& r, ControlOutput* out) noexcept;
  // Current auxiliary values for an extended model (see Allocator::SetAuxiliary).
  AllocStatus SetAuxiliary(const double* values, int n) noexcept;

  const ControllerKind& kind() const { return kind_; }
  Allocator* allocator() { return alloc_.get(); }

 private:
  ControllerKind kind_;
  VehicleParams params_;
  GeometricController geo_;
  L1Adaptive l1_;
  std::unique_ptr<Allocator> alloc_;
  std::array<int8_t, 3> sat_{};
  double dt_ = 0.01;
  bool configured_ = false;
};

}  // namespace flt
