// PX4 ULog -> the flight-log contract. Topics (instance 0 of each):
//   commands  actuator_motors.control[i] (0..1; NaN: stopped -> 0), else actuator_outputs.output[i]
//             (us, (v - --pwm-min) / (--pwm-max - --pwm-min)); one row per message: the control step
//   state     vehicle_odometry (position, q, velocity, angular_velocity; pose_frame 1 NED / 2 FRD,
//             velocity_frame 1 NED / 2 FRD / 3 body FRD), else vehicle_local_position (x y z,
//             vx vy vz, NED) + vehicle_attitude (q, FRD -> NED) + vehicle_angular_velocity (xyz, FRD)
//   IMU       sensor_combined (accelerometer_m_s2, gyro_rad; body FRD)
//   battery   battery_status (voltage_v, else voltage_filtered_v; current_a)
// Every stream is interpolated onto the command stream's times (streams.h).
#include <cstdio>
#include <map>

#include "ident/flightlog/flight_import.h"
#include "ident/flightlog/streams.h"
#include "ident/flightlog/ulog_reader.h"

namespace flt::flightlog {

namespace {

// A stream of a topic's fields (s, converted later), or an empty stream when a field is absent.
bool TopicStream(const UlogTopic& t, const std::vector<std::string>& fields, const std::vector<std::string>& names,
                 Stream* s) {
  std::vector<int> idx;
  for (const auto& f : fields) {
    const int i = t.field(f);
    if (i < 0) return false;
    idx.push_back(i);
  }
  s->name = "topic " + t.name;
  s->channels = names;
  s->values.assign(names.size(), {});
  for (size_t r = 0; r < t.timestamp_us.size(); ++r) {
    const double ts = t.timestamp_us[r] * 1e-6;
    if (!s->t.empty() && ts < s->t.back()) continue;  // a message out of order: skipped
    s->t.push_back(ts);
    for (size_t k = 0; k < idx.size(); ++k) s->values[k].push_back(t.values[idx[k]][r]);
  }
  return true;
}

std::vector<std::string> Indexed(const std::string& base, int n) {
  std::vector<std::string> v;
  for (int i = 0; i < n; ++i) v.push_back(base + "[" + std::to_string(i) + "]");
  return v;
}

}  // namespace

bool ImportUlog(std::string_view bytes, const std::string& source, const FlightImportOptions& opt, FlightImport* out,
                std::string* error) {
  UlogFile f;
  const std::set<std::string> wanted = {"actuator_motors",        "actuator_outputs", "vehicle_odometry",
                                        "vehicle_local_position", "vehicle_attitude", "vehicle_angular_velocity",
                                        "sensor_combined",        "battery_status"};
  if (!ReadUlog(bytes, source, wanted, opt.progress, &f, error)) return false;
  auto& cm = out->comments;
  cm.push_back("imported from " + source + " by float-ident import-flight ulog (PX4 ULog version " +
               std::to_string(f.version) + (f.info.count("sys_name") ? ", " + f.info["sys_name"] : "") +
               (f.info.count("ver_sw") ? " " + f.info["ver_sw"] : "") + ")");
  std::vector<Stream> streams;
  std::vector<std::string> used;
  // Commands: the base stream.
  int nmotors = 0;
  if (const UlogTopic* m = f.find("actuator_motors")) {
    for (int i = 0; i < 16; ++i) {
      const int c = m->field("control[" + std::to_string(i) + "]");
      if (c < 0) break;
      for (double v : m->values[c])
        if (std::isfinite(v)) nmotors = std::max(nmotors, i + 1);
    }
    Stream s;
    std::vector<std::string> names;
    for (int i = 0; i < nmotors; ++i) names.push_back("u_m" + std::to_string(i + 1));
    TopicStream(*m, Indexed("control", nmotors), names, &s);
    for (auto& col : s.values)
      for (double& v : col)
        if (!std::isfinite(v)) v = 0;  // NaN: the motor is stopped
    streams.push_back(std::move(s));
    used.push_back("actuator_motors (u_m<i> = control[i-1], 0..1, NaN -> 0)");
  } else if (const UlogTopic* o = f.find("actuator_outputs")) {
    const int nc = o->field("noutputs");
    for (int i = 0; i < 16; ++i) {
      const int c = o->field("output[" + std::to_string(i) + "]");
      if (c < 0) break;
      bool live = false;
      for (size_t r = 0; r < o->timestamp_us.size(); ++r)
        live |= (nc < 0 || o->values[nc][r] > i) && o->values[c][r] > 0;
      if (live) nmotors = i + 1;
    }
    if (!(opt.pwm_max_us > opt.pwm_min_us)) {
      *error = "--pwm-max must exceed --pwm-min";
      return false;
    }
    Stream s;
    std::vector<std::string> names;
    for (int i = 0; i < nmotors; ++i) names.push_back("u_m" + std::to_string(i + 1));
    TopicStream(*o, Indexed("output", nmotors), names, &s);
    for (auto& col : s.values)
      for (double& v : col) v = std::clamp((v - opt.pwm_min_us) / (opt.pwm_max_us - opt.pwm_min_us), 0.0, 1.0);
    streams.push_back(std::move(s));
    char b[160];
    std::snprintf(b, sizeof b, "actuator_outputs (u_m<i> = (output[i-1] - %g us) / (%g us - %g us), clamped to 0..1)",
                  opt.pwm_min_us, opt.pwm_max_us, opt.pwm_min_us);
    used.push_back(b);
  }
  if (streams.empty() || nmotors == 0) {
    *error = source + ": no actuator_motors or actuator_outputs messages with a motor command: nothing to make the "
             "rows of a flight log from";
    return false;
  }
  // State.
  enum { kNone, kOdometry, kLocal } state = kNone;
  const UlogTopic* odo = f.find("vehicle_odometry");
  if (odo && odo->field("position[0]") >= 0 && odo->field("q[0]") >= 0) {
    Stream s;
    std::vector<std::string> fields = {"position[0]", "position[1]", "position[2]", "q[0]", "q[1]", "q[2]", "q[3]",
                                       "velocity[0]", "velocity[1]", "velocity[2]"};
    std::vector<std::string> names = {"x", "y", "z", "qw", "qx", "qy", "qz", "vx", "vy", "vz"};
    for (const char* e : {"angular_velocity[0]", "angular_velocity[1]", "angular_velocity[2]", "pose_frame", "velocity_frame"})
      if (odo->field(e) >= 0) {
        fields.push_back(e);
        names.push_back(std::string("odo_") + e);
      }
    if (TopicStream(*odo, fields, names, &s)) {
      streams.push_back(std::move(s));
      state = kOdometry;
      used.push_back("vehicle_odometry");
      // How old the state is when published: timestamp - timestamp_sample.
      const int ts = odo->field("timestamp_sample");
      if (ts >= 0) {
        std::vector<double> age;
        for (size_t r = 0; r < odo->timestamp_us.size(); ++r)
          age.push_back((static_cast<double>(odo->timestamp_us[r]) - odo->values[ts][r]) * 1e-6);
        if (!age.empty()) {
          std::nth_element(age.begin(), age.begin() + age.size() / 2, age.end());
          if (age[age.size() / 2] >= 0 && age[age.size() / 2] < 1) {
            out->state_latency_s = age[age.size() / 2];
            out->latency_how = "median timestamp - timestamp_sample of vehicle_odometry";
          }
        }
      }
    }
  }
  if (state == kNone) {
    const UlogTopic* lp = f.find("vehicle_local_position");
    const UlogTopic* att = f.find("vehicle_attitude");
    Stream a, b;
    if (lp && att && TopicStream(*lp, {"x", "y", "z", "vx", "vy", "vz"}, {"x", "y", "z", "vx", "vy", "vz"}, &a) &&
        TopicStream(*att, {"q[0]", "q[1]", "q[2]", "q[3]"}, {"qw", "qx", "qy", "qz"}, &b)) {
      streams.push_back(std::move(a));
      streams.push_back(std::move(b));
      state = kLocal;
      used.push_back("vehicle_local_position + vehicle_attitude");
    }
  }
  bool rates = state == kOdometry && odo->field("angular_velocity[0]") >= 0 && odo->field("angular_velocity[1]") >= 0 &&
               odo->field("angular_velocity[2]") >= 0;
  if (!rates && state != kNone) {
    if (const UlogTopic* av = f.find("vehicle_angular_velocity")) {
      Stream s;
      if (TopicStream(*av, {"xyz[0]", "xyz[1]", "xyz[2]"}, {"odo_angular_velocity[0]", "odo_angular_velocity[1]", "odo_angular_velocity[2]"}, &s)) {
        streams.push_back(std::move(s));
        rates = true;
        used.push_back("vehicle_angular_velocity");
      }
    }
  }
  bool imu = false;
  if (const UlogTopic* sc = f.find("sensor_combined")) {
    Stream s;
    if (TopicStream(*sc, {"accelerometer_m_s2[0]", "accelerometer_m_s2[1]", "accelerometer_m_s2[2]", "gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"},
                    {"imu_ax", "imu_ay", "imu_az", "imu_wx", "imu_wy", "imu_wz"}, &s)) {
      streams.push_back(std::move(s));
      imu = true;
      used.push_back("sensor_combined");
    }
  }
  if (const UlogTopic* bs = f.find("battery_status")) {
    Stream s;
    const char* vf = bs->field("voltage_v") >= 0 ? "voltage_v" : "voltage_filtered_v";
    std::vector<std::string> fields = {vf}, names = {"vbat"};
    if (bs->field("current_a") >= 0) fields.push_back("current_a"), names.push_back("current_a");
    if (TopicStream(*bs, fields, names, &s)) {
      streams.push_back(std::move(s));
      used.push_back(std::string("battery_status (") + vf + ")");
    }
  }
  std::vector<double> t;
  std::vector<std::string> names;
  std::vector<std::vector<double>> cols;
  MergeReport rep;
  if (!MergeStreams(streams, 0, &t, &names, &cols, &rep, error)) {
    *error = source + ": " + *error;
    return false;
  }
  std::map<std::string, std::vector<double>> c;
  for (size_t i = 0; i < names.size(); ++i) c[names[i]] = std::move(cols[i]);
  const size_t n = t.size();
  CsvTable& o = out->log;
  o.add_column("t", t);
  if (state != kNone) {
    std::vector<double> x(n), y(n), z(n), vx(n), vy(n), vz(n), qw(n), qx(n), qy(n), qz(n), wx(n), wy(n), wz(n);
    int frd_world = 0, body_vel = 0;
    for (size_t r = 0; r < n; ++r) {
      // pose_frame 2 (FRD: heading-free) has the NED axes' orientation to within yaw: converted as NED.
      if (c.count("odo_pose_frame") && c["odo_pose_frame"][r] == 2) ++frd_world;
      const Eigen::Quaterniond q = QuatToOurs(WorldFrame::kNed, BodyFrame::kFrd,
                                              Eigen::Quaterniond(c["qw"][r], c["qx"][r], c["qy"][r], c["qz"][r]));
      const Eigen::Vector3d p = WorldToOurs(WorldFrame::kNed, {c["x"][r], c["y"][r], c["z"][r]});
      Eigen::Vector3d v;
      if (c.count("odo_velocity_frame") && c["odo_velocity_frame"][r] == 3) {  // body FRD
        v = q * BodyToOurs(BodyFrame::kFrd, {c["vx"][r], c["vy"][r], c["vz"][r]});
        ++body_vel;
      } else {
        v = WorldToOurs(WorldFrame::kNed, {c["vx"][r], c["vy"][r], c["vz"][r]});
      }
      x[r] = p.x(), y[r] = p.y(), z[r] = p.z(), vx[r] = v.x(), vy[r] = v.y(), vz[r] = v.z();
      qw[r] = q.w(), qx[r] = q.x(), qy[r] = q.y(), qz[r] = q.z();
      if (rates) {
        const Eigen::Vector3d w = BodyToOurs(BodyFrame::kFrd, {c["odo_angular_velocity[0]"][r], c["odo_angular_velocity[1]"][r],
                                                               c["odo_angular_velocity[2]"][r]});
        wx[r] = w.x(), wy[r] = w.y(), wz[r] = w.z();
      }
    }
    o.add_column("x", x), o.add_column("y", y), o.add_column("z", z);
    o.add_column("vx", vx), o.add_column("vy", vy), o.add_column("vz", vz);
    o.add_column("qw", qw), o.add_column("qx", qx), o.add_column("qy", qy), o.add_column("qz", qz);
    if (rates) o.add_column("wx", wx), o.add_column("wy", wy), o.add_column("wz", wz);
    if (frd_world) cm.push_back("vehicle_odometry pose_frame FRD (heading-free) in " + std::to_string(frd_world) + " rows: converted as NED");
    if (body_vel) cm.push_back("vehicle_odometry velocity_frame body FRD in " + std::to_string(body_vel) + " rows: rotated into the world frame");
  }
  for (int i = 0; i < nmotors; ++i) o.add_column("u_m" + std::to_string(i + 1), c["u_m" + std::to_string(i + 1)]);
  if (c.count("vbat")) o.add_column("vbat", c["vbat"]);
  if (imu) {
    std::vector<double> v[6];
    for (auto& a : v) a.resize(n);
    for (size_t r = 0; r < n; ++r) {
      const Eigen::Vector3d fa = BodyToOurs(BodyFrame::kFrd, {c["imu_ax"][r], c["imu_ay"][r], c["imu_az"][r]});
      const Eigen::Vector3d g = BodyToOurs(BodyFrame::kFrd, {c["imu_wx"][r], c["imu_wy"][r], c["imu_wz"][r]});
      for (int k = 0; k < 3; ++k) v[k][r] = fa[k], v[3 + k][r] = g[k];
    }
    const char* nm[6] = {"imu_ax", "imu_ay", "imu_az", "imu_wx", "imu_wy", "imu_wz"};
    for (int k = 0; k < 6; ++k) o.add_column(nm[k], v[k]);
  }
  if (c.count("current_a")) o.add_column("current_a", c["current_a"]);
  o.line_of_row.assign(n, 0);
  std::string u = "topics:";
  for (const auto& s : used) u += " " + s + ";";
  cm.push_back(u + " frames NED/FRD -> world z up (x north, y west) / body FLU, quaternion FRD->NED -> FLU->ours");
  cm.push_back("u_m1..u_m" + std::to_string(nmotors) + ": PX4's motor order (the airframe's Motor 1..N)");
  for (const auto& note : rep.notes) cm.push_back(note);
  if (rep.kept_rows < rep.base_rows)
    cm.push_back(std::to_string(rep.base_rows - rep.kept_rows) +
                 " command rows lie outside the span every topic covers and are left out");
  if (f.dropouts) {
    char b[128];
    std::snprintf(b, sizeof b, "%d logging dropouts, %.3f s in all", f.dropouts, f.dropout_s);
    cm.push_back(b);
  }
  for (const auto& note : f.notes) {
    cm.push_back(note);
    out->notes.push_back(note);
  }
  if (state == kNone && std::isnan(out->state_latency_s)) out->latency_how = "the log has no state topic";
  return true;
}

}  // namespace flt::flightlog
