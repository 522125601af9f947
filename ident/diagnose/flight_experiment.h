#pragma once
// The flight that settles an ambiguous finding (diagnose-flight --experiment traj.csv).
//
// An ambiguous finding holds its cause and the alternatives that explain the flight as well,
// each sized (FlightFinding::chosen_plant, alternative_plants). For every manoeuvre of a small
// library (yaw steps, climb steps, height steps over the surface, speed sweeps along x and y,
// a still hover), each as long, around where the vehicle flew and within its logged box:
//  1. the manoeuvre is flown in the simulator with the chosen cause (the vehicle as diagnosed),
//     logged as the diagnosed log was (truth or estimated state);
//  2. that log is replayed with the base plant (the other named causes), the chosen cause and
//     the alternative: e_A, e_B = what each adds to the residual, through the same low-pass;
//  3. each is fitted by the other at its best size (a joint diagnosis resizes both): the
//     separation is what remains, sqrt(sum_k sum_a (r_ka / scale_a)^2 / dof_rows) in standard
//     errors of the noise (scale_a the noise floor or the smallest effect worth a finding, as
//     the diagnosis weighs; dof_rows its rows per independent sample), the smaller of A-by-B
//     and B-by-A.
// The manoeuvre that separates them most is the experiment, if it separates them by at least
// kMinSeparationSe and the remaining difference is an effect worth a finding on some axis
// (AsGood would call it as good otherwise). Where none does (mass against the thrust of every
// rotor: proportional in every manoeuvre), no trajectory is designed: `measurement` says what
// can tell them apart (weigh the vehicle).
#include <string>
#include <vector>

#include "ident/diagnose/flight_adapter.h"
#include "runtime/control/vehicle_params.h"
#include "runtime/loop/reference.h"
#include "runtime/model/model_file.h"

namespace flt::diagnose {

constexpr double kMinSeparationSe = 3.0;

struct ExperimentSetup {
  VehicleParams params;          // the vehicle as the simulator flies it
  ModelFile model;               // the FLOAT's wrench model (an airframe plant: empty)
  std::string controller = "proposed";
  bool estimate_state = false;   // the diagnosed log holds estimated state (fly and log the same)
  FlightDiagnoseOptions opt;     // the diagnosis' options (floors, low-pass, warm-up, latency)
  double length_s = 20;          // of each manoeuvre
};

struct ExperimentCandidate {
  std::string name, summary;
  double separation_se = 0;      // predicted, as above
  double difference_rms[6] = {}; // the remaining difference per axis on it (N, N*m)
  double joint_difference_rms[6] = {};  // over it and the diagnosed flight together
  std::string why_not;           // not flown or failed (empty: flown)
};

struct FlightExperiment {
  std::string chosen, alternative;    // hypothesis ids
  bool designed = false;              // a trajectory was chosen
  std::string name, summary;          // the manoeuvre
  double length_s = 0, separation_se = 0;
  double this_flight_se = 0;          // the same measure on the diagnosed flight itself
  std::vector<ExperimentCandidate> candidates;
  std::vector<ReferenceSample> trajectory;  // 100 Hz samples (float-runtime --reference)
  std::string measurement;            // no manoeuvre separates them: what does
  std::string note;                   // in words, for the output
  // The designed manoeuvre's simulated flight, on the axis where the two differ most: what each
  // alternative adds to the residual there (the alternative at its best size against the
  // chosen), through the low-pass: the report's plot.
  int axis = 0;
  std::vector<double> t, chosen_effect, alternative_effect;
};

// What SeparationOnLog can also return: the two effects on the axis where they differ most.
struct SeparationSeries {
  int axis = 0;
  std::vector<double> t, a, b;  // b: the other at its best size
};

// The experiment for finding f's first alternative; false only on error (an experiment that
// cannot be designed is out->designed = false with out->measurement / note saying why).
bool DesignFlightExperiment(const CsvTable& log, const FlightDiagnosis& d, const FlightFinding& f, const ExperimentSetup& setup,
                            FlightExperiment* out, std::string* error);

// The separation of two alternatives on a log (see above): replays of `log` with base, a and b.
bool SeparationOnLog(const CsvTable& log, const sim::PlantParams& base, const sim::PlantParams& a, const sim::PlantParams& b,
                     const FlightDiagnosis& d, const FlightDiagnoseOptions& opt, double* separation_se, double difference_rms[6],
                     int* rows_used, std::string* error, SeparationSeries* series = nullptr);

// The trajectory file's comments and the JSON object of an experiment.
std::vector<std::string> ExperimentComments(const FlightExperiment& e);
nlohmann::json ExperimentJson(const FlightExperiment& e, const std::string& file);

}  // namespace flt::diagnose
