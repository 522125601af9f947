#pragma once
// The airframe as data (plant file key "airframe", docs/airframes.md): a vehicle's rotors and
// control surfaces, where each sits, which way it pushes, which command it reads, and its
// thrust and torque maps from identified model files. Left out of a plant file, the vehicle is
// the FLOAT (the coaxial wrench model of runtime/model); this is every other multirotor.
//
// Frames: body x forward, y left, z up (DESIGN.md); positions in m from the point the vehicle
// parameters call the centre of mass. A rotor's map is a model file (DESIGN.md model contract)
// whose component is ONE rotor's thrust in N (`Fz`) or reaction torque in N*m (`Tz`) as a
// polynomial in `eta1` (that rotor's command, fraction 0..1) and optionally the auxiliary
// `vbat` (V); a surface's map is its force in N along its axis in `eta1` (the command of the
// rotor whose wake it sits in), `theta1` (its deflection, deg) and optionally `vbat`.
//
// Spin: "ccw" or "cw" seen from the tip of the thrust axis (from above for a rotor pushing up).
// A ccw rotor's drag torque turns the body cw: its reaction torque is -Q * axis; a cw rotor's is
// +Q * axis. Q is |Tz map| or torque_per_thrust_m * thrust.
//
// Parsing and loading may allocate and report errors at file:line:column; the evaluation
// functions (RotorMap::Eval, AirframeRotor::Thrust, ...) never allocate and never throw.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "runtime/io/json_fields.h"
#include "runtime/model/model_file.h"
#include "runtime/model/polynomial.h"

namespace flt {

// The Allocator interface's command vector has six entries: an airframe has at most six
// actuators (rotor and surface commands), e.g. a quadrotor or a hexarotor.
inline constexpr int kMaxAirframeActuators = 6;

// A component of an identified model file, evaluated with the variables an actuator supplies.
struct ActuatorMap {
  std::string file, component;             // as written (file relative to the plant file's folder)
  std::shared_ptr<const ModelFile> model;  // set by LoadAirframeMaps
  Polynomial poly;
  int vbat_var = -1;  // polynomial index of the auxiliary vbat; -1: the map does not use it
  double vbat_mid = std::numeric_limits<double>::quiet_NaN();  // middle of its fitted vbat range
  // Thrust maps: the command below which the map stops rising (its minimum over [0, 1] at
  // vbat_mid; 0 for a map that rises from 0): the lowest command an allocator issues.
  double eta_floor = 0.0;
  bool loaded() const { return model != nullptr; }
  // Value at command eta, voltage vbat (ignored when the map does not use it), deflection theta (deg).
  double Eval(double eta, double vbat, double theta = 0.0) const noexcept;
  // Value and d/d eta.
  double EvalGrad(double eta, double vbat, double* d_eta) const noexcept;
};

enum class Spin { kCcw, kCw };

struct AirframeRotor {
  std::string name, command;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  // unit thrust direction, body frame
  Spin spin = Spin::kCcw;
  ActuatorMap thrust;  // N
  ActuatorMap torque;  // N*m, used when torque_per_thrust_m is NaN
  double torque_per_thrust_m = std::numeric_limits<double>::quiet_NaN();
  std::string torque_source;  // where the coefficient comes from (required with it)
  double radius_m = std::numeric_limits<double>::quiet_NaN();  // NaN: ground_effect.rotor_radius_m
  int actuator = -1;  // index into Airframe::actuators

  // -1 for ccw, +1 for cw: the reaction torque is reaction_sign() * Q * axis.
  double reaction_sign() const { return spin == Spin::kCcw ? -1.0 : 1.0; }
  // Thrust at command eta and voltage vbat, N (the map, never below 0).
  double Thrust(double eta, double vbat) const noexcept;
  // Drag torque magnitude Q, N*m, at the command and the thrust it produced.
  double DragTorque(double eta, double vbat, double thrust) const noexcept;
};

struct AirframeSurface {
  std::string name, command, rotor;  // rotor: the one whose wake the surface sits in
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d force_axis = Eigen::Vector3d::UnitX();  // unit, body frame: positive deflection pushes along it
  ActuatorMap force;  // N along force_axis
  int actuator = -1, rotor_index = -1;
};

struct Airframe {
  std::string name, comment;
  std::vector<AirframeRotor> rotors;
  std::vector<AirframeSurface> surfaces;
  std::vector<std::string> actuators;  // distinct commands, in order of first use: log columns u_<name>
  // The key as read, in the file's key order (a plant file writer puts it back verbatim; the
  // plant file parser sets it from the text, ParseAirframe alone sorts the keys).
  nlohmann::ordered_json json;

  int num_actuators() const { return static_cast<int>(actuators.size()); }
  int actuator_index(const std::string& command) const;
  // True when any map is a function of vbat (the allocator then needs the measured voltage).
  bool uses_vbat() const;
  // A voltage inside every vbat range the maps were fitted on (the first map's middle), or NaN.
  double nominal_vbat() const;
};

// Parses the "airframe" object at path `where` of a document read by `r` (model files are
// named, not loaded). False with the reader's error.
bool ParseAirframe(const nlohmann::json& obj, const JsonFieldReader::Path& where, JsonFieldReader& r,
                   Airframe* out);
// Loads every map's model file (a relative path against base_dir; one load per file) and checks
// each map's variables and that every rotor's thrust rises with its command. "file: ..." errors.
bool LoadAirframeMaps(const std::string& base_dir, Airframe* af, std::string* error);
// The airframe of a plant file, parsed and loaded, for a program that needs only the vehicle's
// actuators (the runtime, PX4's SIH set-up); the other keys are left to sim/plant's parser.
// *has_airframe false (and true returned) when the file has no "airframe" key: the FLOAT.
bool LoadAirframeOfPlantFile(const std::string& plant_path, Airframe* out, bool* has_airframe,
                             std::string* error);

// The body wrench [Fx Fy Fz Tx Ty Tz] per newton of each rotor's thrust (6 x rotors), about the
// point com (body frame, from the plant's reference point). Column i:
//   [a_i; (p_i - com) x a_i + s_i k_i a_i],  s_i = reaction_sign(), k_i = Q_i / T_i
// with k_i the torque-per-thrust coefficient, or the torque map over the thrust map at the
// command giving thrust_per_rotor_n (the linearisation about hover) at voltage vbat.
Eigen::Matrix<double, 6, Eigen::Dynamic> RotorEffectiveness(const Airframe& af, const Eigen::Vector3d& com,
                                                            double thrust_per_rotor_n, double vbat);
// The command at which rotor r gives thrust t at voltage vbat, within [eta_floor, 1] (bisection
// to 1e-9; the bound when t is outside the thrusts there). Never allocates.
double InverseThrust(const AirframeRotor& r, double t, double vbat) noexcept;

}  // namespace flt
