#include "cli/float-runtime/dds_link_hook.h"

namespace flt::cli {

std::unique_ptr<VehicleLink> MakeDdsVehicleLink(int domain, const VehicleParams& params, std::string* error) {
  (void)domain;
  (void)params;
  *error = "this build has no PX4 DDS link yet (runtime/io/px4 is not merged); use --link sim to fly "
           "the in-process simulator";
  return nullptr;
}

}  // namespace flt::cli
