#include "runtime/alloc/allocator.h"

#include <cmath>
#include <limits>

#include "runtime/alloc/backends.h"

namespace flt {

const char* ToString(AllocStatus s) {
  switch (s) {
    case AllocStatus::kOk: return "ok";
    case AllocStatus::kSaturated: return "saturated";
    case AllocStatus::kInvalidCommand: return "invalid command";
    case AllocStatus::kMissingAuxiliary: return "missing auxiliary values";
    case AllocStatus::kDeadline: return "deadline";
    case AllocStatus::kNotConfigured: return "not configured";
  }
  return "unknown";
}

std::unique_ptr<Allocator> MakeAllocator(const std::string& backend, const ModelFile& model,
                                         const AllocatorConfig& config, std::string* error) {
  if (backend == "lca") return MakeLcaAllocator(model, config, error);
  if (backend == "fast" || backend == "nlca") return MakeFastAllocator(model, config, error);
#ifdef FLOAT_NO_IPOPT
  if (backend == "ipopt") {
    *error = "allocator backend 'ipopt': this build has no Ipopt (configured with -DFLOAT_WITH_IPOPT=OFF)";
    return nullptr;
  }
#else
  if (backend == "ipopt") return MakeIpoptAllocator(model, config, error);
#endif
  *error = "unknown allocator backend '" + backend + "' (choose lca, fast or ipopt)";
  return nullptr;
}

ActuatorLimits DefaultLimits(const ModelFile& model) {
  ActuatorLimits L;
  for (int i = 0; i < kNumInputs; ++i) {
    const bool throttle = i == kEta1 || i == kEta2;
    // Without a recorded range: the paper's sampled envelope (throttle 40..60 %, +-45 deg).
    double lo = throttle ? 0.4 : -45.0, hi = throttle ? 0.6 : 45.0;
    for (const auto& v : model.inputs) {
      if (v.name != kInputNames[i]) continue;
      if (std::isfinite(v.seen_min) && std::isfinite(v.seen_max) && v.seen_min < v.seen_max) {
        lo = v.seen_min;
        hi = v.seen_max;
      }
      if (std::isfinite(v.min)) lo = std::max(lo, v.min);
      if (std::isfinite(v.max)) hi = std::min(hi, v.max);
    }
    L.min[i] = lo;
    L.max[i] = hi;
    L.rate[i] = throttle ? 5.0 : 300.0;  // motor ramp (fraction/s), servo slew (deg/s)
  }
  return L;
}

}  // namespace flt
