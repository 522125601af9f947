#pragma once
// THE HOOK WHERE THE PX4 DDS LINK PLUGS IN (`float-runtime --link dds`).
// The PX4 uXRCE-DDS implementation of VehicleLink lives in runtime/io/px4 (library float_px4,
// Fast-DDS). When that library is in the build (CMake target float_px4), float-runtime links
// it and MakeDdsVehicleLink() opens px4::OpenPx4DdsLink (domain id, loopback-only discovery,
// the vehicle parameters' px4_outputs, the PX4 release's message layouts); without it,
// --link dds is refused with a message.
#include <memory>
#include <string>

#include "runtime/control/vehicle_params.h"
#include "runtime/loop/vehicle_link.h"

namespace flt::cli {

// The link to PX4 on DDS domain `domain`; nullptr + *error when it cannot be created.
// px4_version: "auto" (the release PX4 publishes: vehicle_status is v1.15, vehicle_status_v1
// v1.16), "1.15" or "1.16".
std::unique_ptr<VehicleLink> MakeDdsVehicleLink(int domain, const std::string& px4_version,
                                                const VehicleParams& params, std::string* error);

}  // namespace flt::cli
