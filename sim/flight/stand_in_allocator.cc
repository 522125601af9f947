#include "sim/flight/stand_in_allocator.h"

#include <Eigen/Dense>
#include <cmath>
#include <limits>

namespace flt::sim {
namespace {

class StandIn : public Allocator {
 public:
  StandIn(bool nonlinear, const WrenchModel& m, const AllocatorConfig& c)
      : nonlinear_(nonlinear), model_(m), cfg_(c) {
    u_prev_ = HoverCommand(m, 18.1);
    Linearise(u_prev_);
  }
  const char* name() const override { return nonlinear_ ? "stand-in-nonlinear" : "stand-in-linear"; }

  AllocStatus Allocate(const Vec6& w_cmd, double dt, AllocationResult* out) noexcept override {
    out->requested = w_cmd;
    if (!w_cmd.allFinite()) {
      out->u = u_prev_;
      out->status = AllocStatus::kInvalidCommand;
      return out->status;
    }
    Vec6 lo = cfg_.limits.min, hi = cfg_.limits.max;
    for (int i = 0; i < 6; ++i) {
      if (std::isfinite(cfg_.limits.rate[i])) {
        lo[i] = std::max(lo[i], u_prev_[i] - cfg_.limits.rate[i] * dt);
        hi[i] = std::min(hi[i], u_prev_[i] + cfg_.limits.rate[i] * dt);
      }
    }
    const Mat6 W = cfg_.weights.asDiagonal();
    Vec6 u = u_prev_;
    Vec6 w;
    int it = 0;
    if (!nonlinear_) {
      u = (u0_ + pinv_ * (w_cmd - w0_)).cwiseMax(lo).cwiseMin(hi);
      w = w0_ + A_ * (u - u0_);
    } else {
      Mat6 J;
      for (it = 0; it < cfg_.max_iterations && it < 8; ++it) {
        model_.WrenchJacobian(u, nullptr, &w, &J);
        const Vec6 r = w_cmd - w;
        // Levenberg-Marquardt step, scaled by the input ranges (throttle vs degrees).
        Mat6 H = J.transpose() * W * J;
        for (int i = 0; i < 6; ++i) H(i, i) += 1e-6 * (1.0 + H(i, i));
        const Vec6 du = H.ldlt().solve(J.transpose() * W * r);
        const Vec6 un = (u + du).cwiseMax(lo).cwiseMin(hi);
        const double step = (un - u).cwiseAbs().maxCoeff();
        u = un;
        if (step < 1e-6) break;
      }
      model_.Wrench(u.data(), static_cast<const double*>(nullptr), w.data());
    }
    out->u = u;
    out->achieved = w;
    out->iterations = it;
    out->solve_us = 0;
    const Vec6 e = w - w_cmd;
    out->cost = e.dot(W * e);
    for (int i = 0; i < 6; ++i)
      out->saturated[i] = u[i] <= lo[i] + 1e-9 ? -1 : (u[i] >= hi[i] - 1e-9 ? 1 : 0);
    // "achieved == requested within tolerance": 1% of a newton / 1e-3 N*m weighted scale.
    out->status = out->cost < 1e-4 ? AllocStatus::kOk : AllocStatus::kSaturated;
    u_prev_ = u;
    return out->status;
  }
  void Reset(const Vec6& u0) noexcept override { u_prev_ = u0; }
  AllocStatus SetFault(int, ActuatorFault, double) noexcept override { return AllocStatus::kOk; }
  AllocStatus SetAuxiliary(const double*, int n) noexcept override {
    return n == 0 ? AllocStatus::kOk : AllocStatus::kMissingAuxiliary;
  }

 private:
  void Linearise(const Vec6& u0) {
    u0_ = u0;
    model_.WrenchJacobian(u0, nullptr, &w0_, &A_);
    pinv_ = A_.completeOrthogonalDecomposition().pseudoInverse();
  }
  bool nonlinear_;
  WrenchModel model_;
  AllocatorConfig cfg_;
  Vec6 u_prev_, u0_, w0_;
  Mat6 A_, pinv_;
};

}  // namespace

Vec6 HoverCommand(const WrenchModel& model, double fz, const double* aux) {
  // Equal throttles by bisection on Fz, then trim eta2 - eta1 for zero yaw torque (Newton).
  Vec6 u = Vec6::Zero();
  for (int pass = 0; pass < 20; ++pass) {
    Vec6 w;
    Mat6 J;
    u[0] = std::clamp(u[0], 0.0, 1.0);
    if (u[0] == 0) u << 0.5, 0.5, 0, 0, 0, 0;
    if (model.WrenchJacobian(u, aux, &w, &J) != EvalStatus::kOk) return (Vec6() << 0.5, 0.5, 0, 0, 0, 0).finished();
    Eigen::Matrix2d A;
    A << J(2, 0), J(2, 1), J(5, 0), J(5, 1);
    const Eigen::Vector2d r(fz - w[2], -w[5]);
    const Eigen::Vector2d d = A.fullPivLu().solve(r);
    u[0] += d[0];
    u[1] += d[1];
  }
  return u;
}

std::unique_ptr<Allocator> MakeStandInAllocator(const std::string& kind, const ModelFile& model,
                                                const AllocatorConfig& config, std::string* error) {
  WrenchModel m;
  if (!m.Configure(model, error)) return nullptr;
  if (m.num_auxiliary() > 0) {
    *error = "the stand-in allocators do not take auxiliary channels; fly this model with the lca/fast/ipopt "
             "backends (lca needs the model's \"linear_baseline\": refit with float-ident fit)";
    return nullptr;
  }
  if (kind != "linear" && kind != "nonlinear") {
    *error = "stand-in allocator is 'linear' or 'nonlinear', not '" + kind + "'";
    return nullptr;
  }
  return std::make_unique<StandIn>(kind == "nonlinear", m, config);
}

}  // namespace flt::sim
