#pragma once
// A simulated force bench behind the recorder's sensor and actuator interfaces, for dry runs
// of `float-ident record --sensor sim --actuators sim` and for tests: the actuator commands
// drive the physical truth of sim/aero (FloatAero); the "sensor" streams that wrench in real
// time at rate_hz with a first-order response (tau_s) to every command change and Gaussian
// noise. Disarmed (SendZero) means all inputs zero.
#include <cstdint>
#include <memory>
#include <random>
#include <string>

#include "runtime/io/actuator_link.h"
#include "ident/sensors/ft_sensor.h"
#include "sim/aero/float_aero.h"

namespace flt {

struct SimBenchOptions {
  double rate_hz = 500;
  double tau_s = 0.03;
  double force_noise_n = 0.1;   // per sample, 1 sigma
  double torque_noise_nm = 0.005;
  uint64_t seed = 1;
};

class SimulatedBench {
 public:
  explicit SimulatedBench(SimBenchOptions opt = {});
  ~SimulatedBench();
  ForceTorqueSensor* sensor();
  ActuatorDriver* actuators();

 private:
  class Sensor;
  class Actuators;
  friend class Sensor;
  friend class Actuators;
  void Command(const double u[6]);
  void WrenchAt(double t, double w[6]);
  SimBenchOptions opt_;
  FloatAero aero_;
  double u_[6] = {0, 0, 0, 0, 0, 0};
  double from_[6] = {0, 0, 0, 0, 0, 0}, to_[6] = {0, 0, 0, 0, 0, 0};
  double t_cmd_ = 0;
  std::unique_ptr<Sensor> sensor_;
  std::unique_ptr<Actuators> act_;
};

}  // namespace flt
