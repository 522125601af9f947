#pragma once
// Vehicle and controller parameters (data/vehicle.json): mass, inertia, the geometric
// controller's gains, the rate PID, and the L1 module's predictor poles and filter bandwidths.
// Loading may allocate and reports errors naming the file (and line:column for JSON syntax);
// the controller reads these once at Configure().
//
// "failsafe" (FailsafeParams: s, Hz, m/s, deg/s, deg, m; actions by name) and "px4_outputs"
// (Px4OutputMap of runtime/loop/vehicle_link.h) are checked for consistency: indices in range
// and distinct, geofence min < max, timeouts longer than one control period.
//
// Units: kg, kg*m^2, 1/s for position/velocity/attitude gains, N*m*s/rad (P), N*m/rad (I),
// N*m*s^2/rad (D), rad/s for L1 predictor poles, Hz for filter cutoffs.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <string>

#include "runtime/loop/vehicle_link.h"

namespace flt {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;

struct GeometricGains {
  Vec3 kp = Vec3(2.0, 2.0, 2.0);     // position -> velocity, 1/s
  Vec3 kv = Vec3(4.0, 4.0, 4.0);     // velocity -> acceleration, 1/s
  Vec3 kr = Vec3(6.0, 6.0, 4.0);     // attitude error -> desired rate, 1/s
  Vec3 rate_p = Vec3(0.3, 0.3, 0.2);
  Vec3 rate_i = Vec3(0.3, 0.3, 0.2);
  Vec3 rate_d = Vec3(0.004, 0.004, 0.0);
  Vec3 rate_i_limit = Vec3(0.3, 0.3, 0.2);  // |integral term| bound, N*m
  double rate_d_cutoff_hz = 30.0;           // low-pass on the derivative term
  double max_accel = 6.0;                    // |desired acceleration| bound, m/s^2
  // A multirotor whose rotors all push along body z (a quadrotor): the desired force sets the
  // attitude (geometric.h). False: the FLOAT, fully actuated, flying the reference's attitude.
  bool underactuated = false;
};

// Which wrench drives the L1 predictor (see flight_controller.h).
enum class PredictorInput { kAchieved, kRequested, kAchievedWhenSaturated };

struct L1Params {
  PredictorInput predictor_input = PredictorInput::kAchievedWhenSaturated;
  Eigen::Matrix<double, 6, 1> as_poles;   // A_s = -diag(as_poles), rad/s (> 0)
  Eigen::Matrix<double, 6, 1> cutoff_hz;  // C(s) = diag(wc/(s+wc)), wc = 2*pi*cutoff
  Eigen::Matrix<double, 6, 1> sigma_limit;  // |sigma_hat| bound per channel (N, N*m)
  L1Params() {
    as_poles << 2, 2, 2, 2, 2, 2;
    cutoff_hz << 1.5, 1.5, 1.5, 2.0, 2.0, 1.0;
    sigma_limit << 6, 6, 8, 0.5, 0.5, 0.3;
  }
};

// What the 100 Hz loop does when a failsafe fires (runtime/loop, docs/runtime.md "Failsafes").
enum class FailsafeAction : uint8_t {
  kNone = 0,
  kFallbackLinear,  // swap to the linear allocator (then descend if that fails too)
  kDescend,         // controlled descent in place at descent_rate_mps, motors off at land_z_m
  kBlindDescent,    // no trusted state: level attitude, hover thrust x blind_thrust_scale,
                    // for blind_descent_s, then motors off
  kMotorsOff,       // motors off, surfaces centred, disarm
  kHandOver,        // the flight stack has taken over (it left offboard): stop commanding at
                    // once, send nothing more (no disarm: the flight stack flies the vehicle)
};
const char* ToString(FailsafeAction a);
// The conditions the loop watches, in the order of the table in docs/runtime.md.
enum class FailsafeKind : uint8_t {
  kOdometryStale = 0,  // no odometry sample with a newer source timestamp for odometry_timeout_s
  kStateInvalid,       // NaN/Inf in the odometry
  kStateOutOfRange,    // speed, body rate or tilt beyond the limits for state_detect_cycles
  kAllocator,          // allocator failed or overran for alloc_max_failures cycles in a row
  kLinkLoss,           // flight-stack peer gone (or no status) for link_timeout_s
  kGeofence,           // position outside [geofence_min_m, geofence_max_m]
  kOperatorStop,       // SIGINT / SIGTERM
  // The flight stack's own decisions in flight (fixed actions, not configurable):
  kFlightStackDisarmed,  // it disarmed by itself (PX4: auto preflight / land disarm, a
                         // failsafe, the pilot): motors-off, nothing more sent
  kFlightStackMode,      // it left offboard (PX4: Hold, its own failsafe, the pilot): hand-over
  kCount
};
const char* ToString(FailsafeKind k);  // "odometry-stale", "state-invalid", ...

// vehicle.json "failsafe": thresholds, detection times and the action per condition.
struct FailsafeParams {
  double odometry_timeout_s = 0.1;     // stale odometry
  double odometry_rate_min_hz = 50.0;  // start-up check: odometry must arrive this fast
  double link_timeout_s = 0.3;         // link loss
  double startup_timeout_s = 30.0;     // link + odometry + offboard + arm must happen by then
  double heartbeat_s = 1.0;            // offboard heartbeat streamed before the mode switch
  double state_max_speed_mps = 5.0;
  double state_max_rate_dps = 400.0;
  double state_max_tilt_deg = 60.0;
  int state_detect_cycles = 3;
  Vec3 geofence_min_m = Vec3(-5, -5, -0.5);
  Vec3 geofence_max_m = Vec3(5, 5, 5);
  int alloc_max_failures = 3;          // consecutive failed/overrun cycles
  double alloc_overrun_share = 0.5;    // a solve longer than this share of the cycle overruns
  double descent_rate_mps = 0.3;
  double land_z_m = 0.1;               // controlled descent ends (motors off) at this height
  double descent_max_s = 20.0;         // controlled descent gives up (motors off) after this
  double touchdown_s = 1.0;            // descent ends: commanded 0.2 m below, not sinking, this long
  double blind_thrust_scale = 0.92;    // blind descent: share of the hover thrust
  double blind_descent_s = 3.0;
  FailsafeAction end_action = FailsafeAction::kDescend;  // when the reference ends
  std::array<FailsafeAction, static_cast<int>(FailsafeKind::kCount)> action = {
      FailsafeAction::kBlindDescent,    // odometry-stale
      FailsafeAction::kBlindDescent,    // state-invalid
      FailsafeAction::kDescend,         // state-out-of-range
      FailsafeAction::kFallbackLinear,  // allocator
      FailsafeAction::kMotorsOff,       // link-loss (PX4's own offboard-loss failsafe acts;
                                        // the loop sends no disarm after it)
      FailsafeAction::kDescend,         // geofence
      FailsafeAction::kDescend,         // operator-stop (a second signal: motors off)
      FailsafeAction::kMotorsOff,       // flight-stack-disarmed (fixed)
      FailsafeAction::kHandOver,        // flight-stack-mode (fixed)
  };
};

struct VehicleParams {
  double mass_kg = 1.85;
  Mat3 inertia = Vec3(0.021, 0.019, 0.016).asDiagonal();
  double gravity = 9.81;
  double control_rate_hz = 100.0;
  GeometricGains gains;
  L1Params l1;
  FailsafeParams failsafe;
  Px4OutputMap px4_outputs;  // used only by the PX4 link (runtime/io/px4)
};

bool ParseVehicleParams(const std::string& text, const std::string& source, VehicleParams* out,
                        std::string* error);
bool LoadVehicleParams(const std::string& path, VehicleParams* out, std::string* error);

}  // namespace flt
