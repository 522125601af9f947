#pragma once
// The battery that measures diagnose-flight: flights that each change one plant key by a random
// size, in a random scenario and seed, logged as a vehicle logs (the estimator's state), each
// diagnosed and scored; clean flights too. bench/float-bench-diagnose-flight prints its table;
// tests/diagnose_flight_battery_test.cc flies a small fixed subset.
//
// Size: from the size at which the change first matters for that flight (its replayed wrench
// changes by the smallest effect worth a finding on some axis, measured on the clean flight of
// the same scenario and seed) to ten times that, log-uniform, and within the physical bounds
// (FlightBounds). A kind that cannot matter in the drawn scenario draws another scenario. An
// effect counts as "3 times the floor or more" where it is so on the clean flight and as flown.
//
// Score: right (the true key named, not ambiguous, right sign, size within 3 SE or 15 %),
// ambiguous with the truth (the truth is the finding or among its alternatives), right key with
// the size off, missed (nothing), unexplained (no cause named, an unexplained residual
// reported), ambiguous without the truth, confidently wrong (a finding not marked ambiguous
// whose key is not the truth). Clean flights: nothing, unexplained, ambiguous, or confidently
// wrong (any unambiguous finding).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "runtime/control/vehicle_params.h"
#include "runtime/model/model_file.h"

namespace flt::diagnose {

struct BatteryKind {
  std::string key;    // the truth's hypothesis id, e.g. "servo_tau_s[0]"; "" for a clean flight
  std::string what;   // plain words
  std::function<void(sim::PlantParams*, double)> apply;
  std::function<double(const sim::PlantParams&)> nominal;  // the parameter's value (for its bounds)
  int sign = 0;       // +1 or -1: only that direction (a slower actuator); 0: either
  double probe = 0;   // a size of the order that matters, for the first-matters search
  std::vector<std::string> scenarios;  // where it can show (empty: every battery scenario)
};

// Every kind: each key of the plant contract a flight can reveal, per component where the
// component is drawn at random (inertia, drag and CoM axes) as several keys.
std::vector<BatteryKind> BatteryKinds();
// The scenarios flights are drawn from.
std::vector<std::string> BatteryScenarios();

enum class BatteryOutcome { kRight, kAmbiguousRight, kSizeOff, kMissed, kUnexplained, kAmbiguousWrong, kWrong, kNothing };
const char* BatteryOutcomeName(BatteryOutcome o);

struct BatteryInputs {
  ModelFile model;
  VehicleParams params;
  sim::PlantParams nominal;
  bool short_run = false;  // the scenarios' short variants
  FlightDiagnoseOptions options;
};
// data/model.json, data/vehicle.json and data/plant.json under source_dir.
bool LoadBatteryInputs(const std::string& source_dir, BatteryInputs* in, std::string* error);

struct BatteryFlight {
  std::string kind, scenario;
  uint64_t seed = 1;
  double size = 0, first_matters = 0;  // the change, and the size at which it first matters
  double ratio = 0;                    // |size| / first_matters
  // The same ratio as flown: the change of the replayed wrench on the effect flight's own log,
  // against the smallest effect worth a finding. The controller flies a changed vehicle
  // differently (a lighter pitch inertia is pitched less hard), so the effect in the data the
  // diagnosis sees can be smaller than on the clean flight.
  double seen_ratio = 0;
  BatteryOutcome outcome = BatteryOutcome::kNothing;
  std::string named;                   // the findings (param = value), or the unexplained axes
  std::string report;                  // the diagnosis as printed, with its notes
  bool skipped = false;                // the kind cannot matter in any scenario tried (or no diagnosis: named says why)
};

// One flight of `kind` (key "" for a clean flight) in the first of `scenarios` where it can
// matter, with `seed`; its size drawn with u01 (0..1: log-uniform position between 1 and 10
// times the first-matters size) and sign_u (0..1: the sign where either is allowed).
bool RunBatteryFlight(const BatteryInputs& in, const BatteryKind& kind, const std::vector<std::string>& scenarios, uint64_t seed,
                      double u01, double sign_u, BatteryFlight* out, std::string* error);

// A deterministic generator for the battery's draws (the same flights on every platform).
class BatteryRng {
 public:
  explicit BatteryRng(uint64_t seed) : x_(seed) {}
  double Uniform();  // [0, 1)
  // The battery scenarios in a random order.
  std::vector<std::string> Scenarios();

 private:
  uint64_t x_;
};

// The outcome of a diagnosis for a flight whose truth is `key` changed by `size` (key "": clean).
BatteryOutcome ScoreDiagnosis(const FlightDiagnosis& d, const std::string& key, double size, std::string* named);

}  // namespace flt::diagnose
