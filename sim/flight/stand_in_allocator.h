#pragma once
// A sim-local stand-in allocator, through the runtime interface. The simulator flies the real
// backends (MakeAllocator); the stand-in "linear" mixer flies the lca configuration only when
// the model file has no "linear_baseline" (older model files), and tests use it as a simple
// independent allocator.
//  - "linear": the identified model linearised once at hover, u = u0 + A^+ (w - w0), clipped
//    to the bounds: a linear mixer that ignores thrust loss and lift saturation.
//  - "nonlinear": projected Gauss-Newton on the identified model (a few iterations,
//    warm-started at the previous command).
// Both report the model-predicted achieved wrench at u (the linear one: its own linear model).
// Neither takes auxiliary channels: a model that uses them is refused.
#include <memory>
#include <string>

#include "runtime/alloc/allocator.h"

namespace flt::sim {

std::unique_ptr<Allocator> MakeStandInAllocator(const std::string& kind, const ModelFile& model,
                                                const AllocatorConfig& config, std::string* error);
// Hover command for a body force demand fz (N) with zero deflections, on the model (aux: the
// model's auxiliary values, may be null when it has none).
Vec6 HoverCommand(const WrenchModel& model, double fz, const double* aux = nullptr);

}  // namespace flt::sim
