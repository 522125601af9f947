#include "ident/bench/sim_bench.h"

#include <unistd.h>

#include <cmath>

#include "runtime/io/io_fd.h"

namespace flt {

class SimulatedBench::Sensor final : public ForceTorqueSensor {
 public:
  explicit Sensor(SimulatedBench* b) : b_(b), rng_(b->opt_.seed) {}
  bool Start(std::string*) override {
    if (!started_) next_ = MonotonicSeconds();
    started_ = true;
    return true;
  }
  bool Bias(std::string*) override {
    b_->WrenchAt(MonotonicSeconds(), bias_);
    return true;
  }
  ReadStatus Read(FtSample* out, int timeout_ms) override {
    if (!started_) return ReadStatus::kError;
    const double now = MonotonicSeconds();
    if (next_ > now) {
      const double wait = std::min(next_ - now, 1e-3 * timeout_ms);
      ::usleep(static_cast<useconds_t>(wait * 1e6));
      if (MonotonicSeconds() < next_) return ReadStatus::kTimeout;
    }
    double w[6];
    b_->WrenchAt(next_, w);
    for (int i = 0; i < 6; ++i)
      out->w[i] = w[i] - bias_[i] + (i < 3 ? b_->opt_.force_noise_n : b_->opt_.torque_noise_nm) * n01_(rng_);
    out->host_time_s = next_;
    out->sequence = ++seq_;
    out->status = 0;
    ++stats_.received;
    next_ += 1.0 / b_->opt_.rate_hz;
    return ReadStatus::kSample;
  }
  void Stop() override {}
  const LinkStats& stats() const override { return stats_; }
  std::string Describe() const override { return "simulated bench (sim/aero truth)"; }

 private:
  SimulatedBench* b_;
  bool started_ = false;
  double next_ = 0;
  uint32_t seq_ = 0;
  double bias_[6] = {0, 0, 0, 0, 0, 0};
  LinkStats stats_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> n01_{0.0, 1.0};
};

class SimulatedBench::Actuators final : public ActuatorDriver {
 public:
  explicit Actuators(SimulatedBench* b) : b_(b) {}
  ActuatorStatus Send(const double u[6]) noexcept override {
    for (int i = 0; i < 6; ++i)
      if (std::isnan(u[i])) return ActuatorStatus::kRejected;
    b_->Command(u);
    ++seq_;
    return ActuatorStatus::kOk;
  }
  ActuatorStatus SendZero() noexcept override {
    const double z[6] = {0, 0, 0, 0, 0, 0};
    return Send(z);
  }
  uint32_t PollAcks() noexcept override { return seq_; }
  uint32_t last_sent() const noexcept override { return seq_; }

 private:
  SimulatedBench* b_;
  uint32_t seq_ = 0;
};

SimulatedBench::SimulatedBench(SimBenchOptions opt)
    : opt_(opt), sensor_(std::make_unique<Sensor>(this)), act_(std::make_unique<Actuators>(this)) {}
SimulatedBench::~SimulatedBench() = default;
ForceTorqueSensor* SimulatedBench::sensor() { return sensor_.get(); }
ActuatorDriver* SimulatedBench::actuators() { return act_.get(); }

void SimulatedBench::WrenchAt(double t, double w[6]) {
  const double a = t > t_cmd_ ? std::exp(-(t - t_cmd_) / opt_.tau_s) : 1.0;
  for (int i = 0; i < 6; ++i) w[i] = to_[i] + (from_[i] - to_[i]) * a;
}

void SimulatedBench::Command(const double u[6]) {
  bool same = true;
  for (int i = 0; i < 6; ++i) same &= u[i] == u_[i];
  if (same) return;
  const double now = MonotonicSeconds();
  WrenchAt(now, from_);
  t_cmd_ = now;
  for (int i = 0; i < 6; ++i) u_[i] = u[i];
  aero_.Wrench(u_, to_);
}

}  // namespace flt
