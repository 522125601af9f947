#include "ident/diagnose/flight_adapter.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <map>
#include <set>

#include "ident/diagnose/flight_ambiguity.h"
#include "ident/diagnose/flight_hypotheses.h"
#include "ident/diagnose/flight_screen.h"
#include "ident/diagnose/flight_selection.h"
#include "ident/diagnose/flight_unexplained.h"
#include "ident/diagnose/roles.h"

namespace flt::diagnose {

void HeldoutRmseOf(const FlightReplay& r, const std::vector<bool>& mask, double out[6]) {
  for (int a = 0; a < 6; ++a) {
    double s = 0;
    int m = 0;
    for (int k = 0; k < r.n; ++k)
      if (mask[k]) s += r.residual(k, a) * r.residual(k, a), ++m;
    out[a] = m ? std::sqrt(s / m) : 0.0;
  }
}

namespace {

const char* const* kAxis = kFlightAxis;

std::string Fmt(double v) { return FmtG(v); }

// Roles (roles.h, as on the bench): a "# roles: a=response, b=condition" comment marks
// channels; responses never enter a hypothesis.
bool Responses(const CsvTable& log, std::set<std::string>* out, std::string* error) {
  ChannelRoles roles;
  if (!ParseRoleCommentList(log.comments, log.source, &roles, error)) return false;
  for (const auto& [name, role] : roles.role)
    if (role == Role::kResponse) out->insert(name);
  return true;
}

// Moving average over w rows (centred).
Eigen::VectorXd Smooth(const Eigen::VectorXd& v, int w) {
  const int n = static_cast<int>(v.size());
  Eigen::VectorXd o(n);
  for (int k = 0; k < n; ++k) {
    const int a = std::max(0, k - w / 2), b = std::min(n, k + w / 2 + 1);
    o[k] = v.segment(a, b - a).mean();
  }
  return o;
}

// L1: sigma estimates measured - (allocator-achieved wrench); compare with that, smoothed.
void CheckSigma(const CsvTable& log, const FlightReplay& r, const FlightDiagnoseOptions& opt, FlightDiagnosis* d) {
  const int n = r.n;
  const int wa0 = log.find("wa_Fx");
  for (int a = 0; a < 6; ++a) {
    SigmaCheck& s = d->sigma[a];
    if (wa0 < 0 || !std::isfinite(r.sigma(0, a))) {
      s.agrees = true;
      continue;
    }
    const int ci = log.find(std::string("wa_") + kAxis[a]);
    if (ci < 0) continue;
    Eigen::VectorXd dist(n);
    for (int k = 0; k < n; ++k) dist[k] = r.measured(k, a) - log.cols[ci][k];
    const Eigen::VectorXd ds = Smooth(dist, 50), ss = Smooth(r.sigma.col(a), 50);
    s.sigma_mean = ss.mean();
    s.residual_mean = ds.mean();
    s.rms_diff = RmsOf(ds - ss);
    const Eigen::VectorXd dc = ds.array() - ds.mean(), sc = ss.array() - ss.mean();
    s.correlation = dc.norm() > 0 && sc.norm() > 0 ? dc.dot(sc) / (dc.norm() * sc.norm()) : 0.0;
    const double floor = a < 3 ? opt.min_force_n : opt.min_torque_nm;
    s.agrees = s.rms_diff <= std::max(0.3 * RmsOf(ds), 2 * floor);
    if (!s.agrees)
      d->notes.push_back(std::string("L1 sigma_") + kAxis[a] + " disagrees with the measured disturbance (measured - achieved wrench): RMS difference " +
                         Fmt(s.rms_diff) + (a < 3 ? " N" : " N*m") + ", means " + Fmt(s.sigma_mean) + " vs " + Fmt(s.residual_mean));
  }
}

long BlockOf(double t, double t0, double block_s, double phase) {
  return static_cast<long>(std::floor((t - t0) / block_s + phase));
}
bool HeldOutBlock(long b) { return std::popcount(static_cast<unsigned long>(b)) % 2 == 1; }

// Where the held-out blocks start, as a fraction of a block: the first of 0, 1/4, 1/2, 3/4 that
// leaves every excitation (each axis of the measured wrench, the rates, the airspeed; energy
// about the mean) at least kMinShare on each side, else the one whose worst split is best. A
// manoeuvre flown once and shorter than a block (a pitch transition: under 15 % of its pitch
// rate fitted) would otherwise be only fitted or only held out: a cause it alone reveals then
// has nothing to be fitted on, or no held-out gain. Only a lopsided split moves the blocks (a
// transient such as the sink after a payload, 18 % on one side, does not): elsewhere the
// Thue-Morse order stands. Says so in the notes when the blocks moved.
double BalancedFolds(const FlightReplay& r, double t0, double block_s, double warmup_s, int edge, std::vector<std::string>* notes) {
  constexpr double kMinShare = 0.15;
  static const char* kSignal[12] = {"Fx", "Fy", "Fz", "Tx", "Ty", "Tz", "wx", "wy", "wz", "airspeed_x", "airspeed_y", "airspeed_z"};
  const int n = r.n;
  auto signal = [&](int k, int s) { return s < 6 ? r.measured(k, s) : s < 9 ? r.rates(k, s - 6) : r.airspeed_body(k, s - 9); };
  double mean[12] = {};
  int used = 0;
  for (int k = 0; k < n; ++k) {
    if (r.t[k] - t0 < warmup_s) continue;
    ++used;
    for (int s = 0; s < 12; ++s) mean[s] += signal(k, s);
  }
  if (used == 0) return 0.0;
  for (double& m : mean) m /= used;
  std::vector<char> side(n), near(n);
  auto worst = [&](double phase, int* which = nullptr) {
    double held[12] = {}, all[12] = {};
    // As the assignment will: rows within the kernel of a block edge count on neither side (an
    // edge through a short manoeuvre's peak would leave little of it to either).
    for (int k = 0; k < n; ++k) side[k] = HeldOutBlock(BlockOf(r.t[k], t0, block_s, phase)), near[k] = 0;
    for (int k = 1; k < n; ++k)
      if (side[k] != side[k - 1])
        for (int j = std::max(0, k - edge); j < std::min(n, k + edge); ++j) near[j] = 1;
    for (int k = 0; k < n; ++k) {
      if (r.t[k] - t0 < warmup_s || near[k]) continue;
      const bool h = side[k];
      for (int s = 0; s < 12; ++s) {
        const double e = std::pow(signal(k, s) - mean[s], 2);
        all[s] += e;
        if (h) held[s] += e;
      }
    }
    double w = 0.5;
    for (int s = 0; s < 12; ++s) {
      if (!(all[s] > 0)) continue;
      const double share = std::min(held[s], all[s] - held[s]) / all[s];
      if (share < w) {
        w = share;
        if (which) *which = s;
      }
    }
    return w;
  };
  int which0 = 0;
  const double w0 = worst(0.0, &which0);
  if (w0 >= kMinShare) return 0.0;
  double best = 0.0, best_w = w0;
  for (double phase : {0.25, 0.5, 0.75}) {
    const double w = worst(phase);
    if (w > best_w + 1e-9) best = phase, best_w = w;
    if (w >= kMinShare) break;
  }
  if (best != 0.0 && notes)
    notes->push_back("held-out blocks start " + Fmt(best * block_s) + " s later than the flight's first block: with them at the start, " +
                     kSignal[which0] + " was " + Fmt(100 * w0) + " % on one side (now every excitation at least " +
                     Fmt(100 * best_w) + " % on each)");
  return best;
}

}  // namespace

bool DiagnoseFlight(const CsvTable& log_in, const sim::PlantParams& plant, const FlightDiagnoseOptions& opt,
                    FlightDiagnosis* out, std::string* error) {
  FlightDiagnosis& d = *out;
  d = FlightDiagnosis{};
  if (!CheckFlightLog(log_in, plant, error)) return false;
  const CsvTable log = AlignStateTime(log_in, opt.state_latency_s);
  if (!ReplayFlight(log, plant, &d.before, error, opt.smooth_hz)) return false;
  const FlightReplay& r = d.before;
  const int n = r.n;
  d.heldout.resize(n);
  const double t0 = r.t.front();
  // Held out: the 1 s blocks whose index has an odd number of ones in binary (Thue-Morse: half
  // the blocks, every condition in both halves, and no period, so a manoeuvre repeated every
  // 2 or 4 s, as in vertical-steps, does not fall into the fitted blocks only).
  // A short flight (a crash, a short manoeuvre) in shorter blocks, at least eight of them, but
  // never below 0.5 s (the low-pass kernel's edges take 0.1 s of each).
  const double block_s = std::clamp((r.t.back() - t0) / 8, std::min(0.5, opt.block_s), opt.block_s);
  // Rows within the low-pass kernel (4 sigma) of a block edge see both blocks: neither fitted
  // nor held out.
  const double kernel_sigma = KernelSigmaRows(r.t, opt.smooth_hz);
  const int edge = static_cast<int>(std::ceil(4 * kernel_sigma));
  const double phase = BalancedFolds(r, t0, block_s, opt.warmup_s, edge, &d.notes);
  for (int k = 0; k < n; ++k) d.heldout[k] = HeldOutBlock(BlockOf(r.t[k], t0, block_s, phase));
  FlightRows rows;
  std::vector<bool> near_edge(n, false);
  for (int k = 1; k < n; ++k)
    if (d.heldout[k] != d.heldout[k - 1])
      for (int j = std::max(0, k - edge); j < std::min(n, k + edge); ++j) near_edge[j] = true;
  std::vector<int> used;
  std::map<long, int> block_index;
  // Each segment (a joined log's flights) has its warm-up; an interval spanning a gap is no data.
  std::vector<double> seg_t0(n, t0);
  for (size_t g = 0; g < r.segment_start.size(); ++g)
    for (int k = r.segment_start[g]; k < n; ++k) seg_t0[k] = r.t[r.segment_start[g]];
  for (int k = 0; k < n; ++k) {
    const bool use = r.t[k] - seg_t0[k] >= opt.warmup_s && !near_edge[k] && !r.gap[k];
    if (!use) d.heldout[k] = false;
    if (!use) continue;
    used.push_back(k);
    if (!d.heldout[k]) {
      rows.train.push_back(k);
      continue;
    }
    const long b = BlockOf(r.t[k], t0, block_s, phase);
    if (!block_index.count(b)) block_index[b] = static_cast<int>(block_index.size());
    rows.held.push_back(k);
    rows.held_block.push_back(block_index[b]);
  }
  rows.held_blocks = static_cast<int>(block_index.size());
  rows.kernel_sigma_rows = kernel_sigma;
  const FlightContext ctx{log, plant, r};
  if (!EstimateNoiseFloor(ctx, used, &rows, error)) return false;
  for (int a = 0; a < 6; ++a) {
    rows.floor[a] = a < 3 ? opt.min_force_n : opt.min_torque_nm;
    // Weights 1 / scale^2: the noise, but never below the smallest effect worth a finding (an
    // axis with little noise, a torque, would otherwise let the replay's own small misfits
    // there outweigh the axes the cause shows on).
    rows.scale[a] = std::max(rows.noise[a], rows.floor[a]);
    d.noise_rms[a] = rows.noise[a];
  }
  d.noise_dof_rows = rows.dof_rows;
  const std::vector<FlightHypothesis> ps = BuildFlightHypotheses(ctx, error);
  if (ps.empty()) return false;
  std::set<std::string> responses;
  if (!Responses(log, &responses, error)) return false;
  for (const auto& name : responses) d.notes.push_back("channel " + name + " is a response (roles comment): never a cause");
  std::vector<FlightFinding> screened;
  if (!DiagnoseAxes(ctx, ps, rows.train, responses, opt, kernel_sigma, &screened, &d.notes, error)) return false;
  std::vector<int> candidates;
  for (int h : ScreenCandidates(ps, rows, r.residual, screened, opt.screen_top))
    if (!responses.count(ps[h].var)) candidates.push_back(h);
  CauseFit chosen;
  if (!SelectCauses(ctx, ps, rows, candidates, opt, &d, &chosen, error)) return false;
  FindUnexplained(ctx, ps, rows, chosen, &d);
  if (!ReplayFlight(log, d.extended, &d.after, error, opt.smooth_hz)) return false;
  HeldoutRmseOf(d.before, d.heldout, d.heldout_rmse_before);
  HeldoutRmseOf(d.after, d.heldout, d.heldout_rmse_after);
  std::vector<bool> row_mask(log.rows(), false);
  for (int k = 0; k < n; ++k) row_mask[k] = d.heldout[k];
  d.horizon_before_m = HorizonError(log, plant, opt.horizon_rows, 10, row_mask);
  d.horizon_after_m = d.findings.empty() ? d.horizon_before_m : HorizonError(log, d.extended, opt.horizon_rows, 10, row_mask);
  CheckSigma(log, r, opt, &d);
  return true;
}

nlohmann::json FlightFindingsJson(const FlightDiagnosis& d) {
  using nlohmann::json;
  json j;
  j["format"] = "float-flight-findings";
  j["version"] = 1;
  j["findings"] = json::array();
  for (const FlightFinding& f : d.findings) {
    const int a = static_cast<int>(std::find_if(kAxis, kAxis + 6, [&](const char* s) { return f.axis == s; }) - kAxis);
    json x;
    x["component"] = f.axis;
    x["cause"] = f.cause;
    x["variables"] = f.engine.variables;
    x["terms"] = json::array({f.param});
    x["law"] = f.law;
    x["parameter"] = f.param;
    x["size"] = {{"value", f.value}, {"se", f.se}, {"unit", f.unit}};
    x["plant_keys"] = f.plant_keys;
    const double tss_b = d.heldout_rmse_before[a], tss_a = d.heldout_rmse_after[a];
    x["heldout"] = {{"rmse_before", tss_b}, {"rmse_after", tss_a}, {"r2_before", 0.0},
                    {"r2_after", tss_b > 0 ? 1.0 - (tss_a * tss_a) / (tss_b * tss_b) : 0.0},
                    {"what", "replay residual RMS on the held-out 1 s blocks (Thue-Morse order), nominal plant vs extended plant; r2 relative to the nominal residual"}};
    x["engine"] = {{"f_stat", f.engine.f_stat}, {"p_value", f.engine.p_value}, {"threshold", f.engine.threshold},
                   {"effect_rms", f.engine.effect_rms}, {"cv_rmse_before", f.engine.rmse_before}, {"cv_rmse_after", f.engine.rmse_after}};
    x["ambiguous"] = f.engine.ambiguous;
    json alts = json::array();
    for (const auto& al : f.engine.alternatives) alts.push_back({{"parameter", al.id}, {"cause", al.cause}, {"delta_loglik", al.delta_loglik}});
    x["alternatives"] = alts;
    if (!f.experiment.empty()) x["experiment"] = f.experiment;
    x["evidence"] = {{"variable", f.engine.evidence_variable}, {"x", f.engine.evidence_x},
                     {"before", f.engine.evidence_before}, {"after", f.engine.evidence_after}};
    j["findings"].push_back(x);
  }
  json ax = json::object();
  for (int a = 0; a < 6; ++a)
    ax[kAxis[a]] = {{"heldout_rmse_before", d.heldout_rmse_before[a]}, {"heldout_rmse_after", d.heldout_rmse_after[a]},
                    {"noise_rms", d.noise_rms[a]},
                    {"sigma", {{"sigma_mean", d.sigma[a].sigma_mean}, {"disturbance_mean", d.sigma[a].residual_mean},
                               {"rms_diff", d.sigma[a].rms_diff}, {"correlation", d.sigma[a].correlation}, {"agrees", d.sigma[a].agrees}}}};
  j["axes"] = ax;
  json un = json::object();
  for (const FlightUnexplained& u : d.unexplained) un[u.axis] = {{"rms", u.rms}, {"noise_rms", u.noise_rms}, {"note", u.note}};
  j["unexplained"] = un;
  j["noise"] = {{"dof_rows", d.noise_dof_rows},
                {"what", "noise_rms per axis: the noise left after the low-pass, from the unfiltered residual above its band; "
                         "dof_rows: rows per effectively independent sample of a sum of its squares"}};
  j["horizon"] = {{"rows", 20}, {"position_rmse_before_m", d.horizon_before_m}, {"position_rmse_after_m", d.horizon_after_m}};
  j["notes"] = d.notes;
  return j;
}

std::string FormatFlightDiagnosis(const FlightDiagnosis& d) {
  std::string s;
  if (d.findings.empty() && d.unexplained.empty()) s += "no finding: the flight shows nothing the plant lacks\n";
  if (d.findings.empty() && !d.unexplained.empty()) s += "no cause named\n";
  for (const FlightFinding& f : d.findings) {
    s += f.axis + ": " + f.cause + "\n    law " + f.law + ", c = " + Fmt(f.value) + " +- " + Fmt(f.se) + " " + f.unit +
         "  (plant keys:";
    for (const auto& k : f.plant_keys) s += " " + k;
    s += ")\n";
    if (f.engine.ambiguous) {
      s += "    ambiguous with";
      for (const auto& al : f.engine.alternatives) s += " " + al.id;
      s += "; " + f.experiment + "\n";
    }
  }
  for (const FlightUnexplained& u : d.unexplained) s += "unexplained " + u.note + "\n";
  s += "held-out replay residual RMS per axis (nominal -> extended; noise floor):\n";
  for (int a = 0; a < 6; ++a)
    s += std::string("  ") + kAxis[a] + " " + Fmt(d.heldout_rmse_before[a]) + " -> " + Fmt(d.heldout_rmse_after[a]) + "; " +
         Fmt(d.noise_rms[a]) + (a < 3 ? " N\n" : " N*m\n");
  s += "0.2 s prediction of the position, RMS on held-out blocks: " + Fmt(d.horizon_before_m * 1000) + " -> " +
       Fmt(d.horizon_after_m * 1000) + " mm\n";
  for (const auto& n : d.notes)
    if (n.find("sigma") != std::string::npos) s += "  note: " + n + "\n";
  return s;
}

}  // namespace flt::diagnose
