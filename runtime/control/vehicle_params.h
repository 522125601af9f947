#pragma once
// Vehicle and controller parameters (data/vehicle.json): mass, inertia, the geometric
// controller's gains, the rate PID, and the L1 module's predictor poles and filter bandwidths.
// Loading may allocate and reports errors naming the file (and line:column for JSON syntax);
// the controller reads these once at Configure().
//
// Units: kg, kg*m^2, 1/s for position/velocity/attitude gains, N*m*s/rad (P), N*m/rad (I),
// N*m*s^2/rad (D), rad/s for L1 predictor poles, Hz for filter cutoffs.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <string>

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

struct VehicleParams {
  double mass_kg = 1.85;
  Mat3 inertia = Vec3(0.021, 0.019, 0.016).asDiagonal();
  double gravity = 9.81;
  double control_rate_hz = 100.0;
  GeometricGains gains;
  L1Params l1;
};

bool ParseVehicleParams(const std::string& text, const std::string& source, VehicleParams* out,
                        std::string* error);
bool LoadVehicleParams(const std::string& path, VehicleParams* out, std::string* error);

}  // namespace flt
