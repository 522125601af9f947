// The L1 module estimates a constant disturbance wrench, and steps without allocating.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/control/l1_adaptive.h"
#include "tests/test_util.h"

namespace flt {
namespace {

using Vec6d = Eigen::Matrix<double, 6, 1>;

// The true z = [v; w] dynamics with a constant disturbance sigma, integrated finely (RK4 over
// 10 substeps of each control period) with attitude held: what the L1 law assumes.
struct Truth {
  VehicleParams p;
  Mat3 R;
  Vec3 v = Vec3::Zero(), w = Vec3::Zero();
  Vec6d sigma;
  void Advance(const Vec6d& wrench, double T) {
    const Mat3 J = p.inertia;
    const Vec6d u = wrench + sigma;
    auto f = [&](const Vec3& om) { return Vec3(J.inverse() * (u.tail<3>() - om.cross(J * om))); };
    const Vec3 a = Vec3(0, 0, -p.gravity) + R * u.head<3>() / p.mass_kg;
    const int n = 10;
    const double h = T / n;
    for (int i = 0; i < n; ++i) {
      v += h * a;
      const Vec3 k1 = f(w), k2 = f(w + h / 2 * k1), k3 = f(w + h / 2 * k2), k4 = f(w + h * k3);
      w += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
  }
};

TEST(L1Adaptive, EstimatesAConstantDisturbanceWrench) {
  VehicleParams p;
  L1Adaptive l1;
  l1.Configure(p);
  Truth tr;
  tr.p = p;
  tr.R = Eigen::AngleAxisd(0.3, Vec3(1, 2, 0.5).normalized()).toRotationMatrix();
  tr.sigma << 0.8, -0.5, 1.2, 0.03, -0.02, 0.01;
  // Hover-like wrench so that the vehicle does not fly away too fast; not compensated, so the
  // estimate is tested in isolation (closed-loop use is tested by the flight scenarios).
  Vec6d w_a = Vec6d::Zero();
  w_a.head<3>() = p.mass_kg * tr.R.transpose() * Vec3(0, 0, p.gravity);
  ControlState x;
  x.R = tr.R;
  l1.Reset(x);
  const double T = 1.0 / p.control_rate_hz;
  Vec6d w_l1;
  for (int k = 0; k < 100; ++k) {  // 1 s
    x.v = tr.v;
    x.w = tr.w;
    ASSERT_EQ(l1.Update(x, &w_l1), ControlStatus::kOk);
    if (k == 5) {
      // The piecewise-constant law settles within two periods at exp(A_s T) sigma: 2% low
      // for 2 rad/s poles at 100 Hz (vehicle.json). Allow 3% of each channel.
      for (int i = 0; i < 6; ++i)
        EXPECT_NEAR(l1.sigma_hat()[i], tr.sigma[i], 0.03 * std::abs(tr.sigma[i])) << "channel " << i;
    }
    l1.Propagate(x, w_a);
    tr.Advance(w_a, T);
  }
  // After 1 s the filters (cutoff >= 1 Hz: time constant <= 0.16 s, > 6 of them) have passed
  // C(0) = I of the estimate: within 3% of sigma, and the compensation opposes it.
  for (int i = 0; i < 6; ++i) {
    EXPECT_NEAR(l1.filtered()[i], tr.sigma[i], 0.03 * std::abs(tr.sigma[i])) << "channel " << i;
    EXPECT_NEAR(w_l1[i], -l1.filtered()[i], 1e-15);
  }
}

TEST(L1Adaptive, ZeroDisturbanceGivesZeroEstimate) {
  VehicleParams p;
  L1Adaptive l1;
  l1.Configure(p);
  Truth tr;
  tr.p = p;
  tr.R = Mat3::Identity();
  tr.sigma.setZero();
  tr.w = Vec3(0.2, -0.1, 0.3);  // spinning: the gyroscopic term is part of the known f(z)
  Vec6d w_a = Vec6d::Zero();
  w_a[2] = p.mass_kg * p.gravity;
  ControlState x;
  l1.Reset(x);
  Vec6d w_l1;
  for (int k = 0; k < 50; ++k) {
    x.v = tr.v;
    x.w = tr.w;
    l1.Update(x, &w_l1);
    l1.Propagate(x, w_a);
    tr.Advance(w_a, 0.01);
  }
  // Residual: Euler over one period of the gyroscopic term vs the fine integration,
  // O(T^2 |w|^2) ~ 1e-5 rad/s -> |sigma| ~ J * 1e-5 / T ~ 1e-5 N*m.
  EXPECT_LT(l1.sigma_hat().head<3>().norm(), 1e-9);
  EXPECT_LT(l1.sigma_hat().tail<3>().norm(), 1e-4);
}

TEST(L1Adaptive, StepsWithoutAllocating) {
  VehicleParams p;
  L1Adaptive l1;
  l1.Configure(p);
  ControlState x;
  l1.Reset(x);
  Vec6d w_l1, w_a = Vec6d::Zero();
  size_t n = 0;
  {
    test::AllocationGuard guard;
    for (int k = 0; k < 1000; ++k) {
      x.v.z() = 0.001 * k;
      l1.Update(x, &w_l1);
      l1.Propagate(x, w_a);
    }
    x.w.x() = NAN;
    EXPECT_EQ(l1.Update(x, &w_l1), ControlStatus::kInvalidInput);
    n = guard.count();
  }
  EXPECT_EQ(n, 0u);
}

}  // namespace
}  // namespace flt
