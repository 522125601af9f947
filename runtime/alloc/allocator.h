#pragma once
// Control allocation: from a commanded body wrench w_c = [Fx Fy Fz Tx Ty Tz] (N, N*m) to
// actuator commands u = [eta1 eta2 theta1 theta2 delta1 delta2] (fraction, deg), within
// actuator bounds and per-step rate bounds.
//
// Real-time contract (DEVELOPERS.md, "How we work"): Configure()/Make*() may allocate and
// report errors with a message; Allocate(), Reset() and SetFault() never allocate, never throw
// and always return a status. The result always holds a u within bounds, and both the
// requested and the achieved wrench (model-predicted at u), so the controller can see
// saturation (as in PX4's control allocator).
#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "runtime/model/wrench_model.h"

namespace flt {

enum class AllocStatus : uint8_t {
  kOk = 0,            // achieved == requested within tolerance
  kSaturated,         // command not attainable: best achievable by the weights; see saturated[]
  kInvalidCommand,    // NaN/Inf in the command: refused, previous u held (clipped to bounds)
  kMissingAuxiliary,  // the model needs auxiliary values that were not supplied
  kDeadline,          // iteration budget or deadline hit; u is the best iterate (within bounds)
  kNotConfigured,
};
const char* ToString(AllocStatus s);

enum class ActuatorFault : uint8_t { kNone = 0, kFailed, kStuck };

struct ActuatorLimits {
  Vec6 min;        // lower bounds (fraction / deg)
  Vec6 max;        // upper bounds
  Vec6 rate;       // largest change per second (motor ramp, servo slew); inf = none
};

struct AllocatorConfig {
  ActuatorLimits limits;
  // Weights of the squared wrench error: by default Fz and the roll/pitch torques are kept
  // first, lateral force and yaw give way first when the command is not attainable.
  Vec6 weights = (Vec6() << 1.0, 1.0, 10.0, 100.0, 100.0, 30.0).finished();
  double deadline_us = 500.0;   // fast backend: stop iterating after this (best iterate kept)
  int max_iterations = 30;
  // |achieved - requested| per axis (N, N*m) within which a command counts as attained (kOk).
  Vec6 tolerance = (Vec6() << 1e-4, 1e-4, 1e-4, 1e-5, 1e-5, 1e-5).finished();
  // Where a failed actuator is held (removed from the optimisation): motor off, surface centred.
  Vec6 failed_value = Vec6::Zero();
};

struct AllocationResult {
  Vec6 u = Vec6::Zero();
  Vec6 requested = Vec6::Zero();
  Vec6 achieved = Vec6::Zero();
  std::array<int8_t, 6> saturated{};  // -1 at lower bound, +1 at upper, 0 free (rate bounds count)
  AllocStatus status = AllocStatus::kNotConfigured;
  double cost = 0;        // weighted squared wrench error at u
  int iterations = 0;
  double solve_us = 0;    // wall time of the solve
};

class Allocator {
 public:
  virtual ~Allocator() = default;
  virtual const char* name() const = 0;
  // One allocation step; dt (s) is the time since the previous step (rate bounds).
  virtual AllocStatus Allocate(const Vec6& w_cmd, double dt, AllocationResult* out) noexcept = 0;
  // Sets the warm start / previous command (e.g. hover) and clears internal state.
  virtual void Reset(const Vec6& u0) noexcept = 0;
  virtual AllocStatus SetFault(int actuator, ActuatorFault fault, double stuck_value) noexcept = 0;
  // Current values of the model's auxiliary variables (extended models); n must equal
  // model.num_auxiliary(). The pointer must stay valid until the next call.
  virtual AllocStatus SetAuxiliary(const double* values, int n) noexcept = 0;
};

// Backends by name: "lca" (closed-form linear baseline), "fast" (in-house projected
// Gauss-Newton/LM, default), "ipopt" (Ipopt through its C++ TNLP interface, warm-started).
// The lca backend needs the coefficients of a linear fit of the same bench data: the model
// file's top-level "linear_baseline" (ident/fit/linear_baseline.h); without it, it is refused
// with an error, and the fast backend restarts from the box centre instead of the lca answer.
// Faults: a failed actuator is held at config.failed_value, a stuck one at its stuck value;
// both are removed from the optimisation (their saturated[] entry stays 0).
std::unique_ptr<Allocator> MakeAllocator(const std::string& backend, const ModelFile& model,
                                         const AllocatorConfig& config, std::string* error);

// Default limits: throttle and deflection ranges the model was fitted on (seen ranges of its
// inputs), servo slew 300 deg/s, motor ramp 5 /s.
ActuatorLimits DefaultLimits(const ModelFile& model);

}  // namespace flt
