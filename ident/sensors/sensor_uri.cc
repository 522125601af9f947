#include "ident/sensors/sensor_uri.h"

#include "ident/sensors/bota_serial.h"
#include "runtime/io/io_fd.h"
#include "ident/sensors/netft_rdt.h"

namespace flt {

std::unique_ptr<ForceTorqueSensor> OpenSensor(const std::string& uri, const SensorSettings& s, std::string* error) {
  if (uri.rfind("netft://", 0) == 0) {
    NetFtOptions o;
    if (!SplitHostPort(uri.substr(8), &o.host, &o.port)) {
      *error = "sensor URI '" + uri + "': expected netft://HOST[:PORT]";
      return nullptr;
    }
    o.counts_per_force = s.counts_per_force;
    o.counts_per_torque = s.counts_per_torque;
    o.buffered = s.netft_buffered;
    return std::make_unique<NetFtSensor>(o);
  }
  if (uri.rfind("bota:", 0) == 0) {
    BotaOptions o;
    if (!SplitPathBaud(uri.substr(5), &o.device, &o.baud)) {
      *error = "sensor URI '" + uri + "': expected bota:/dev/ttyX[@BAUD]";
      return nullptr;
    }
    o.period_s = s.bota_period_s;
    return std::make_unique<BotaSerialSensor>(o);
  }
  *error = "sensor URI '" + uri + "': unknown scheme (use netft://HOST[:PORT] or bota:/dev/ttyX[@BAUD])";
  return nullptr;
}

}  // namespace flt
