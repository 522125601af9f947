#pragma once
// The onboard estimate the controller sees: the true state delayed by a fixed latency (a ring
// buffer of physics steps) plus white Gaussian noise per control sample (mocap-fused position
// and velocity, attitude, gyro). Deterministic for a given seed (own normal generator on
// std::mt19937_64, so the log does not depend on the library's distribution algorithm).
#include <cstdint>
#include <random>
#include <vector>

#include "runtime/control/geometric.h"
#include "sim/flight/rigid_body.h"

namespace flt::sim {

struct EstimatorParams {
  double latency_s = 0.01;
  double pos_noise_m = 0.0005;
  double vel_noise_mps = 0.004;
  double att_noise_deg = 0.1;
  double gyro_noise_rps = 0.005;
};

class Rng {
 public:
  explicit Rng(uint64_t seed) : gen_(seed) {}
  double Normal();  // N(0, 1), Box-Muller
 private:
  std::mt19937_64 gen_;
  bool have_spare_ = false;
  double spare_ = 0;
};

class Estimator {
 public:
  Estimator(const EstimatorParams& p, double physics_dt, uint64_t seed);
  void Reset(const BodyState& s);
  void Push(const BodyState& s);  // once per physics step
  ControlState Measure();         // once per control step

 private:
  EstimatorParams p_;
  std::vector<BodyState> ring_;
  size_t head_ = 0;
  Rng rng_;
};

}  // namespace flt::sim
