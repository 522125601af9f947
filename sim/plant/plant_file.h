#pragma once
// The plant file (DESIGN.md "Plant file"): the flight simulator's truth as data.
//   {"format": "float-plant", "version": 1, "aero": {"source": "builtin"} | {"source": "model",
//    "file": "model.json"}, "mass_kg", "inertia_kgm2", "cg_offset_m", "rotor_gain",
//    "motor_tau_s", "servo_tau_s", "servo_rate_dps", "drag": {"linear", "quadratic", "angular"},
//    "ground_effect": {"law", "h_over_r", "gain", "rotor_radius_m"}, "wind_mps", "battery": {...},
//    "gravity_mps2", "surface_gain" [upper, lower] (lift of the control surfaces, built-in aero
//    only), "payload_mount": {"offset_m" [x, y, z] (where the vehicle carries a scenario's
//    payload, body frame, m; replaces the scenario's point), "download_per_thrust" (the rotor
//    wake's download on the payload per newton of rotor thrust)}, "comment", "provenance"}
// A key left out takes the nominal value (data/plant.json, the PlantParams defaults); an unknown
// key is refused. Errors name file:line:column of the offending value. "ground_effect.gain" is
// one array (both rotors) or two ([upper, lower]); a "model" aero file is resolved against the
// plant file's folder. The battery object: "v_full_v", "v_drop_per_ah", "r_internal_ohm",
// "power_w_per_n15", "power_base_w", "thrust_exponent", "sag" (true: thrust follows the voltage).
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "sim/flight/truth_plant.h"

namespace flt::sim {

constexpr const char* kPlantFormat = "float-plant";
constexpr int kPlantVersion = 1;

struct PlantFile {
  PlantParams params;
  std::string aero_file;  // as written in the file ("" for builtin)
  std::string comment;
  nlohmann::json provenance;  // free-form, kept as read
};

// Parses the text only (a "model" aero file is named, not loaded).
bool ParsePlantFile(std::string_view text, const std::string& source, PlantFile* out, std::string* error);
// Reads, parses and loads the aero model file when there is one.
bool LoadPlantFile(const std::string& path, PlantFile* out, std::string* error);
// Every key, in the contract's order (the writer of float-ident diagnose-flight -o).
std::string PlantFileJson(const PlantFile& f);
// An airframe's map files are relative to the plant file's folder: a copy of the plant written
// to another folder has them rewritten relative to that one (absolute paths stay).
void RebaseAirframeFiles(PlantFile* f, const std::string& from_plant_path, const std::string& to_plant_path);

}  // namespace flt::sim
