#pragma once
// THE HOOK WHERE THE PX4 DDS LINK PLUGS IN (`float-runtime --link dds`).
// The PX4 uXRCE-DDS implementation of VehicleLink lives in runtime/io/px4 (helper rtdds,
// Fast-DDS). Until it is merged, MakeDdsVehicleLink() in dds_link_hook.cc refuses with a
// message; at merge, its body calls the px4 link's factory (domain id, loopback-only
// discovery, the vehicle parameters' px4_outputs) and nothing else in float-runtime changes.
#include <memory>
#include <string>

#include "runtime/control/vehicle_params.h"
#include "runtime/loop/vehicle_link.h"

namespace flt::cli {

// The link to PX4 on DDS domain `domain`; nullptr + *error when it cannot be created.
std::unique_ptr<VehicleLink> MakeDdsVehicleLink(int domain, const VehicleParams& params, std::string* error);

}  // namespace flt::cli
