#include "sim/flight/estimator.h"

#include <cmath>

namespace flt::sim {

double Rng::Normal() {
  if (have_spare_) {
    have_spare_ = false;
    return spare_;
  }
  // 53-bit uniforms in (0, 1].
  const double u1 = (static_cast<double>(gen_() >> 11) + 1.0) * 0x1.0p-53;
  const double u2 = static_cast<double>(gen_() >> 11) * 0x1.0p-53;
  const double r = std::sqrt(-2.0 * std::log(u1));
  spare_ = r * std::sin(2 * M_PI * u2);
  have_spare_ = true;
  return r * std::cos(2 * M_PI * u2);
}

Estimator::Estimator(const EstimatorParams& p, double physics_dt, uint64_t seed)
    : p_(p), ring_(static_cast<size_t>(std::lround(p.latency_s / physics_dt)) + 1), rng_(seed) {}

void Estimator::Reset(const BodyState& s) {
  for (auto& r : ring_) r = s;
  head_ = 0;
}

void Estimator::Push(const BodyState& s) {
  head_ = (head_ + 1) % ring_.size();
  ring_[head_] = s;
}

ControlState Estimator::Measure() {
  const BodyState& s = ring_[(head_ + 1) % ring_.size()];  // oldest = latency ago
  ControlState x;
  auto noise3 = [&](double sd) { return Vec3(sd * rng_.Normal(), sd * rng_.Normal(), sd * rng_.Normal()); };
  x.p = s.p + noise3(p_.pos_noise_m);
  x.v = s.v + noise3(p_.vel_noise_mps);
  const Vec3 dth = noise3(p_.att_noise_deg * M_PI / 180);
  const double a = dth.norm();
  Quat dq = a > 0 ? Quat(Eigen::AngleAxisd(a, dth / a)) : Quat::Identity();
  x.R = (s.q * dq).toRotationMatrix();
  x.w = s.w + noise3(p_.gyro_noise_rps);
  return x;
}

}  // namespace flt::sim
