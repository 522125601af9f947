#pragma once
// The linear model behind the paper's baseline allocator (LCA, Section V-A: "rotor thrust
// controls Fz and Tz, control-surface lift is linearly proportional to the surface deflection
// and the local downwash"), fitted by least squares to the same bench data as the nonlinear
// model, so that the comparison of the two allocators is fair.
//
//   Fz       = fz0 + fz1*eta1 + fz2*eta2                (rotor thrust; thrust loss neglected)
//   Tz       = tz0 + tz1*eta1 + tz2*eta2                (rotor reaction torque)
//   Fx_upper = theta1 * (cu0 + cu1*eta1 + cu2*eta2)      (lift = deflection x local downwash)
//   Fx_lower = theta2 * (cl0 + cl1*eta1 + cl2*eta2)
// "Local downwash" of a unit: by momentum theory the slipstream dynamic pressure over a
// surface is proportional to the thrust of the rotors above it, and thrust is affine in the
// throttles over the fitted range; both throttles are allowed in both units (the lower
// surfaces sit in both wakes; a coefficient the data do not support simply comes out small).
// The 6-DoF composition is the nonlinear model's (DESIGN.md): Fy from the same parts with
// delta in place of theta, Tx = -(z_upper*Fy_upper + z_lower*Fy_lower), Ty likewise.
// For fixed throttles each surface force is linear in its deflection, so the allocator is
// closed form: eta from (Fz, Tz), then (theta1, theta2) from (Fx, Ty), (delta1, delta2) from
// (Fy, Tx) (runtime/alloc/lca.h).
//
// Data: Fz, Tz from the rows that measure them (the deflections are ignored: the linear model
// has no thrust loss); Fx_upper, Fx_lower from the differential split of the lateral rows,
// the same ComponentData the nonlinear fit uses. Ordinary least squares (Ceres, via
// ident/fit/least_squares.h), columns scaled to unit magnitude; no pruning.
//
// Model file: top-level key "linear_baseline" (see kLinearBaselineFormat):
//   {"format": "float-linear-baseline", "version": 1, "definition": "<the equations above>",
//    "components": {"Fz": {"terms": [{"monomial": "1", "coef": .., "se": ..}, ...],
//                          "r2": .., "rmse": .., "n": .., "unit": "N"}, "Tz": .., "Fx_upper": ..,
//                   "Fx_lower": ..}}
// Monomials are written as in "components" ("eta1*theta1"); a term may be absent (0).
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "ident/fit/component_fit.h"

namespace flt {

inline constexpr const char* kLinearBaselineKey = "linear_baseline";
inline constexpr const char* kLinearBaselineFormat = "float-linear-baseline";
inline constexpr int kLinearBaselineVersion = 1;

// `data` holds (at least) the components Fz, Tz, Fx_upper and Fx_lower as built for the
// nonlinear fit. Fails with a message (naming what is missing) when one is absent or its
// data cannot determine the linear coefficients.
bool FitLinearBaseline(const std::vector<ComponentData>& data, nlohmann::json* out, std::string* error);

}  // namespace flt
