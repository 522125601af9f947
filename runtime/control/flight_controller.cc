#include "runtime/control/flight_controller.h"

namespace flt {

bool ParseControllerKind(const std::string& name, ControllerKind* out, std::string* error) {
  ControllerKind k;
  k.name = name;
  if (name == "lca") {
  } else if (name == "l1-lca") {
    k.l1 = true;
  } else if (name == "nlca") {
    k.nonlinear = true;
  } else if (name == "proposed") {
    k.l1 = true;
    k.nonlinear = true;
  } else {
    *error = "unknown controller '" + name + "' (choose lca, l1-lca, nlca or proposed)";
    return false;
  }
  *out = k;
  return true;
}

bool FlightController::Configure(const ControllerKind& kind, const VehicleParams& params,
                                 std::unique_ptr<Allocator> allocator, std::string* error) {
  configured_ = false;
  if (!allocator) {
    *error = "controller '" + kind.name + "' needs an allocator";
    return false;
  }
  kind_ = kind;
  params_ = params;
  dt_ = 1.0 / params.control_rate_hz;
  geo_.Configure(params);
  l1_.Configure(params);
  alloc_ = std::move(allocator);
  configured_ = true;
  return true;
}

void FlightController::Reset(const ControlState& x, const Vec6& u0) noexcept {
  geo_.Reset();
  l1_.Reset(x);
  sat_ = {};
  if (alloc_) alloc_->Reset(u0);
}

AllocStatus FlightController::SetAuxiliary(const double* values, int n) noexcept {
  if (!alloc_) return AllocStatus::kNotConfigured;
  return alloc_->SetAuxiliary(values, n);
}

ControlStatus FlightController::Step(const ControlState& x, const ControlReference& r,
                                     ControlOutput* out) noexcept {
  if (!configured_) return out->status = ControlStatus::kNotConfigured;
  ControlStatus s = geo_.Step(x, r, sat_, &out->w_d);
  if (s != ControlStatus::kOk) return out->status = s;  // previous command stays in force
  out->attitude_error = geo_.last_attitude_error();
  Vec6 w_l1 = Vec6::Zero();
  if (kind_.l1) {
    s = l1_.Update(x, &w_l1);
    if (s != ControlStatus::kOk) return out->status = s;
    out->sigma_hat = l1_.sigma_hat();
  } else {
    out->sigma_hat.setZero();
  }
  out->w_c = out->w_d + w_l1;
  const AllocStatus as = alloc_->Allocate(out->w_c, dt_, &out->alloc);
  if (kind_.l1) {
    bool saturated = false;
    for (int8_t v : out->alloc.saturated) saturated = saturated || v != 0;
    const auto mode = params_.l1.predictor_input;
    const bool achieved = mode == PredictorInput::kAchieved ||
                          (mode == PredictorInput::kAchievedWhenSaturated && saturated);
    l1_.Propagate(x, achieved ? out->alloc.achieved : out->w_c);
  }
  // Torque channels the allocator could not deliver: anti-windup for the next rate PID step.
  // 1e-3 N*m is ~1% of the roll/pitch authority, far above the solver's convergence tolerance.
  for (int i = 0; i < 3; ++i) {
    const double d = out->alloc.requested[3 + i] - out->alloc.achieved[3 + i];
    sat_[i] = d > 1e-3 ? 1 : (d < -1e-3 ? -1 : 0);
  }
  switch (as) {
    case AllocStatus::kOk: s = ControlStatus::kOk; break;
    case AllocStatus::kSaturated:
    case AllocStatus::kDeadline: s = ControlStatus::kAllocatorLimited; break;
    default: s = ControlStatus::kAllocatorError; break;
  }
  return out->status = s;
}

}  // namespace flt
