#include "runtime/alloc/allocator_base.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace flt {

bool AllocatorBase::ConfigureBase(const ModelFile& model, const AllocatorConfig& config, std::string* error) {
  configured_ = false;
  if (!model_.Configure(model, error)) return false;
  const ActuatorLimits& L = config.limits;
  for (int i = 0; i < 6; ++i) {
    const std::string who = std::string("limits of ") + kInputNames[i];
    if (!std::isfinite(L.min[i]) || !std::isfinite(L.max[i]) || !(L.min[i] < L.max[i])) {
      *error = who + ": need finite min < max (got " + std::to_string(L.min[i]) + ", " + std::to_string(L.max[i]) + ")";
      return false;
    }
    if (!(L.rate[i] > 0)) {
      *error = who + ": rate must be positive (inf for none)";
      return false;
    }
    if (!std::isfinite(config.weights[i]) || !(config.weights[i] > 0)) {
      *error = std::string("weight ") + std::to_string(i) + ": must be positive and finite";
      return false;
    }
    if (!(config.tolerance[i] > 0)) {
      *error = std::string("tolerance ") + std::to_string(i) + ": must be positive";
      return false;
    }
    if (!std::isfinite(config.failed_value[i])) {
      *error = std::string("failed_value of ") + kInputNames[i] + ": must be finite";
      return false;
    }
  }
  if (std::isnan(config.deadline_us)) {
    *error = "deadline_us must be a number (inf for none)";
    return false;
  }
  if (config.max_iterations < 1) {
    *error = "max_iterations must be at least 1";
    return false;
  }
  config_ = config;
  scale_ = L.max - L.min;
  fault_.fill(ActuatorFault::kNone);
  aux_ = nullptr;
  aux_n_ = -1;
  configured_ = true;
  Reset(0.5 * (L.min + L.max));
  return true;
}

void AllocatorBase::Reset(const Vec6& u0) noexcept {
  for (int i = 0; i < 6; ++i) {
    const double v = std::isfinite(u0[i]) ? u0[i] : 0.5 * (config_.limits.min[i] + config_.limits.max[i]);
    prev_[i] = std::clamp(v, config_.limits.min[i], config_.limits.max[i]);
  }
  OnReset();
}

AllocStatus AllocatorBase::SetFault(int actuator, ActuatorFault fault, double stuck_value) noexcept {
  if (!configured_) return AllocStatus::kNotConfigured;
  if (actuator < 0 || actuator >= 6) return AllocStatus::kInvalidCommand;
  if (fault == ActuatorFault::kStuck && !std::isfinite(stuck_value)) return AllocStatus::kInvalidCommand;
  fault_[actuator] = fault;
  stuck_[actuator] = fault == ActuatorFault::kStuck ? stuck_value : 0.0;
  return AllocStatus::kOk;
}

AllocStatus AllocatorBase::SetAuxiliary(const double* values, int n) noexcept {
  if (!configured_) return AllocStatus::kNotConfigured;
  if (n != model_.num_auxiliary() || (n > 0 && values == nullptr)) return AllocStatus::kMissingAuxiliary;
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(values[i])) return AllocStatus::kInvalidCommand;
  aux_ = values;
  aux_n_ = n;
  return AllocStatus::kOk;
}

AllocStatus AllocatorBase::Allocate(const Vec6& w_cmd, double dt, AllocationResult* out) noexcept {
  const auto t0 = std::chrono::steady_clock::now();
  out->requested = w_cmd;
  out->saturated.fill(0);
  out->iterations = 0;
  auto finish = [&](AllocStatus s) {
    out->status = s;
    out->solve_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    return s;
  };
  if (!configured_) {
    out->u = prev_;
    out->achieved.setZero();
    out->cost = 0;
    return finish(AllocStatus::kNotConfigured);
  }
  const ActuatorLimits& L = config_.limits;
  // Effective box: actuator bounds, rate bounds around the previous command, faults.
  Step step;
  step.w_cmd = w_cmd;
  step.t0 = t0;
  step.aux = model_.num_auxiliary() > 0 ? aux_ : nullptr;
  const bool dt_ok = dt >= 0 && !std::isnan(dt);
  for (int i = 0; i < 6; ++i) {
    const double reach = dt_ok ? L.rate[i] * dt : 0.0;  // inf*0 never happens: rate > 0, dt >= 0
    double lo = std::max(L.min[i], prev_[i] - reach), hi = std::min(L.max[i], prev_[i] + reach);
    if (std::isnan(lo) || std::isnan(hi)) lo = hi = prev_[i];
    if (lo > hi) lo = hi = prev_[i] < L.min[i] ? L.min[i] : L.max[i];
    if (fault_[i] == ActuatorFault::kFailed) lo = hi = config_.failed_value[i];
    if (fault_[i] == ActuatorFault::kStuck) lo = hi = stuck_[i];
    step.lo[i] = lo;
    step.hi[i] = hi;
    step.start[i] = std::clamp(prev_[i], lo, hi);
  }
  auto hold = [&](AllocStatus s) {
    out->u = step.start;
    Vec6 w;
    if (model_.Wrench(out->u.data(), step.aux, w.data()) == EvalStatus::kOk) out->achieved = w;
    else out->achieved.setZero();
    out->cost = 0;
    prev_ = out->u;
    return finish(s);
  };
  if (model_.num_auxiliary() > 0 && aux_n_ != model_.num_auxiliary()) return hold(AllocStatus::kMissingAuxiliary);
  if (!w_cmd.allFinite() || !dt_ok) return hold(AllocStatus::kInvalidCommand);

  const Outcome o = Solve(step);
  Vec6 u = o.u;
  for (int i = 0; i < 6; ++i) u[i] = std::clamp(std::isfinite(u[i]) ? u[i] : step.start[i], step.lo[i], step.hi[i]);
  out->u = u;
  out->iterations = o.iterations;
  Vec6 w = o.achieved;
  const bool reuse = o.has_achieved && u == o.u && w.allFinite();
  if (!reuse && (model_.Wrench(u.data(), step.aux, w.data()) != EvalStatus::kOk || !w.allFinite())) {
    out->achieved.setZero();
    out->cost = 0;
    prev_ = u;
    return finish(AllocStatus::kMissingAuxiliary);
  }
  out->achieved = w;
  const Vec6 e = w - w_cmd;
  out->cost = e.cwiseAbs2().dot(config_.weights);
  bool attained = true;
  for (int i = 0; i < 6; ++i) {
    attained = attained && std::abs(e[i]) <= config_.tolerance[i];
    if (fault_[i] != ActuatorFault::kNone || !(step.lo[i] < step.hi[i])) continue;
    const double eps = 1e-9 * scale_[i];
    if (u[i] <= step.lo[i] + eps) out->saturated[i] = -1;
    else if (u[i] >= step.hi[i] - eps) out->saturated[i] = 1;
  }
  prev_ = u;
  if (o.deadline_hit && !attained) return finish(AllocStatus::kDeadline);
  return finish(attained ? AllocStatus::kOk : AllocStatus::kSaturated);
}

}  // namespace flt
