#pragma once
// The reference the loop flies: a table of samples (t, position, velocity, acceleration,
// attitude), sampled at Configure time from a scenario or read from a trajectory CSV, and
// interpolated in the loop (linear in p, v, a; slerp in attitude) without allocation.
//
// Trajectory CSV (float-runtime --reference traj.csv): header row, then one row per sample:
//   t, x, y, z, vx, vy, vz, ax, ay, az, yaw_deg
// in s, m (world frame, z up), m/s, m/s^2 and degrees about world z (the attitude is yaw
// only: level flight). t starts at 0 and increases strictly. '#' lines are comments. Every
// error names file:line:column.
#include <string>
#include <string_view>
#include <vector>

#include "runtime/control/geometric.h"

namespace flt {

struct ReferenceSample {
  double t = 0;
  Vec3 p = Vec3::Zero(), v = Vec3::Zero(), a = Vec3::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

class TrajectoryReference {
 public:
  // Takes samples in strictly increasing t starting at 0; false + message otherwise.
  bool Set(std::vector<ReferenceSample> samples, std::string* error);
  // The reference at t (held at the ends). Never allocates.
  void Sample(double t, ControlReference* r) const noexcept;
  double duration() const { return s_.empty() ? 0.0 : s_.back().t; }
  bool empty() const { return s_.empty(); }
  const std::vector<ReferenceSample>& samples() const { return s_; }

 private:
  std::vector<ReferenceSample> s_;
  mutable size_t hint_ = 0;  // last segment: the loop walks forward in time
};

// Parses the trajectory CSV described above.
bool ParseTrajectoryCsv(std::string_view text, const std::string& source, TrajectoryReference* out,
                        std::string* error);
bool LoadTrajectoryCsv(const std::string& path, TrajectoryReference* out, std::string* error);
// The trajectory CSV of samples (the yaw taken from each attitude), the comments first as '#' lines.
std::string FormatTrajectoryCsv(const std::vector<ReferenceSample>& samples, const std::vector<std::string>& comments);

}  // namespace flt
