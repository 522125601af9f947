#pragma once
// Replay of a flight log through a plant (sim/plant): the logged actuator commands through the
// plant's actuator dynamics and aerodynamics at the logged states, against the measured motion.
// Only what a real vehicle logs is read: t, position x y z, velocity vx vy vz, attitude qw..qz,
// body rates wx wy wz, the commands u_eta1 ... u_delta2 (another airframe: u_<actuator> of its
// plant file), vbat, the rotor heights h_upper / h_lower (an airframe: h_<rotor>; from the
// position and the scene; without them: height above a floor at z = 0), and the IMU's specific
// force imu_ax..imu_az where the log has it. Never the simulator's truth-only columns (wt_*,
// act_*, payload_kg).
//
// An airframe plant (sim::PlantParams::airframe): the predicted wrench is its rotors' (each
// rotor's lag, thrust map at the logged vbat, gain, ground effect at its hub, arm and reaction
// torque about the offset CoM), the body drag and the rotors' in-plane drag (drag.rotor) at the
// airspeed. With imu_ax..imu_az the measured force is the mass times the IMU's specific force
// (interval mean of its two rows): measured, not differentiated (force_source says which).
//
// Per control interval k (t_k to t_k+1, commands held): measured body wrench from the logged
// motion, m R^T (dv/dt + g e_z) and J dw/dt + w x J w (differences of logged velocities and
// rates, mid-interval attitude and rates), against the predicted wrench: the interval mean of
// the plant's aerodynamic wrench (actuators integrated at 1 kHz, thrust gains from battery,
// rotor gain and ground effect at the logged heights, torque about the offset CoM) plus drag
// at the mid-interval airspeed. Residual = measured - predicted, per axis Fx Fy Fz Tx Ty Tz.
//
// A vehicle logs its estimator's state: late by the estimator's latency and noisy. The
// velocity and rate differences over one 10 ms interval amplify that noise (4 mm/s of velocity
// noise is 1.0 N of force noise per interval on this 1.85 kg vehicle, rising with frequency), and the
// controller's commands react to the same noise. With smooth_hz > 0 the measured and the
// predicted wrench both pass the same zero-phase Gaussian low-pass (-3 dB at smooth_hz): the
// smoothing derivative of the measured motion, and the prediction attenuated alike, so neither
// lags the other; every sensitivity a diagnosis builds from the replay gets the same filter
// (SmoothRows). AlignStateTime moves the logged state onto the commands' time line.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "runtime/io/csv_table.h"
#include "sim/flight/truth_plant.h"

namespace flt::diagnose {

// A log may hold several flights of one vehicle, one after another (JoinFlightLogs): a gap in t
// of more than kSegmentGapS starts a new segment. The replay restarts the actuators at a
// segment's first command and the low-pass never reaches across a gap; the interval that spans
// a gap (FlightReplay::gap) holds the values of the one before it and is never fitted.
constexpr double kSegmentGapS = 1.0;
constexpr double kJoinGapS = 2.0;  // the gap JoinFlightLogs leaves between two logs

// The first row of each segment of a time column (always 0 first).
std::vector<int> SegmentStarts(const std::vector<double>& t);

// Several flight logs of one vehicle as one (diagnose-flight's joint diagnosis): each log's
// time shifted to start kJoinGapS after the previous one's end (offsets[i]: what was added to
// log i's t, s), the columns of the first log (every other log must have them all; extra
// columns are dropped), comments of every log. False and a message naming the log otherwise.
bool JoinFlightLogs(const std::vector<CsvTable>& logs, CsvTable* out, std::vector<double>* offsets, std::string* error);

struct FlightReplay {
  int n = 0;                      // intervals
  std::vector<double> t;          // interval start, s
  std::vector<char> gap;          // per interval: it spans a gap between segments (left out)
  std::vector<int> segment_start; // first interval of each segment (0 first)
  Eigen::MatrixXd measured, predicted, residual;  // n x 6 (N, N*m), body frame
  // n x 6 per rotor: d(wrench)/d(rotor gain) of rotor i in columns 6i..6i+5 (the FLOAT: upper,
  // lower; an airframe: its rotors in order).
  Eigen::MatrixXd rotor_dgain;
  int rotors = 2;                 // rotors of the plant (the FLOAT's two, or the airframe's)
  Eigen::MatrixXd rotor_thrust;   // n x rotors: each rotor's mean thrust, N (airframes; FLOAT: empty)
  // Where the measured force comes from: "imu" (the log's imu_ax..az specific force times the
  // mass: measured) or "velocity" (m R^T (dv/dt + g e_z), differentiated from the logged velocity).
  std::string force_source = "velocity";
  Eigen::MatrixXd airspeed_body;  // n x 3, m/s
  Eigen::MatrixXd rates;          // n x 3, rad/s (mid-interval)
  Eigen::MatrixXd accel_g_body;   // n x 3: R^T (a + g e_z), m/s^2
  Eigen::MatrixXd aero_force;     // n x 3: predicted aerodynamic force, N
  Eigen::MatrixXd force_needed;   // n x 3: predicted force (aero + drag), N, not low-passed
  Eigen::MatrixXd act_rate;       // n x 6: command rate of change (per s, deg/s for surfaces)
  std::vector<std::vector<double>> h_over_r, ge_nominal;  // per rotor, per interval
  std::vector<double> vbat, speed;
  Eigen::MatrixXd sigma;          // n x 6 logged L1 estimate (NaN when the log has none)
  double smooth_hz = 0;           // the low-pass measured and predicted went through (0: none)
};

// The zero-phase Gaussian low-pass with its -3 dB point at hz, over the rows of m (each column
// a series sampled at the times t, nearly uniform), each segment (SegmentStarts) on its own
// (t are a replay's interval starts: the last row before a gap spans it and is left out);
// near a segment's ends the kernel is renormalised over the rows there are. hz <= 0: no
// change. Its standard deviation in rows is KernelSigmaRows (sqrt(ln 2) / (2 pi hz dt), dt the
// median step).
void SmoothRows(Eigen::MatrixXd* m, const std::vector<double>& t, double hz);
double KernelSigmaRows(const std::vector<double>& t, double hz);

// The log with its state columns (x y z, vx vy vz, qw..qz, wx wy wz and the heights h_upper,
// h_lower, derived from the state) moved earlier by latency_s: row k then holds the state
// logged at t_k + latency_s (linear interpolation; the quaternion renormalised), the state the
// vehicle had at t_k when the estimator is latency_s late. Rows past the last state are dropped
// (of each segment: a joined log's flights are aligned one by one).
CsvTable AlignStateTime(const CsvTable& log, double latency_s);

// The simulator's truth-only columns (wt_*, act_*, payload_kg) removed: what a vehicle logs.
void DropTruthOnlyColumns(CsvTable* log);

// The columns a replay through `plant` needs (the FLOAT's without it); the error names what is missing.
bool CheckFlightLog(const CsvTable& log, const sim::PlantParams& plant, std::string* error);
bool CheckFlightLog(const CsvTable& log, std::string* error);
bool ReplayFlight(const CsvTable& log, const sim::PlantParams& plant, FlightReplay* out, std::string* error,
                  double smooth_hz = 0);

// An airframe's flight log cut to what a replay can explain: where a rotor stops in it, the
// longest run of rows in the air (every rotor's command above 5 % and, where the log has z,
// 0.1 m above where it stood: flightlog::InAir), less 0.5 s at each end (take-off and landing:
// the ground pushes back, which no plant key models); a log whose rotors never stop is whole. *note says what was kept. False (and *note why) when fewer than 20
// such rows remain. The FLOAT's logs (no airframe) are kept whole.
bool InAirSegment(const CsvTable& log, const sim::PlantParams& plant, CsvTable* out, std::string* note);

// The smallest effects worth a finding (diagnose-flight's defaults, 0.05 N and 0.004 N*m, set
// for the 1.85 kg FLOAT) scaled to an airframe plant: force by its mass, torque by its mass
// times its largest rotor arm (the FLOAT's lever: 0.105 m). The FLOAT's are unchanged.
void ScaleFlightFloorsToVehicle(const sim::PlantParams& plant, double* min_force_n, double* min_torque_nm);

// Short-horizon prediction: from each logged state (every `stride` rows) integrate the plant
// with the logged commands for `horizon` rows and compare with the logged position; RMS of the
// position error at the horizon, m, over the rows where mask (per log row, may be empty) holds.
double HorizonError(const CsvTable& log, const sim::PlantParams& plant, int horizon, int stride,
                    const std::vector<bool>& mask);

}  // namespace flt::diagnose
