// NanoBench CSV (realdata/nanobench-cf21/SOURCE.md) -> the flight-log contract.
#include <cstdio>
#include <set>

#include "ident/flightlog/flight_import.h"

namespace flt::flightlog {

bool ImportNanobench(std::string_view text, const std::string& source, const FlightImportOptions& opt,
                     FlightImport* out, std::string* error) {
  if (!(opt.pwm_full > 0)) {
    *error = "--pwm-full must be positive";
    return false;
  }
  static const char* kNeed[] = {"t",        "px",       "py",       "pz",       "qx",        "qy",
                                "qz",       "qw",       "vx",       "vy",       "vz",        "wx_vicon",
                                "wy_vicon", "wz_vicon", "imu_acc_x", "imu_acc_y", "imu_acc_z", "imu_gyro_x",
                                "imu_gyro_y", "imu_gyro_z", "motor_motor_m1", "motor_motor_m2", "motor_motor_m3",
                                "motor_motor_m4", "pwr_pm_vbat"};
  // The columns the contract needs: a finite number in every row, motor commands within the
  // PWM's range; the reader names file:line:column of any cell that is not. Others: optional.
  const std::string pwm_unit = "PWM counts (check --pwm-full)";
  CsvTable in;
  const auto spec = [&](std::string_view name) {
    ColumnSpec s;
    s.kind = ColumnSpec::kAuxiliary;
    for (const char* c : kNeed)
      if (name == c) s.kind = ColumnSpec::kRequired;
    if (name.rfind("motor_motor_m", 0) == 0) {
      s.min = 0;
      s.max = opt.pwm_full;
      s.unit = pwm_unit;
    }
    return s;
  };
  if (!ParseCsv(text, source, spec, &in, error)) return false;
  for (const char* c : kNeed)
    if (!in.has(c)) {
      *error = source + ":1: no column '" + c + "' (a NanoBench flight has t, px..pz, qx..qw, vx..vz, wx_vicon.., "
               "imu_acc_*, imu_gyro_*, motor_motor_m1..m4, pwr_pm_vbat)";
      return false;
    }
  const size_t n = in.rows();
  CsvTable& o = out->log;
  std::vector<double> t(n), x(n), y(n), z(n), vx(n), vy(n), vz(n), qw(n), qx(n), qy(n), qz(n), wx(n), wy(n), wz(n);
  std::vector<double> ax(n), ay(n), az(n), gx(n), gy(n), gz(n), vbat(n);
  std::vector<std::vector<double>> u(4, std::vector<double>(n));
  for (size_t r = 0; r < n; ++r) {
    auto c = [&](const char* name) { return in.col(name)[r]; };
    t[r] = c("t");
    // Vicon: world frame z up already; quaternion scalar last, body -> world.
    const Eigen::Vector3d p = WorldToOurs(WorldFrame::kZUp, {c("px"), c("py"), c("pz")});
    const Eigen::Vector3d v = WorldToOurs(WorldFrame::kZUp, {c("vx"), c("vy"), c("vz")});
    const Eigen::Quaterniond q = QuatToOurs(WorldFrame::kZUp, BodyFrame::kFlu, QuatFromScalarLast(c("qx"), c("qy"), c("qz"), c("qw")));
    // Vicon's rates are in the world frame: rotate into the body.
    const Eigen::Vector3d w = WorldVectorToBody(q, WorldToOurs(WorldFrame::kZUp, {c("wx_vicon"), c("wy_vicon"), c("wz_vicon")}));
    // The Crazyflie's IMU: body frame FLU, specific force in g, gyro in rad/s (SOURCE.md).
    const Eigen::Vector3d f = BodyToOurs(BodyFrame::kFlu, {c("imu_acc_x"), c("imu_acc_y"), c("imu_acc_z")}) * kStandardGravity;
    const Eigen::Vector3d g = BodyToOurs(BodyFrame::kFlu, {c("imu_gyro_x"), c("imu_gyro_y"), c("imu_gyro_z")});
    x[r] = p.x(), y[r] = p.y(), z[r] = p.z(), vx[r] = v.x(), vy[r] = v.y(), vz[r] = v.z();
    qw[r] = q.w(), qx[r] = q.x(), qy[r] = q.y(), qz[r] = q.z();
    wx[r] = w.x(), wy[r] = w.y(), wz[r] = w.z();
    ax[r] = f.x(), ay[r] = f.y(), az[r] = f.z(), gx[r] = g.x(), gy[r] = g.y(), gz[r] = g.z();
    for (int m = 0; m < 4; ++m) u[m][r] = c(("motor_motor_m" + std::to_string(m + 1)).c_str()) / opt.pwm_full;
    vbat[r] = c("pwr_pm_vbat");
  }
  o.add_column("t", t);
  o.add_column("x", x), o.add_column("y", y), o.add_column("z", z);
  o.add_column("vx", vx), o.add_column("vy", vy), o.add_column("vz", vz);
  o.add_column("qw", qw), o.add_column("qx", qx), o.add_column("qy", qy), o.add_column("qz", qz);
  o.add_column("wx", wx), o.add_column("wy", wy), o.add_column("wz", wz);
  // The setpoint, where logged, as the contract's references.
  for (const char* a : {"x", "y", "z"}) {
    const std::string s = std::string("sp_ctrltarget_") + a;
    if (in.has(s)) o.add_column(std::string(a) + "_ref", in.col(s));
  }
  for (int m = 0; m < 4; ++m) o.add_column("u_m" + std::to_string(m + 1), u[m]);
  o.add_column("vbat", vbat);
  o.add_column("imu_ax", ax), o.add_column("imu_ay", ay), o.add_column("imu_az", az);
  o.add_column("imu_wx", gx), o.add_column("imu_wy", gy), o.add_column("imu_wz", gz);
  if (in.has("pid_controller_cmd_thrust")) o.add_column("cmd_thrust", in.col("pid_controller_cmd_thrust"));
  o.line_of_row = in.line_of_row;

  std::set<std::string> used(std::begin(kNeed), std::end(kNeed));
  for (const char* s : {"sp_ctrltarget_x", "sp_ctrltarget_y", "sp_ctrltarget_z", "pid_controller_cmd_thrust"}) used.insert(s);
  std::string dropped;
  for (const auto& c : in.names)
    if (!used.count(c)) dropped += " " + c;
  char pwm[64];
  std::snprintf(pwm, sizeof pwm, "%g", opt.pwm_full);
  auto& cm = out->comments;
  cm.push_back("imported from " + source + " by float-ident import-flight nanobench (NanoBench, Crazyflie 2.1 under Vicon)");
  cm.push_back("x y z, vx vy vz: Vicon, world frame z up (m, m/s); qw qx qy qz: Vicon's qx qy qz qw (scalar last) "
               "reordered, body -> world");
  cm.push_back("wx wy wz: Vicon's world-frame rates rotated into the body frame (R^T w); imu_wx..wz: the gyro (rad/s, body)");
  cm.push_back("imu_ax imu_ay imu_az: the IMU's specific force, imu_acc_* (g) * 9.80665 m/s^2, body frame FLU");
  cm.push_back(std::string("u_m1..u_m4: motor_motor_m1..m4 / ") + pwm +
               " (the firmware's motor log group: the command before any battery compensation in its motor driver; "
               "Crazyflie order M1 front-right, M2 back-right, M3 back-left, M4 front-left)");
  cm.push_back("vbat: pwr_pm_vbat (V, the Crazyflie's battery reading); x_ref y_ref z_ref: sp_ctrltarget_*; "
               "cmd_thrust: pid_controller_cmd_thrust (the controller's thrust command)");
  if (!dropped.empty()) cm.push_back("dropped (estimator, Euler angles, PID terms):" + dropped);
  out->latency_how = "Vicon on the host clock against the onboard topics; not stated by the dataset";
  out->onboard_late = true;
  return true;
}

}  // namespace flt::flightlog
