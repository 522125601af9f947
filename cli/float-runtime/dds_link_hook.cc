#include "cli/float-runtime/dds_link_hook.h"

// FLOAT_HAVE_PX4 is defined by cli/CMakeLists.txt when the float_px4 library (runtime/io/px4,
// Fast-DDS) is part of the build; float-runtime then links it and --link dds is PX4.
#if defined(FLOAT_HAVE_PX4)
#include "runtime/io/px4/px4_dds.h"
#endif

namespace flt::cli {

std::unique_ptr<VehicleLink> MakeDdsVehicleLink(int domain, const std::string& px4_version,
                                                const VehicleParams& params, std::string* error) {
#if defined(FLOAT_HAVE_PX4)
  px4::Px4LinkOptions o;
  o.domain_id = domain;
  o.outputs = params.px4_outputs;
  if (px4_version != "auto") {
    px4::Px4Version v;
    if (!px4::ParsePx4Version(px4_version.c_str(), &v)) {
      *error = "--px4 '" + px4_version + "': expected auto, 1.15 or 1.16";
      return nullptr;
    }
    o.version = v;
  }
  return px4::OpenPx4DdsLink(o, error);
#else
  (void)domain;
  (void)px4_version;
  (void)params;
  *error = "this build has no PX4 DDS link (the float_px4 library, runtime/io/px4, is not part of it); "
           "use --link sim to fly the in-process simulator";
  return nullptr;
#endif
}

}  // namespace flt::cli
