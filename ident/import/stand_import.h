#pragma once
// Thrust-stand export -> canonical bench log (DESIGN.md).
//
// Mapping "SRC=DEST": DEST is a canonical column (eta1 eta2 theta1 theta2 delta1 delta2, Fx..Tz,
// t); SRC names a source column by its full header, its name without the unit, its sanitized
// name, or a unique prefix of the name (case-insensitive), or a sum/difference of such
// ("T_A+T_B=Fz", "Q_B-Q_A=Tz"), each term optionally scaled by a positive number ("weight/4=Fz",
// "pwm/65535=eta1": the factor applies after the unit conversion). Every term is converted to
// DEST's unit first:
//   throttle  us (PWM):  (v - pwm_min) / (pwm_max - pwm_min)   (1000..2000 us -> 0..1 by default)
//             %: v / 100;  RPM: v / rpm_full (only with rpm_full > 0);  no unit: a fraction
//   force     N, mN, gf/g, kgf/kg, lbf, ozf -> N (1 gf = 9.80665e-3 N)
//   torque    N*m (Nm, N.m, N·m), N*mm, kgf*cm, ozf*in, lbf*in, lbf*ft -> N*m
//   deflection deg, rad -> deg;  time s, ms, min -> s
// Format "rcbenchmark" (Tyto/RCbenchmark; header has "ESC signal" and "Thrust") maps by
// default Time=t, ESC signal=eta1, Thrust=Fz, Torque=Tz (when present); --map entries replace
// a default with the same DEST. Format "bitcraze" (Bitcraze's Crazyflie stand; header
// weight[g],pwm,vbat[V],rpm1..4,v[V],i[A],p[W]) maps weight/4=Fz (the stand weighs the thrust of
// four motors at one command; Fz is one rotor's) and pwm/65535=eta1, keeps vbat as "vbat" (the
// runtime's vbat, a condition), the deck's v/i/p as deck_voltage_v (condition), deck_current_a
// and deck_power_w (responses), rpm1..4 (responses), and says all of it in comments.
// Every other numeric column is kept as an auxiliary channel
// named SanitizeName(name) + "_" + SanitizeName(unit) (e.g. "voltage_v"), its unit recorded in
// the "# units:" comment. Empty and text columns are dropped and listed in a comment.
// Roles (DESIGN.md "Channel roles") are written as "# roles: t=condition, voltage_v=condition,
// current_a=response, ...": voltage and temperature columns are conditions; current, power,
// speed/RPM, efficiency, thrust and torque readings not mapped to a force are responses; other
// columns stay undeclared. A "Voltage (V)" column is also declared the runtime's supply voltage:
// "# runtime: voltage_v=vbat".
#include <string>
#include <string_view>
#include <vector>

#include "ident/import/stand_table.h"
#include "runtime/io/csv_table.h"

namespace flt {

struct ImportOptions {
  std::vector<std::string> maps;
  bool defaults = true;  // the format's default mapping
  double pwm_min_us = 1000, pwm_max_us = 2000;
  double rpm_full = 0;   // RPM that counts as throttle 1 when an RPM column maps to a throttle
};

struct ImportResult {
  std::string format;  // "rcbenchmark", "bitcraze" or "generic" (detected from the header)
  CsvTable log;        // canonical columns first, then auxiliaries
  std::vector<std::string> comments;  // provenance, conversions, units, dropped columns
  std::vector<std::string> notes;     // for the user (dropped columns, ...)
};

bool ImportStandExport(std::string_view text, const std::string& source, const ImportOptions& opt, ImportResult* out,
                       std::string* error);

// The SRC of a mapping: one column, or a sum/difference of columns, each optionally scaled by a
// positive number ("T_A+T_B", "weight[g]/4", "x*1e-3"). A column is named by its full header,
// its name without the unit, its sanitized name (with or without "_unit"), or a unique prefix
// of the name (case-insensitive). Errors list the table's columns.
struct ColumnTerm {
  double sign = 1;
  int col = -1;
  double factor = 1;  // applied after the unit conversion
};
bool ParseColumnTerms(const StandTable& t, const std::string& src, std::vector<ColumnTerm>* terms, std::string* error);

// Factor that converts a value in `unit` to the canonical unit of `dest` ("N", "N*m", "deg",
// "s"); false when the unit is unknown for that quantity. Throttles are handled separately.
bool UnitFactor(const std::string& dest, const std::string& unit, double* factor);

}  // namespace flt
