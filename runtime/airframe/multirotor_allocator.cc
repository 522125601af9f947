#include "runtime/airframe/multirotor_allocator.h"

#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>

namespace flt {
namespace {

constexpr int kN = kMaxAirframeActuators;
using VecN = Eigen::Matrix<double, kN, 1>;
using Mat4N = Eigen::Matrix<double, 4, kN>;
using MatN4 = Eigen::Matrix<double, kN, 4>;

class MultirotorAllocator final : public Allocator {
 public:
  bool Configure(const Airframe& af, const MultirotorAllocatorConfig& cfg, std::string* error) {
    af_ = af;
    cfg_ = cfg;
    n_ = static_cast<int>(af.rotors.size());
    name_ = n_ == 4 ? "quad-x" : "multirotor";
    if (!af.surfaces.empty()) return Refuse(error, "the airframe has control surfaces: the multirotor allocator handles rotors only");
    if (n_ < 4 || n_ > kN) return Refuse(error, "needs 4 to 6 rotors, the airframe has " + std::to_string(n_));
    if (af.num_actuators() != n_) return Refuse(error, "every rotor needs its own command (two rotors share one)");
    for (const auto& r : af.rotors)
      if (!r.thrust.loaded() || (!std::isfinite(r.torque_per_thrust_m) && !r.torque.loaded()))
        return Refuse(error, "rotor '" + r.name + "': its maps are not loaded (LoadAirframeMaps)");
    uses_vbat_ = af.uses_vbat();
    vbat_nominal_ = std::isfinite(cfg.vbat_nominal) ? cfg.vbat_nominal : af.nominal_vbat();
    if (!std::isfinite(vbat_nominal_)) vbat_nominal_ = 0.0;
    const double t_rotor = cfg.hover_thrust_n > 0 ? cfg.hover_thrust_n / n_ : 0.0;
    const Eigen::Matrix<double, 6, Eigen::Dynamic> B = RotorEffectiveness(af, cfg.com, t_rotor, vbat_nominal_);
    B6_.setZero();
    B6_.leftCols(n_) = B;
    B4_.setZero();
    B4_.row(0) = B6_.row(2);
    B4_.bottomRows<3>() = B6_.bottomRows<3>();
    for (int i = 0; i < n_; ++i) rotor_of_[af.rotors[i].actuator] = i;
    active_.setOnes();
    active_.tail(kN - n_).setZero();
    if (!UpdatePinv()) return Refuse(error, "the rotors cannot make thrust and three independent torques (rank < 4)");
    configured_ = true;
    return true;
  }

  const char* name() const override { return name_; }

  void Reset(const Vec6& u0) noexcept override { prev_ = u0; }

  AllocStatus SetFault(int actuator, ActuatorFault fault, double stuck_value) noexcept override {
    if (!configured_) return AllocStatus::kNotConfigured;
    if (actuator < 0 || actuator >= n_) return AllocStatus::kInvalidCommand;
    fault_[actuator] = fault;
    stuck_[actuator] = stuck_value;
    const int i = rotor_of_[actuator];
    active_[i] = fault == ActuatorFault::kNone ? 1.0 : 0.0;
    UpdatePinv();  // rank-deficient after a failure: the least-squares solution of the rest
    return AllocStatus::kOk;
  }

  AllocStatus SetAuxiliary(const double* values, int n) noexcept override {
    if (n != (uses_vbat_ ? 1 : 0)) return AllocStatus::kMissingAuxiliary;
    aux_ = values;
    return AllocStatus::kOk;
  }

  AllocStatus Allocate(const Vec6& w, double /*dt*/, AllocationResult* out) noexcept override {
    const auto t0 = std::chrono::steady_clock::now();
    out->requested = w;
    out->iterations = 0;
    if (!configured_) return out->status = AllocStatus::kNotConfigured;
    if (!w.allFinite()) return Hold(out, AllocStatus::kInvalidCommand);
    if (uses_vbat_ && aux_ == nullptr) return Hold(out, AllocStatus::kMissingAuxiliary);
    const double vbat = uses_vbat_ ? aux_[0] : vbat_nominal_;
    if (!std::isfinite(vbat)) return Hold(out, AllocStatus::kMissingAuxiliary);
    // Bounds per rotor; fixed (failed or stuck) rotors' thrust taken off the command.
    VecN lo = VecN::Zero(), hi = VecN::Zero(), fixed = VecN::Zero();
    for (int i = 0; i < n_; ++i) {
      const AirframeRotor& r = af_.rotors[i];
      const ActuatorFault f = fault_[r.actuator];
      if (f != ActuatorFault::kNone) {
        const double u = f == ActuatorFault::kFailed ? cfg_.failed_value[r.actuator] : stuck_[r.actuator];
        fixed[i] = r.Thrust(std::clamp(u, 0.0, 1.0), vbat);
        continue;
      }
      lo[i] = r.Thrust(r.thrust.eta_floor, vbat);
      hi[i] = r.Thrust(1.0, vbat);
    }
    Eigen::Vector4d w4(w[2], w[3], w[4], w[5]);
    w4 -= B4_ * fixed;
    // The three parts of the unconstrained answer, each linear in its command.
    const VecN c0 = P_.col(0) * w4[0];
    const VecN c1 = P_.col(1) * w4[1] + P_.col(2) * w4[2];
    const VecN c2 = P_.col(3) * w4[3];
    VecN e = P_.col(0);  // thrust per newton of collective
    // 1. Collective + roll/pitch, shifting the collective (along e) into the bounds, scaling
    // roll/pitch down when no shift fits.
    VecN t = c0 + c1;
    double shift = 0;
    if (!ShiftInto(t, e, lo, hi, &shift)) {
      double a = 0, b = 1;  // a: roll/pitch share that fits, b: one that does not
      for (int k = 0; k < 30; ++k) {
        const double m = 0.5 * (a + b);
        double s = 0;
        (ShiftInto(c0 + m * c1, e, lo, hi, &s) ? a : b) = m;
        ++out->iterations;
      }
      t = c0 + a * c1;
      if (!ShiftInto(t, e, lo, hi, &shift)) shift = 0;
    }
    t += shift * e;
    // 2. Yaw, scaled down to what the bounds leave.
    double s2 = 1;
    for (int i = 0; i < n_; ++i) {
      if (active_[i] == 0 || c2[i] == 0) continue;
      const double room = c2[i] > 0 ? hi[i] - t[i] : lo[i] - t[i];
      s2 = std::min(s2, std::max(0.0, room / c2[i]));
    }
    t += s2 * c2;
    // Commands through the inverse thrust maps.
    out->saturated = {};
    Vec6 u = Vec6::Zero();
    VecN thrust = fixed;
    for (int i = 0; i < n_; ++i) {
      const AirframeRotor& r = af_.rotors[i];
      const int a = r.actuator;
      if (active_[i] == 0) {
        u[a] = fault_[a] == ActuatorFault::kFailed ? cfg_.failed_value[a] : stuck_[a];
        continue;
      }
      const double ti = std::clamp(t[i], lo[i], hi[i]);
      u[a] = InverseThrust(r, ti, vbat);
      thrust[i] = r.Thrust(u[a], vbat);
      const double tol = 1e-9 + 1e-7 * hi[i];
      if (t[i] <= lo[i] + tol) out->saturated[a] = -1;
      else if (t[i] >= hi[i] - tol) out->saturated[a] = 1;
    }
    out->u = u;
    out->achieved = B6_ * thrust;
    const Vec6 err = out->achieved - w;
    out->cost = 0;
    bool attained = true;
    for (int k = 2; k < 6; ++k) {
      out->cost += err[k] * err[k];
      attained = attained && std::abs(err[k]) <= cfg_.tolerance[k];
    }
    prev_ = u;
    out->solve_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    return out->status = attained ? AllocStatus::kOk : AllocStatus::kSaturated;
  }

 private:
  static bool Refuse(std::string* error, const std::string& why) {
    *error = "multirotor allocator: " + why;
    return false;
  }

  AllocStatus Hold(AllocationResult* out, AllocStatus s) noexcept {
    out->u = prev_;
    out->achieved.setZero();
    out->saturated = {};
    return out->status = s;
  }

  // The pseudo-inverse of the active rotors' columns (fixed-size: no allocation).
  bool UpdatePinv() noexcept {
    Mat4N Ba = B4_;
    for (int i = 0; i < kN; ++i) Ba.col(i) *= active_[i];
    Eigen::JacobiSVD<Mat4N> svd(Ba, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector4d sv = svd.singularValues();
    const double tol = 1e-9 * std::max(sv[0], 1e-300);
    Eigen::Matrix<double, kN, 4> Sinv = Eigen::Matrix<double, kN, 4>::Zero();
    int rank = 0;
    for (int k = 0; k < 4; ++k)
      if (sv[k] > tol) Sinv(k, k) = 1.0 / sv[k], ++rank;
    P_ = svd.matrixV() * Sinv * svd.matrixU().transpose();
    return rank == 4;
  }

  // Shift s along e (e_i > 0 on active rotors) that puts t + s e within [lo, hi], the one
  // closest to 0; false when none does.
  bool ShiftInto(const VecN& t, const VecN& e, const VecN& lo, const VecN& hi, double* s) const noexcept {
    double a = -1e300, b = 1e300;
    for (int i = 0; i < n_; ++i) {
      if (active_[i] == 0) continue;
      if (e[i] > 1e-12) {
        a = std::max(a, (lo[i] - t[i]) / e[i]);
        b = std::min(b, (hi[i] - t[i]) / e[i]);
      } else if (e[i] < -1e-12) {
        a = std::max(a, (hi[i] - t[i]) / e[i]);
        b = std::min(b, (lo[i] - t[i]) / e[i]);
      } else if (t[i] < lo[i] - 1e-12 || t[i] > hi[i] + 1e-12) {
        return false;
      }
    }
    if (a > b) return false;
    *s = std::clamp(0.0, a, b);
    return true;
  }

  Airframe af_;
  MultirotorAllocatorConfig cfg_;
  const char* name_ = "multirotor";
  int n_ = 0;
  bool configured_ = false, uses_vbat_ = false;
  double vbat_nominal_ = 0;
  Eigen::Matrix<double, 6, kN> B6_ = Eigen::Matrix<double, 6, kN>::Zero();
  Mat4N B4_ = Mat4N::Zero();
  MatN4 P_ = MatN4::Zero();
  VecN active_ = VecN::Zero();
  std::array<int, kN> rotor_of_{};
  std::array<ActuatorFault, kN> fault_{};
  Vec6 stuck_ = Vec6::Zero(), prev_ = Vec6::Zero();
  const double* aux_ = nullptr;
};

}  // namespace

std::unique_ptr<Allocator> MakeMultirotorAllocator(const Airframe& af, const MultirotorAllocatorConfig& config,
                                                   std::string* error) {
  auto a = std::make_unique<MultirotorAllocator>();
  if (!a->Configure(af, config, error)) return nullptr;
  return a;
}

}  // namespace flt
