#include "runtime/loop/reference.h"

#include <cmath>

#include "runtime/io/atomic_file.h"
#include "runtime/io/csv_table.h"

namespace flt {

bool TrajectoryReference::Set(std::vector<ReferenceSample> samples, std::string* error) {
  if (samples.empty()) {
    *error = "the reference has no samples";
    return false;
  }
  if (std::abs(samples.front().t) > 1e-9) {
    *error = "the reference must start at t = 0 s";
    return false;
  }
  for (size_t i = 0; i < samples.size(); ++i) {
    const ReferenceSample& s = samples[i];
    if (!std::isfinite(s.t) || !s.p.allFinite() || !s.v.allFinite() || !s.a.allFinite() ||
        !s.q.coeffs().allFinite() || std::abs(s.q.norm() - 1.0) > 1e-6) {
      *error = "reference sample " + std::to_string(i) + " is not finite (or its quaternion is not unit)";
      return false;
    }
    if (i > 0 && !(s.t > samples[i - 1].t)) {
      *error = "reference sample " + std::to_string(i) + ": t must increase strictly";
      return false;
    }
  }
  s_ = std::move(samples);
  hint_ = 0;
  return true;
}

void TrajectoryReference::Sample(double t, ControlReference* r) const noexcept {
  if (s_.empty()) return;
  const ReferenceSample* a = &s_.front();
  const ReferenceSample* b = a;
  double f = 0;
  if (!(t > s_.front().t)) {
    hint_ = 0;
  } else if (t >= s_.back().t) {
    a = b = &s_.back();
  } else {
    if (hint_ >= s_.size() - 1 || s_[hint_].t > t) hint_ = 0;
    while (s_[hint_ + 1].t <= t) ++hint_;
    a = &s_[hint_];
    b = &s_[hint_ + 1];
    f = (t - a->t) / (b->t - a->t);
  }
  r->p = a->p + f * (b->p - a->p);
  r->v = a->v + f * (b->v - a->v);
  r->a = a->a + f * (b->a - a->a);
  r->R = a->q.slerp(f, b->q).toRotationMatrix();
}

bool ParseTrajectoryCsv(std::string_view text, const std::string& source, TrajectoryReference* out,
                        std::string* error) {
  static const char* kCols[] = {"t", "x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw_deg"};
  CsvTable t;
  auto classify = [](std::string_view name) {
    ColumnSpec c;
    for (const char* k : kCols)
      if (name == k) {
        c.kind = ColumnSpec::kRequired;
        // Plausibility bounds so a unit slip (mm for m, rad for deg is caught by neither) stops here.
        c.min = name == "t" ? 0.0 : -1e4;
        c.max = 1e6;
        c.unit = name == "t" ? "s" : name == "yaw_deg" ? "deg" : name[0] == 'v' ? "m/s" : name[0] == 'a' ? "m/s^2" : "m";
      }
    return c;
  };
  if (!ParseCsv(text, source, classify, &t, error)) return false;
  for (const char* k : kCols)
    if (!t.has(k)) {
      *error = source + ":1:1: the trajectory needs a column '" + k +
               "' (columns: t,x,y,z,vx,vy,vz,ax,ay,az,yaw_deg)";
      return false;
    }
  if (t.rows() == 0) {
    *error = source + ": the trajectory has no rows";
    return false;
  }
  std::vector<ReferenceSample> s(t.rows());
  const auto& ct = t.col("t");
  for (size_t i = 0; i < t.rows(); ++i) {
    const std::string at = source + ":" + std::to_string(t.line_of_row[i]) + ":1: ";
    if (i == 0 && ct[0] != 0.0) {
      *error = at + "the trajectory must start at t = 0 (its t = 0 is the start of the reference)";
      return false;
    }
    if (i > 0 && !(ct[i] > ct[i - 1])) {
      *error = at + "t must increase strictly";
      return false;
    }
    s[i].t = ct[i];
    for (int k = 0; k < 3; ++k) {
      s[i].p[k] = t.col(kCols[1 + k])[i];
      s[i].v[k] = t.col(kCols[4 + k])[i];
      s[i].a[k] = t.col(kCols[7 + k])[i];
    }
    const double yaw = t.col("yaw_deg")[i] * M_PI / 180.0;
    s[i].q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Vec3::UnitZ()));
  }
  return out->Set(std::move(s), error);
}

bool LoadTrajectoryCsv(const std::string& path, TrajectoryReference* out, std::string* error) {
  std::string text;
  if (!ReadWholeFile(path, &text, error)) return false;
  return ParseTrajectoryCsv(text, path, out, error);
}

std::string FormatTrajectoryCsv(const std::vector<ReferenceSample>& samples, const std::vector<std::string>& comments) {
  std::string o;
  for (const auto& c : comments) o += "# " + c + "\n";
  o += "t,x,y,z,vx,vy,vz,ax,ay,az,yaw_deg\n";
  for (const auto& s : samples) {
    const Eigen::Matrix3d R = s.q.toRotationMatrix();
    const double v[11] = {s.t, s.p.x(), s.p.y(), s.p.z(), s.v.x(), s.v.y(), s.v.z(), s.a.x(), s.a.y(), s.a.z(),
                          std::atan2(R(1, 0), R(0, 0)) * 180.0 / M_PI};
    for (int k = 0; k < 11; ++k) {
      if (k) o += ',';
      AppendNumber(&o, v[k]);
    }
    o += '\n';
  }
  return o;
}

}  // namespace flt
