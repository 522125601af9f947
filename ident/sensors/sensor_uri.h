#pragma once
// Opening a force/torque sensor from the command line's URI:
//   netft://HOST[:PORT]          ATI Net F/T, RDT over UDP (port 49152 by default)
//   bota:/dev/ttyUSB0[@BAUD]     Bota-style binary serial frames (460800 baud by default)
#include <memory>
#include <string>

#include "ident/sensors/ft_sensor.h"

namespace flt {

struct SensorSettings {
  double counts_per_force = 1e6;   // Net F/T calibration, counts per N
  double counts_per_torque = 1e6;  // counts per N*m
  bool netft_buffered = false;
  double bota_period_s = 0;        // expected frame period for gap counting (0: unknown)
};

std::unique_ptr<ForceTorqueSensor> OpenSensor(const std::string& uri, const SensorSettings& s, std::string* error);

}  // namespace flt
