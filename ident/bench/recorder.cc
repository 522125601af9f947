#include "ident/bench/recorder.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <set>

#include "ident/io/bench_log.h"
#include "ident/io/progress.h"
#include "runtime/io/io_fd.h"
#include "runtime/io/atomic_file.h"
#include "runtime/io/csv_table.h"

namespace flt {

namespace {

// An append-only file: text is buffered, written with write(2) on Flush(), and made durable
// with fdatasync on Sync().
class AppendFile {
 public:
  ~AppendFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool Open(const std::string& path, std::string* error) {
    path_ = path;
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) *error = "cannot open " + path + " for appending: " + std::strerror(errno);
    return fd_ >= 0;
  }
  std::string& buf() { return buf_; }
  bool Flush(std::string* error) {
    size_t off = 0;
    while (off < buf_.size()) {
      const ssize_t n = ::write(fd_, buf_.data() + off, buf_.size() - off);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        *error = "cannot write " + path_ + ": " + std::strerror(errno);
        return false;
      }
      off += static_cast<size_t>(n);
    }
    buf_.clear();
    return true;
  }
  bool Sync(std::string* error) {
    if (!Flush(error)) return false;
    if (::fdatasync(fd_) != 0) {
      *error = "cannot sync " + path_ + ": " + std::strerror(errno);
      return false;
    }
    return true;
  }

 private:
  std::string path_, buf_;
  int fd_ = -1;
};


std::vector<int> RigChannels(Rig rig, int lateral_channel) {
  return rig == Rig::kVertical ? std::vector<int>{2, 5} : std::vector<int>{lateral_channel};
}

std::string SummaryHeader(Rig rig) {
  std::string h = "step,eta1,eta2,theta1,theta2,delta1,delta2";
  const auto cols = rig == Rig::kVertical ? std::vector<std::string>{"Fz", "Tz"} : std::vector<std::string>{"Fx"};
  for (const auto& c : cols) h += "," + c;
  for (const auto& c : cols) h += "," + c + "_sd";
  h += ",samples,lost,reordered,duplicates,flagged,disconnects,t,centre,pair\n";
  return h;
}

const char* kRawHeader = "t,step,settling,eta1,eta2,theta1,theta2,delta1,delta2,Fx,Fy,Fz,Tx,Ty,Tz,seq,status,out_of_range\n";

bool FileExistsNonEmpty(const std::string& p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && st.st_size > 0;
}

// The hash line both files start with.
std::string HashOf(const std::string& text) {
  const auto p = text.find("# plan sha256 ");
  if (p == std::string::npos) return "";
  const auto e = text.find('\n', p);
  return text.substr(p + 14, e - p - 14);
}

// Resume: which steps the summary holds, and where the raw file must be cut.
bool PrepareResume(const RecordOptions& opt, const std::string& hash, const Plan& plan, std::set<int>* done,
                   double* t_offset, RecordReport* rep, std::string* error) {
  std::string sum, raw;
  if (!ReadWholeFile(opt.summary_path, &sum, error) || !ReadWholeFile(opt.raw_path, &raw, error)) return false;
  for (const auto* f : {&sum, &raw})
    if (HashOf(*f) != hash) {
      *error = (f == &sum ? opt.summary_path : opt.raw_path) + ": recorded with a different plan (sha256 " + HashOf(*f) +
               ", this plan " + hash + "): refusing to resume";
      return false;
    }
  // A torn last line (power loss mid-write) is cut off.
  if (!sum.empty() && sum.back() != '\n') sum.resize(sum.rfind('\n') + 1);
  CsvTable t;
  auto any = [](std::string_view) { return ColumnSpec{ColumnSpec::kAuxiliary, -1e300, 1e300, ""}; };
  if (!ParseCsv(sum, opt.summary_path, any, &t, error)) return false;
  if (!t.has("step")) {
    *error = opt.summary_path + ": no 'step' column";
    return false;
  }
  for (double s : t.col("step"))
    if (s >= 0 && s < static_cast<double>(plan.points.size())) done->insert(static_cast<int>(s));
  // Raw: keep everything up to the last row of a done step; count the rows after it.
  size_t keep = 0, pos = 0;
  bool header_seen = false;
  int step_col = -1, t_col = -1;
  uint64_t after = 0;
  *t_offset = 0;
  while (pos < raw.size()) {
    size_t eol = raw.find('\n', pos);
    if (eol == std::string::npos) break;  // torn line: dropped
    std::string_view line(raw.data() + pos, eol - pos);
    const size_t next = eol + 1;
    if (line.empty() || line[0] == '#') {
      if (after == 0) keep = next;
      pos = next;
      continue;
    }
    if (!header_seen) {
      header_seen = true;
      int i = 0;
      size_t a = 0;
      while (a <= line.size()) {
        size_t b = line.find(',', a);
        if (b == std::string_view::npos) b = line.size();
        const auto name = line.substr(a, b - a);
        if (name == "step") step_col = i;
        if (name == "t") t_col = i;
        ++i;
        a = b + 1;
      }
      keep = next;
      pos = next;
      continue;
    }
    int i = 0;
    size_t a = 0;
    double step = -1, tv = 0;
    while (a <= line.size()) {
      size_t b = line.find(',', a);
      if (b == std::string_view::npos) b = line.size();
      if (i == step_col || i == t_col) {
        const double v = std::strtod(std::string(line.substr(a, b - a)).c_str(), nullptr);
        (i == step_col ? step : tv) = v;
      }
      ++i;
      a = b + 1;
    }
    if (done->count(static_cast<int>(step))) {
      keep = next;
      after = 0;
      *t_offset = std::max(*t_offset, tv);
    } else {
      ++after;
    }
    pos = next;
  }
  rep->discarded_rows = after;
  if (keep < raw.size() && ::truncate(opt.raw_path.c_str(), static_cast<off_t>(keep)) != 0) {
    *error = "cannot truncate " + opt.raw_path + ": " + std::strerror(errno);
    return false;
  }
  if (sum.size() != 0 && ::truncate(opt.summary_path.c_str(), static_cast<off_t>(sum.size())) != 0) {
    *error = "cannot truncate " + opt.summary_path + ": " + std::strerror(errno);
    return false;
  }
  *t_offset += 1.0;  // a visible gap between the runs
  return true;
}

struct Accum {
  std::vector<double> sum, sq;
  int n = 0;
};

}  // namespace

bool RecordPlan(const Plan& plan, const std::string& hash, ForceTorqueSensor* sensor, ActuatorDriver* act,
                const RecordOptions& opt, const volatile std::sig_atomic_t* stop, RecordReport* rep, std::string* error) {
  *rep = RecordReport{};
  rep->steps_total = static_cast<int>(plan.points.size());
  if (!(opt.settle_s >= 0 && opt.record_s > 0 && opt.command_rate_hz > 0 && opt.disconnect_s > 0)) {
    *error = "settle >= 0, record > 0, command rate > 0 and disconnect time > 0 are required";
    return false;
  }
  if (opt.lateral_channel < 0 || opt.lateral_channel > 5) {
    *error = "lateral channel must be 0..5 (Fx..Tz)";
    return false;
  }
  const bool have = FileExistsNonEmpty(opt.raw_path) || FileExistsNonEmpty(opt.summary_path);
  if (have && !opt.resume) {
    *error = opt.raw_path + " or " + opt.summary_path +
             " already holds a recording: pass --resume to continue it with the rest of the plan, or choose another output";
    return false;
  }
  std::set<int> done;
  double t_offset = 0;
  const bool resuming = have && opt.resume;
  if (resuming && !PrepareResume(opt, hash, plan, &done, &t_offset, rep, error)) return false;
  rep->steps_done_before = static_cast<int>(done.size());

  Progress progress(opt.progress);
  auto event = [&](double t, const std::string& what, AppendFile* raw) {
    char head[64];
    std::snprintf(head, sizeof head, "t=%.3f: ", t);
    rep->events.push_back(head + what);
    if (raw) raw->buf() += "# event " + std::string(head) + what + "\n";
    progress.Event("event " + std::string(head) + what);
  };

  AppendFile raw, sum;
  if (!raw.Open(opt.raw_path, error) || !sum.Open(opt.summary_path, error)) return false;
  if (!resuming) {
    static const char* kChannel[6] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz"};
    const std::string lateral =
        plan.rig == Rig::kLateral ? "\n# lateral channel: " + std::string(kChannel[opt.lateral_channel]) : "";
    const std::string head = "# float-ident record\n# plan sha256 " + hash + "\n# rig: " + RigName(plan.rig) + lateral +
                             "\n# sensor: " + sensor->Describe() +
                             "\n# units: t s, eta fraction, deflections deg, F N, T N*m (sensor frame)\n";
    raw.buf() = head + kRawHeader;
    sum.buf() = head + SummaryHeader(plan.rig);
    if (!raw.Sync(error) || !sum.Sync(error)) return false;
  }
  if (resuming)
    event(t_offset, "resumed: " + std::to_string(done.size()) + " of " + std::to_string(plan.points.size()) +
                        " steps done; " + std::to_string(rep->discarded_rows) + " raw rows of the interrupted step cut off",
          &raw);

  const double t0 = MonotonicSeconds() - t_offset;
  auto now = [&]() { return MonotonicSeconds() - t0; };

  // Start the sensor and wait for data with the rotors at zero.
  if (!sensor->Start(error)) return false;
  act->SendZero();
  FtSample smp;
  {
    const double until = now() + opt.give_up_s;
    ReadStatus st = ReadStatus::kTimeout;
    while (now() < until && !*stop && (st = sensor->Read(&smp, 50)) != ReadStatus::kSample) {
      if (st == ReadStatus::kError) break;
      sensor->Start(error);
    }
    if (st != ReadStatus::kSample) {
      ZeroAndConfirm(act, 0.5);
      if (*stop) {
        rep->interrupted = true;
        return true;
      }
      *error = sensor->Describe() + ": no data within " + std::to_string(opt.give_up_s) + " s";
      return false;
    }
  }
  if (opt.bias) {
    if (!sensor->Bias(error)) return false;
    event(now(), "sensor bias set with the rotors at zero", &raw);
  }

  const std::vector<int> chans = RigChannels(plan.rig, opt.lateral_channel);
  double last_sample = now();
  bool disconnected = false;
  double next_restart = 0;
  int steps_run = 0;
  const double t_run = now();
  std::string end_reason = "complete";
  LinkStats base = sensor->stats();

  for (size_t k = 0; k < plan.points.size(); ++k) {
    if (done.count(static_cast<int>(k))) continue;
    if (opt.max_steps >= 0 && steps_run >= opt.max_steps) {
      rep->interrupted = true;
      end_reason = "stopped after " + std::to_string(steps_run) + " steps (--max-steps); resume with --resume";
      break;
    }
    const PlanPoint& p = plan.points[k];
    const LinkStats before = sensor->stats();
    const int disc_before = rep->disconnects;
    const double t_step = now();
    double next_cmd = t_step, record_time = 0, last_flush = t_step;
    // Settling counts from the sink's acknowledgement of this setpoint's first command (when the
    // actuators got it, not when it was sent: a late delivery must not eat into the settling).
    // Recording time is counted on the samples: from the window's start (or the previous sample
    // in it) to each sample, a pause counting at most max_pause. Counted on the loop's clock, a
    // stall of this process or of the stream ended a window with the samples queued meanwhile
    // still unread (they went to the next setpoint's settling rows).
    const double max_pause = 0.25 * opt.disconnect_s;
    double window_start = NAN, last_in_window = NAN;
    uint32_t first_cmd = 0;
    bool sent = false;
    double win_start = NAN, win_end = NAN;
    Accum acc;
    acc.sum.assign(chans.size(), 0);
    acc.sq.assign(chans.size(), 0);
    uint64_t flagged = 0;
    // Shift of the running mean for a numerically safe variance.
    std::vector<double> shift(chans.size(), NAN);
    bool step_ok = false;
    for (;;) {
      if (*stop) {
        rep->interrupted = true;
        end_reason = "interrupted at step " + std::to_string(k) + "; resume with --resume";
        break;
      }
      const double tn = now();
      if (tn >= next_cmd) {
        const ActuatorStatus as = act->Send(p.u);
        if (as != ActuatorStatus::kOk) {
          rep->aborted = true;
          end_reason = std::string("actuator link failed: ") + ActuatorStatusName(as);
          break;
        }
        if (!sent) first_cmd = act->last_sent();
        sent = true;
        next_cmd = std::max(next_cmd + 1.0 / opt.command_rate_hz, tn);
        if (!std::isnan(window_start)) act->PollAcks();  // keep the acknowledgements drained
      }
      if (sent && std::isnan(window_start)) {
        if (static_cast<int32_t>(act->PollAcks() - first_cmd) >= 0) {
          window_start = now() + opt.settle_s;
          last_in_window = window_start;
        } else if (tn - t_step > opt.give_up_s) {
          rep->aborted = true;
          end_reason = "the actuator sink did not acknowledge setpoint " + std::to_string(k) + " within " +
                       std::to_string(opt.give_up_s) + " s; resume with --resume";
          break;
        }
      }
      if (record_time >= opt.record_s) {
        step_ok = true;
        break;
      }
      const ReadStatus st = sensor->Read(&smp, 5);
      if (st == ReadStatus::kError) {
        rep->aborted = true;
        end_reason = sensor->Describe() + ": read error";
        break;
      }
      if (st == ReadStatus::kTimeout) {
        const double tt = now();
        if (!disconnected && tt - last_sample > opt.disconnect_s) {
          disconnected = true;
          ++rep->disconnects;
          next_restart = tt;
          event(tt, "disconnect: no sample for " + std::to_string(tt - last_sample) + " s (step " + std::to_string(k) +
                        "); restarting the stream",
                &raw);
        }
        if (disconnected && tt >= next_restart) {
          std::string e;
          sensor->Start(&e);
          next_restart = tt + 0.1;
        }
        if (disconnected && tt - last_sample > opt.give_up_s) {
          rep->aborted = true;
          end_reason = "sensor silent for " + std::to_string(opt.give_up_s) + " s; resume with --resume";
          break;
        }
        continue;
      }
      const double ts = smp.host_time_s - t0;
      if (disconnected) {
        disconnected = false;
        event(ts, "reconnected after " + std::to_string(ts - last_sample) + " s", &raw);
      }
      last_sample = ts;
      bool oor = smp.status != 0;
      for (int c = 0; c < 6; ++c)
        if (!(std::abs(smp.w[c]) <= (c < 3 ? opt.max_force_n : opt.max_torque_nm))) oor = true;
      if (oor) ++rep->out_of_range;
      const bool in_window = ts >= window_start;  // false while not acknowledged (NaN)
      if (in_window) {
        record_time += std::min(std::max(0.0, ts - last_in_window), max_pause);
        last_in_window = std::max(last_in_window, ts);
      }
      std::string& b = raw.buf();
      AppendNumber(&b, ts);
      b += ',' + std::to_string(k) + (in_window ? ",0" : ",1");
      for (double v : p.u) {
        b += ',';
        AppendNumber(&b, v);
      }
      for (double v : smp.w) {
        b += ',';
        AppendNumber(&b, v);
      }
      b += ',' + std::to_string(smp.sequence) + ',' + std::to_string(smp.status) + (oor ? ",1\n" : ",0\n");
      ++rep->raw_rows;
      if (in_window) {
        if (oor) {
          ++flagged;
        } else {
          for (size_t c = 0; c < chans.size(); ++c) {
            if (std::isnan(shift[c])) shift[c] = smp.w[chans[c]];
            const double d = smp.w[chans[c]] - shift[c];
            acc.sum[c] += d;
            acc.sq[c] += d * d;
          }
          ++acc.n;
          if (std::isnan(win_start)) win_start = ts;
          win_end = ts;
        }
      }
      if (ts - last_flush > 0.05 || b.size() > (1u << 16)) {
        if (!raw.Flush(error)) return false;
        last_flush = ts;
      }
      if (progress.due()) {
        const int remaining = rep->steps_total - rep->steps_done_before - rep->steps_done;
        const double per = rep->steps_done > 0 ? (t_step - t_run) / rep->steps_done : opt.settle_s + opt.record_s;
        const LinkStats& ls = sensor->stats();
        char line[200];
        std::snprintf(line, sizeof line, "step %zu/%d  %3.0f%%  left ~%s  rows %llu  lost %llu  reordered %llu  disconnects %d",
                      k + 1, rep->steps_total,
                      100.0 * (rep->steps_done_before + rep->steps_done) / std::max(1, rep->steps_total),
                      FormatDuration(per * remaining - (tn - t_step)).c_str(),
                      static_cast<unsigned long long>(rep->raw_rows), static_cast<unsigned long long>(ls.lost - base.lost),
                      static_cast<unsigned long long>(ls.reordered - base.reordered), rep->disconnects);
        progress.Show(line);
      }
    }
    if (!step_ok) break;
    ++steps_run;
    // Summary row.
    const LinkStats& after = sensor->stats();
    std::string& s = sum.buf();
    s += std::to_string(k);
    for (double v : p.u) {
      s += ',';
      AppendNumber(&s, v);
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (size_t c = 0; c < chans.size(); ++c) {
      s += ',';
      AppendNumber(&s, acc.n > 0 ? shift[c] + acc.sum[c] / acc.n : nan);
    }
    for (size_t c = 0; c < chans.size(); ++c) {
      s += ',';
      const double m = acc.n > 0 ? acc.sum[c] / acc.n : 0;
      AppendNumber(&s, acc.n > 1 ? std::sqrt(std::max(0.0, (acc.sq[c] - acc.n * m * m) / (acc.n - 1))) : nan);
    }
    s += ',' + std::to_string(acc.n) + ',' + std::to_string(after.lost - before.lost) + ',' +
         std::to_string(after.reordered - before.reordered) + ',' + std::to_string(after.duplicates - before.duplicates) +
         ',' + std::to_string(flagged) + ',' + std::to_string(rep->disconnects - disc_before) + ',';
    AppendNumber(&s, acc.n > 0 ? 0.5 * (win_start + win_end) : nan);
    s += ',' + std::to_string(p.centre ? 1 : 0) + ',' + std::to_string(p.pair) + '\n';
    if (acc.n == 0) event(now(), "step " + std::to_string(k) + ": no valid sample in the record window", &raw);
    if (!raw.Sync(error) || !sum.Sync(error)) return false;
    ++rep->steps_done;
  }
  // Rotors to zero before anything else can go wrong.
  rep->zero_confirmed = ZeroAndConfirm(act, 0.5);
  if (!rep->interrupted && !rep->aborted) rep->complete = true;
  if (!rep->zero_confirmed) event(now(), "WARNING: the actuator sink did not acknowledge the zero command", &raw);
  const LinkStats& fin = sensor->stats();
  rep->link = fin;
  rep->link.received -= base.received;
  rep->link.lost -= base.lost;
  rep->link.reordered -= base.reordered;
  rep->link.duplicates -= base.duplicates;
  rep->link.malformed -= base.malformed;
  rep->link.crc_errors -= base.crc_errors;
  rep->link.flagged -= base.flagged;
  sensor->Stop();
  progress.Finish();
  char tail[256];
  std::snprintf(tail, sizeof tail, "# end: %s (lost %llu, reordered %llu, duplicates %llu, malformed %llu, disconnects %d)\n",
                end_reason.c_str(), static_cast<unsigned long long>(rep->link.lost),
                static_cast<unsigned long long>(rep->link.reordered), static_cast<unsigned long long>(rep->link.duplicates),
                static_cast<unsigned long long>(rep->link.malformed), rep->disconnects);
  raw.buf() += tail;
  if (!raw.Sync(error) || !sum.Sync(error)) return false;
  if (rep->aborted) {
    *error = end_reason;
    return false;
  }
  return true;
}

}  // namespace flt
