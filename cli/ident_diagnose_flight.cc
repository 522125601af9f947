// float-ident diagnose-flight: what the simulation (plant file + model) gets wrong on a flight
// log, the cause by name, the extended plant file, and the gain (held out, and flown again).
#include <cstdio>
#include <filesystem>

#include "cli/commands.h"
#include "ident/diagnose/flight_adapter.h"
#include "ident/diagnose/flight_again.h"
#include "ident/diagnose/flight_experiment.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "ident/report/flight_diagnosis_report.h"
#include "ident/report/flight_report.h"
#include "runtime/control/vehicle_params.h"
#include "runtime/io/atomic_file.h"
#include "sim/plant/plant_file.h"

namespace flt::cli {

// data/<name> in the working directory, or "" (give the file).
static std::string DefaultDataFileForIdent(const std::string& name) {
  std::error_code ec;
  return std::filesystem::exists("data/" + name, ec) ? "data/" + name : "";
}

static std::string Joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

static void AddDiagnoseFlightCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("diagnose-flight", "Find what the simulation gets wrong on a flight, name the cause, extend the plant file");
  cmd->footer(
      "Replays the logged actuator commands through the plant's actuator dynamics and aerodynamics at the\n"
      "logged states and compares the predicted wrench with the measured one (from the logged velocities,\n"
      "rates, mass and inertia), per body axis. Every plant key a flight can reveal is a hypothesis (wind,\n"
      "mass, inertia, centre of mass, rotor and surface gains, motor and servo lags, servo rate, drag, ground\n"
      "effect, battery), each sized on the replay itself over all six axes; a cause is named only where it\n"
      "beats the plant on held-out blocks by more than the noise can give and by an effect worth a finding,\n"
      "a combination only where it beats the best single cause so; a size outside what the cause can be,\n"
      "or an axis it predicts wrongly, rules it out. What nothing explains is reported as unexplained (its\n"
      "size against the noise floor, when, what it correlates with). Only what a vehicle logs is read\n"
      "(never wt_*, act_*, payload_kg). Held out: half the 1 s blocks. With a float-sim log (or\n"
      "--scenario/--controller) the scenario is flown again with the nominal and the extended plant.\n"
      "Details: docs/flight-diagnosis.md.\n"
      "Example:\n"
      "  float-sim run table-overflight --plant data/plant-suckdown.json --log flight.csv\n"
      "  float-ident diagnose-flight flight.csv --model data/model.json --plant data/plant.json \\\n"
      "      --json findings.json -o plant.extended.json --report flight-diagnosis.html\n"
      "  float-sim run table-overflight --plant plant.extended.json\n"
      "Ambiguous? Design the flight that separates the alternatives, fly it, diagnose both logs jointly:\n"
      "  float-ident diagnose-flight a.csv --model data/model.json --plant data/plant.json --experiment exp.csv\n"
      "  float-sim run --reference exp.csv --log-state estimate --log b.csv\n"
      "  float-ident diagnose-flight a.csv b.csv --model data/model.json --plant data/plant.json");
  struct Args {
    std::vector<std::string> logs;
    std::string model, plant, params, json_out, plant_out, report, experiment;
    std::string scenario, controller;
    uint64_t seed = 0;
    bool no_fly = false;
    diagnose::FlightDiagnoseOptions opt;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("log", a->logs, "flight log (CSV, float-sim run --log columns); several: one vehicle's flights,\n"
                                  "diagnosed jointly (one cause must explain all of them; held-out blocks in each)")
      ->required()->check(CLI::ExistingFile);
  cmd->add_option("--model", a->model, "the wrench model the vehicle flies with (the scenario is flown again with it);\n"
                                       "not for an airframe plant (its rotors name their maps)");
  cmd->add_option("--plant", a->plant, "plant file the simulation uses (default: data/plant.json)");
  cmd->add_option("--params", a->params, "vehicle parameters for flying again (default: data/vehicle.json)");
  cmd->add_option("--json", a->json_out, "write the findings here (DESIGN.md contract)");
  cmd->add_option("-o,--output", a->plant_out, "write the extended plant file here");
  cmd->add_option("--report", a->report, "write the HTML report here");
  cmd->add_option("--experiment", a->experiment,
                  "an ambiguous finding: write the manoeuvre that separates its alternatives here, as a trajectory\n"
                  "(float-runtime --reference format), chosen from yaw steps, climb steps, height steps over the\n"
                  "surface, speed sweeps and a hover by the simulated separation of the alternatives' predictions;\n"
                  "fly it (float-sim run --reference FILE --log B.csv) and diagnose both logs jointly. Where no\n"
                  "manoeuvre separates them, nothing is written and the measurement that can is named");
  cmd->add_option("--scenario", a->scenario, "scenario to fly again (default: from the log's comment)");
  cmd->add_option("--controller", a->controller, "controller to fly again with (default: from the log's comment)");
  cmd->add_option("--seed", a->seed, "seed to fly again with (default: from the log's comment)");
  cmd->add_flag("--no-fly", a->no_fly, "do not fly the scenario again");
  cmd->add_option("--alpha", a->opt.engine.alpha, "bound on the chance of any false finding in the flight")->capture_default_str();
  auto* force_opt = cmd->add_option("--min-force", a->opt.min_force_n,
                                    "smallest effect worth a finding on a force axis, N RMS (an airframe plant: scaled\n"
                                    "by its mass over the FLOAT's)")->capture_default_str();
  auto* torque_opt = cmd->add_option("--min-torque", a->opt.min_torque_nm,
                                     "smallest effect worth a finding on a torque axis, N*m RMS (an airframe plant:\n"
                                     "scaled by its mass times rotor arm over the FLOAT's)")->capture_default_str();
  cmd->add_option("--smooth-hz", a->opt.smooth_hz,
                  "bandwidth of the wrench comparison, Hz: measured and predicted wrench through the same\n"
                  "zero-phase Gaussian low-pass (-3 dB here), against the noise of differentiated estimator\n"
                  "velocities and rates; 0: none")
      ->capture_default_str();
  auto* latency_opt = cmd->add_option("--state-latency-s", a->opt.state_latency_s,
                  "how late the logged state is (estimator or motion-capture latency, s); default: the\n"
                  "log's '# state latency S s' comment (float-sim run --log-state estimate writes it), else 0.\n"
                  "A latency left out shows as a lag of every actuator");
  cmd->callback([a, status, latency_opt, force_opt, torque_opt]() {
    const std::string c = "diagnose-flight";
    std::string err, text;
    std::string plant_path = a->plant.empty() ? DefaultDataFileForIdent("plant.json") : a->plant;
    if (plant_path.empty()) {
      *status = Fail(c, "no plant file given and data/plant.json not found (use --plant FILE)");
      return;
    }
    sim::PlantFile plant;
    if (!sim::LoadPlantFile(plant_path, &plant, &err)) {
      *status = Fail(c, err);
      return;
    }
    const bool airframe = plant.params.airframe != nullptr;
    std::vector<CsvTable> logs(a->logs.size());
    double latency = -1;
    for (size_t i = 0; i < logs.size(); ++i) {
      CsvTable& lg = logs[i];
      if (!ReadWholeFile(a->logs[i], &text, &err) || !ParseCsv(text, a->logs[i], report::FlightColumnSpec, &lg, &err)) {
        *status = Fail(c, err);
        return;
      }
      double lat = 0;  // the log says how late its state is
      for (const auto& cm : lg.comments) {
        const size_t at = cm.find("state latency ");
        if (at != std::string::npos) lat = std::strtod(cm.c_str() + at + 14, nullptr);
      }
      latency = latency_opt->count() ? a->opt.state_latency_s : lat;
      if (!(latency >= 0 && latency < 1)) {
        *status = Fail(c, a->logs[i] + ": the state latency must be 0 to 1 s");
        return;
      }
      // Several logs: each moved onto its commands' time line by its own latency, then joined.
      if (a->logs.size() > 1) lg = diagnose::AlignStateTime(lg, latency);
      diagnose::DropTruthOnlyColumns(&lg);  // before anything reads the log
      if (airframe) {  // the ground is no plant key: the rows in the air only
        std::string note;
        CsvTable air;
        if (!diagnose::InAirSegment(lg, plant.params, &air, &note)) {
          *status = Fail(c, a->logs[i] + ": " + note);
          return;
        }
        if (!note.empty()) std::printf("diagnosed%s: %s\n", logs.size() > 1 ? (" " + a->logs[i]).c_str() : "", note.c_str());
        lg = std::move(air);
      }
    }
    a->opt.state_latency_s = logs.size() > 1 ? 0.0 : latency;  // a joined log is aligned already
    CsvTable log;
    std::vector<double> offsets = {0.0};
    if (logs.size() == 1) {
      log = std::move(logs[0]);
    } else {
      if (!diagnose::JoinFlightLogs(logs, &log, &offsets, &err)) {
        *status = Fail(c, err);
        return;
      }
      std::printf("diagnosed jointly: %zu flights of one vehicle (", logs.size());
      for (size_t i = 0; i < logs.size(); ++i)
        std::printf("%s%s from t = %.2f s", i ? ", " : "", a->logs[i].c_str(), logs[i].col("t").front() + offsets[i]);
      std::printf(" in the joined time line)\n");
    }
    ModelFile model;
    if (airframe) {  // another multirotor: its rotors carry their maps
      if (!a->model.empty()) {
        *status = Fail(c, "--model: " + plant_path + " is an airframe plant, whose rotors name their own thrust maps");
        return;
      }
      if (force_opt->count() == 0 || torque_opt->count() == 0) {
        double f = a->opt.min_force_n, t = a->opt.min_torque_nm;
        diagnose::ScaleFlightFloorsToVehicle(plant.params, &f, &t);
        if (force_opt->count() == 0) a->opt.min_force_n = f;
        if (torque_opt->count() == 0) a->opt.min_torque_nm = t;
      }
      if (a->params.empty()) {
        const std::string beside = (std::filesystem::path(plant_path).parent_path() / "vehicle.json").string();
        if (std::filesystem::exists(beside)) a->params = beside;
      }
    } else {
      if (a->model.empty()) {
        *status = Fail(c, "--model FILE is required (the wrench model the vehicle flies with)");
        return;
      }
      if (!LoadModelFile(a->model, &model, &err)) {
        *status = Fail(c, err);
        return;
      }
      plant.params.aero.z_upper_m = model.z_upper_m;  // as float-sim flies it
      plant.params.aero.z_lower_m = model.z_lower_m;
    }
    diagnose::FlightDiagnosis d;
    if (!diagnose::DiagnoseFlight(log, plant.params, a->opt, &d, &err)) {
      *status = Fail(c, err);
      return;
    }
    std::printf("%s", diagnose::FormatFlightDiagnosis(d).c_str());
    nlohmann::json per_log = nlohmann::json::array();
    if (logs.size() > 1) {  // each flight's own held-out gain: one cause must explain all of them
      const std::vector<int> seg = d.before.segment_start;
      for (size_t i = 0; i < seg.size() && i < logs.size(); ++i) {
        const int k0 = seg[i], k1 = i + 1 < seg.size() ? seg[i + 1] : d.before.n;
        std::vector<bool> mask(d.before.n, false);
        for (int k = k0; k < k1; ++k) mask[k] = d.heldout[k];
        double before[6], after[6];
        diagnose::HeldoutRmseOf(d.before, mask, before);
        diagnose::HeldoutRmseOf(d.after, mask, after);
        std::printf("  %s (held out):", a->logs[i].c_str());
        nlohmann::json jb = nlohmann::json::object(), ja = nlohmann::json::object();
        for (int ax = 0; ax < 6; ++ax) {
          std::printf(" %s %.4g -> %.4g", diagnose::kFlightAxis[ax], before[ax], after[ax]);
          jb[diagnose::kFlightAxis[ax]] = before[ax];
          ja[diagnose::kFlightAxis[ax]] = after[ax];
        }
        std::printf("\n");
        per_log.push_back({{"log", a->logs[i]}, {"t_offset_s", offsets[i]}, {"heldout_rmse_before", jb}, {"heldout_rmse_after", ja}});
      }
    }
    const bool imu = d.before.force_source == "imu";
    if (imu || airframe)
      std::printf("measured force: %s\n", imu ? "the IMU's specific force (imu_ax..imu_az) times the mass: measured, not differentiated"
                                             : "differentiated from the logged velocity (the log has no imu_ax..imu_az)");
    diagnose::FlownAgain again;
    bool flown = false;
    diagnose::FlightIdentity id;
    const bool known = logs.size() == 1 && diagnose::FlightIdentityFromLog(log, &id);  // several: no one scenario
    if (!a->scenario.empty()) id.scenario = a->scenario;
    if (!a->controller.empty()) id.controller = a->controller;
    if (a->seed) id.seed = a->seed;
    if (!a->no_fly && (known || (!id.scenario.empty() && !id.controller.empty()))) {
      const std::string params_path = a->params.empty() ? DefaultDataFileForIdent("vehicle.json") : a->params;
      if (params_path.empty()) {
        *status = Fail(c, "flying again needs the vehicle parameters: data/vehicle.json is not in the working directory (use --params FILE, or --no-fly)");
        return;
      }
      VehicleParams vp;
      if (!LoadVehicleParams(params_path, &vp, &err) ||
          !diagnose::FlyAgain(log, id, model, vp, plant.params, d.extended, &again, &err)) {
        *status = Fail(c, err);
        return;
      }
      flown = true;
      std::printf("flown again (%s, %s, seed %llu): position trace RMS vs measured %.1f mm (nominal) -> %.1f mm (extended)\n",
                  id.scenario.c_str(), id.controller.c_str(), static_cast<unsigned long long>(id.seed), again.trace_rmse_before_mm,
                  again.trace_rmse_after_mm);
      for (const auto& [k, v] : again.measured)
        std::printf("  %-22s measured %9.3f  nominal %9.3f  extended %9.3f\n", k.c_str(), v,
                    again.before.count(k) ? again.before.at(k) : NAN, again.after.count(k) ? again.after.at(k) : NAN);
    }
    nlohmann::json experiment;
    diagnose::FlightExperiment ex;
    bool designed_any = false;
    if (!a->experiment.empty()) {
      const diagnose::FlightFinding* amb = nullptr;
      for (const auto& f : d.findings)
        if (f.engine.ambiguous && !amb) amb = &f;
      if (!amb) {
        std::printf("experiment: no finding is ambiguous; %s not written\n", a->experiment.c_str());
        experiment = {{"designed", false}, {"note", "no finding is ambiguous"}};
      } else {
        diagnose::ExperimentSetup es;
        const std::string params_path = a->params.empty() ? DefaultDataFileForIdent("vehicle.json") : a->params;
        if (params_path.empty() || !LoadVehicleParams(params_path, &es.params, &err)) {
          *status = Fail(c, params_path.empty() ? "--experiment flies the alternatives: data/vehicle.json is not in the working "
                                                  "directory (use --params FILE)"
                                                : err);
          return;
        }
        es.model = model;
        diagnose::FlightIdentity fid;
        if (diagnose::FlightIdentityFromLog(logs.size() == 1 ? log : logs[0], &fid) || !fid.controller.empty()) {
          if (!fid.controller.empty()) es.controller = fid.controller;
          es.estimate_state = fid.estimate_state;
        }
        for (const auto& cm : log.comments) es.estimate_state |= cm.find("estimated state") != std::string::npos;
        if (!a->controller.empty()) es.controller = a->controller;
        es.opt = a->opt;
        designed_any = true;
        std::printf("experiment: flying %s against %s in the simulator, each manoeuvre %.0f s ...\n", amb->param.c_str(),
                    amb->engine.alternatives.front().id.c_str(), es.length_s);
        std::fflush(stdout);
        if (!diagnose::DesignFlightExperiment(log, d, *amb, es, &ex, &err)) {
          *status = Fail(c, err);
          return;
        }
        for (const auto& k : ex.candidates)
          std::printf("  %-22s %s\n", k.name.c_str(),
                      k.why_not.empty() ? (std::to_string(k.separation_se).substr(0, 6) + " standard errors apart").c_str()
                                        : ("not flown: " + k.why_not).c_str());
        std::printf("experiment: %s\n", ex.note.c_str());
        if (ex.designed) {
          if (!WriteFileAtomically(a->experiment, FormatTrajectoryCsv(ex.trajectory, diagnose::ExperimentComments(ex)), &err)) {
            *status = Fail(c, err);
            return;
          }
          std::printf("experiment written: %s\n", a->experiment.c_str());
        } else {
          std::printf("experiment: %s not written\n", a->experiment.c_str());
        }
        experiment = diagnose::ExperimentJson(ex, ex.designed ? a->experiment : "");
      }
    }
    nlohmann::json j = diagnose::FlightFindingsJson(d);
    if (!experiment.is_null()) j["experiment_design"] = experiment;
    j["log"] = a->logs.front();
    if (logs.size() > 1) j["logs"] = per_log;
    j["plant"] = plant_path;
    j["model"] = a->model;
    if (imu || airframe) j["measured_force"] = imu ? "imu" : "velocity";
    if (flown) {
      j["flown_again"] = {{"scenario", id.scenario}, {"controller", id.controller}, {"seed", id.seed},
                          {"trace_rmse_before_mm", again.trace_rmse_before_mm}, {"trace_rmse_after_mm", again.trace_rmse_after_mm},
                          {"measured", again.measured}, {"nominal", again.before}, {"extended", again.after}};
    }
    if (!a->json_out.empty() && !WriteFileAtomically(a->json_out, j.dump(2) + "\n", &err)) {
      *status = Fail(c, err);
      return;
    }
    if (!a->plant_out.empty()) {
      sim::PlantFile ext = plant;
      ext.params = d.extended;
      ext.params.aero_model = plant.params.aero_model;
      std::string what;
      for (const auto& f : d.findings) what += (what.empty() ? "" : "; ") + f.axis + ": " + f.param + " " + std::to_string(f.value);
      ext.comment = "extended by float-ident diagnose-flight from " + Joined(a->logs) + " on " + plant_path +
                    (what.empty() ? " (no finding: unchanged)" : ": " + what);
      ext.provenance = {{"log", Joined(a->logs)}, {"plant", plant_path}, {"model", a->model}};
      if (airframe) {  // the base plant's sources travel with it; its maps stay found
        if (!plant.provenance.is_null()) ext.provenance["plant_provenance"] = plant.provenance;
        sim::RebaseAirframeFiles(&ext, plant_path, a->plant_out);
      }
      if (!WriteFileAtomically(a->plant_out, sim::PlantFileJson(ext), &err)) {
        *status = Fail(c, err);
        return;
      }
    }
    if (!a->report.empty()) {
      std::string html;
      if (!report::FlightDiagnosisReport(d, flown ? &again : nullptr, Joined(a->logs), report::GnuplotOptions{}, &html, &err,
                                         designed_any ? &ex : nullptr) ||
          !WriteFileAtomically(a->report, html, &err)) {
        *status = Fail(c, err);
        return;
      }
    }
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddDiagnoseFlightCommand);

}  // namespace flt::cli
