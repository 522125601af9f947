#include "ident/flightlog/frames.h"

#include <cmath>
#include <map>

namespace flt::flightlog {

namespace {
// T = diag(1, -1, -1): NED -> x north, y west, z up; FRD -> FLU.
Eigen::Vector3d FlipYZ(const Eigen::Vector3d& v) { return {v.x(), -v.y(), -v.z()}; }
}  // namespace

Eigen::Vector3d WorldToOurs(WorldFrame f, const Eigen::Vector3d& v) { return f == WorldFrame::kNed ? FlipYZ(v) : v; }
Eigen::Vector3d BodyToOurs(BodyFrame f, const Eigen::Vector3d& v) { return f == BodyFrame::kFrd ? FlipYZ(v) : v; }

Eigen::Quaterniond QuatToOurs(WorldFrame w, BodyFrame b, const Eigen::Quaterniond& q_in) {
  // R_ours = Tw R Tb with T = diag(1,-1,-1) a rotation by pi about x: q_T = (0, 1, 0, 0).
  Eigen::Quaterniond q = q_in;
  const Eigen::Quaterniond t(0, 1, 0, 0);
  if (w == WorldFrame::kNed) q = t * q;
  if (b == BodyFrame::kFrd) q = q * t.conjugate();
  const double n = q.norm();
  if (!(n > 0) || !std::isfinite(n)) {
    const double nan = std::nan("");
    return Eigen::Quaterniond(nan, nan, nan, nan);
  }
  q.coeffs() /= n;
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

Eigen::Quaterniond QuatFromScalarLast(double x, double y, double z, double w) { return Eigen::Quaterniond(w, x, y, z); }

Eigen::Vector3d WorldVectorToBody(const Eigen::Quaterniond& q, const Eigen::Vector3d& v_world) {
  return q.conjugate() * v_world;
}

bool FlightUnitFactor(const std::string& quantity, const std::string& unit_in, double* factor) {
  std::string u;
  for (char c : unit_in)
    if (c != ' ') u += c;
  static const std::map<std::string, std::map<std::string, double>> table = {
      {"m", {{"m", 1}, {"mm", 1e-3}, {"cm", 1e-2}, {"", 1}}},
      {"m/s", {{"m/s", 1}, {"mm/s", 1e-3}, {"", 1}}},
      {"rad", {{"rad", 1}, {"deg", kDegToRad}, {"", 1}}},
      {"rad/s", {{"rad/s", 1}, {"deg/s", kDegToRad}, {"dps", kDegToRad}, {"", 1}}},
      {"m/s^2", {{"m/s^2", 1}, {"m/s2", 1}, {"m/s²", 1}, {"g", kStandardGravity}, {"mg", 1e-3 * kStandardGravity},
                 {"", 1}}},
      {"s", {{"s", 1}, {"ms", 1e-3}, {"us", 1e-6}, {"µs", 1e-6}, {"ns", 1e-9}, {"", 1}}},
      {"V", {{"V", 1}, {"v", 1}, {"mV", 1e-3}, {"", 1}}},
      {"A", {{"A", 1}, {"a", 1}, {"mA", 1e-3}, {"", 1}}},
      {"1", {{"", 1}}},
  };
  const auto q = table.find(quantity);
  if (q == table.end()) return false;
  const auto f = q->second.find(u);
  if (f == q->second.end()) return false;
  *factor = f->second;
  return true;
}

}  // namespace flt::flightlog
