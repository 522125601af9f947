#include "ident/diagnose/engine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "ident/diagnose/stats.h"

namespace flt::diagnose {

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fmt(double v, const char* f = "%.4g") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

Eigen::MatrixXd HypColumns(const Problem& p, const Hypothesis& h) {
  if (!h.columns.empty()) {
    Eigen::MatrixXd c(p.x.rows(), h.columns.size());
    for (size_t j = 0; j < h.columns.size(); ++j) c.col(j) = TermColumn(p, h.columns[j]);
    return c;
  }
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(p.x.rows(), 1);
  for (const auto& t : h.terms) c.col(0) += t.coef * TermColumn(p, t.factors);
  return c;
}

struct Heldout {
  double rmse = 0, r2 = 0;
};

// K contiguous blocks in row order; each predicted from a fit on the others.
// Held-out RMSE over `folds` folds. block <= 0: each fold one contiguous range of rows (time-
// blocked). block > 0: runs of `block` rows dealt to the folds in turn (run j to fold j mod K),
// so a fold is not one range of a sweep's command (see Options::heldout_blocks_by_correlation).
// Several logs (segment starts, Problem::segment_starts): the folds are cut in every log alike,
// runs never cross a seam (the run count goes on across it), so each log gives every fold rows.
Heldout BlockedCv(const Eigen::MatrixXd& D, const Eigen::VectorXd& y, int folds, int block = 0,
                  const std::vector<int>& segments = {}) {
  const int n = static_cast<int>(y.size());
  // Each block needs at least 2 rows (an 11-step thrust-stand sweep still gets 5 blocks).
  folds = std::max(2, std::min(folds, n / 2));
  std::vector<int> fold(n);
  std::vector<int> starts = {0};
  for (int s : segments)
    if (s > starts.back() && s < n) starts.push_back(s);
  starts.push_back(n);
  int runs_before = 0;  // runs dealt in the earlier logs
  for (size_t g = 0; g + 1 < starts.size(); ++g) {
    const int a = starts[g], m = starts[g + 1] - a;
    for (int r = 0; r < m; ++r)
      fold[a + r] = block > 0 ? (runs_before + r / block) % folds : static_cast<int>(static_cast<long long>(r) * folds / m);
    if (block > 0) runs_before += (m + block - 1) / block;
  }
  double sse = 0;
  for (int k = 0; k < folds; ++k) {
    const int nt = static_cast<int>(std::count(fold.begin(), fold.end(), k));
    if (nt == 0) continue;
    Eigen::MatrixXd Dt(n - nt, D.cols());
    Eigen::VectorXd yt(n - nt);
    for (int r = 0, i = 0; r < n; ++r)
      if (fold[r] != k) Dt.row(i) = D.row(r), yt[i++] = y[r];
    const Eigen::VectorXd c = SolveLeastSquares(Dt, yt);
    for (int r = 0; r < n; ++r) {
      if (fold[r] != k) continue;
      const double pr = D.cols() ? D.row(r).dot(c) : 0.0;
      sse += (y[r] - pr) * (y[r] - pr);
    }
  }
  const double tss = (y.array() - y.mean()).square().sum();
  return {std::sqrt(sse / n), tss > 0 ? 1.0 - sse / tss : 0.0};
}

// Rows over which a residual stays correlated: the first lag at which its autocorrelation is
// within its noise (2 / sqrt(n)), at least 1.
int CorrelationRows(const Eigen::VectorXd& e) {
  const int n = static_cast<int>(e.size());
  const double ee = e.squaredNorm();
  if (!(ee > 0)) return 1;
  const double lim = 2.0 / std::sqrt(std::max(n, 1));
  int l = 1;
  for (; l < n; ++l)
    if (std::abs(e.head(n - l).dot(e.tail(n - l)) / ee) < lim) break;
  return l;
}

struct Score {
  int h = -1;
  bool identifiable = false;
  double drss = 0, rss1 = 0, f = 0, p = 1, effect = 0;
};

// Nested F-test of adding the columns of `cols` to the basis of P (ry: y's residual on it).
Score Test(const Projector& P, const Eigen::VectorXd& ry, double rss0, const Eigen::MatrixXd& cols, int n) {
  Score s;
  const Eigen::MatrixXd rh_all = P.Residual(cols);
  Eigen::MatrixXd rh(n, 0);
  for (int j = 0; j < cols.cols(); ++j) {
    const double centred = (cols.col(j).array() - cols.col(j).mean()).square().sum();
    const double rr = rh_all.col(j).squaredNorm();
    if (!(rr > 1e-9 * std::max(centred, 1e-300)) || rr <= 1e-300) continue;  // not separable from C
    rh = HCat(rh, rh_all.col(j));
  }
  if (rh.cols() == 0) return s;
  const Projector Ph(rh);
  const int q = Ph.rank();
  if (q == 0) return s;
  s.identifiable = true;
  s.rss1 = std::max(std::min(Ph.Residual(ry).squaredNorm(), rss0), 1e-300);
  s.drss = std::max(rss0 - s.rss1, 0.0);
  const int dof2 = n - P.rank() - q;
  if (dof2 < 1) return s;
  s.f = (s.drss / q) / (s.rss1 / dof2);
  s.p = FSurvival(s.f, q, dof2);
  s.effect = std::sqrt(s.drss / n);
  return s;
}

// R^2 of v on C over K interleaved folds (row r in fold r % K): how well C predicts v at rows
// it was not fitted on, without the extrapolation that contiguous blocks would test.
double InterleavedR2(const Eigen::MatrixXd& C, const Eigen::VectorXd& v, int folds) {
  const int n = static_cast<int>(v.size());
  double sse = 0;
  for (int k = 0; k < folds; ++k) {
    int nt = 0;
    for (int r = 0; r < n; ++r) nt += r % folds != k;
    Eigen::MatrixXd Ct(nt, C.cols());
    Eigen::VectorXd vt(nt);
    for (int r = 0, i = 0; r < n; ++r)
      if (r % folds != k) Ct.row(i) = C.row(r), vt[i++] = v[r];
    const Eigen::VectorXd c = SolveLeastSquares(Ct, vt);
    for (int r = k; r < n; r += folds) sse += std::pow(v[r] - C.row(r).dot(c), 2);
  }
  const double tss = (v.array() - v.mean()).square().sum();
  return tss > 0 ? 1.0 - sse / tss : 0.0;
}

// Which cause a hypothesis names: channels (aux/time) by their names, inputs by theirs.
std::string CauseKey(const Problem& p, const Hypothesis& h) {
  std::set<std::string> vs;
  for (int v : h.vars) vs.insert(p.names[v]);
  std::string group = (h.family == Family::kHigherOrder || h.family == Family::kCoupling) ? "input"
                      : h.family == Family::kOrder                                        ? "order"
                                                                                          : "channel";
  std::string k = group + ":";
  for (const auto& v : vs) {
    bool is_input = std::find(p.inputs.begin(), p.inputs.end(), p.index_of_name(v)) != p.inputs.end();
    if (group == "channel" && is_input) continue;
    k += v + ",";
  }
  return k;
}

ResidualReport AnalyseResiduals(const Problem& p, const Eigen::VectorXd& r, const Options& opt) {
  ResidualReport rep;
  const int n = static_cast<int>(r.size());
  rep.n = n;
  rep.bias = r.mean();
  rep.rmse = std::sqrt(r.squaredNorm() / std::max(n, 1));
  const double tss = (p.y.array() - p.y.mean()).square().sum();
  rep.r2 = tss > 0 ? 1.0 - r.squaredNorm() / tss : 0.0;
  // Whiteness in row order.
  const Eigen::VectorXd c = r.array() - rep.bias;
  double num = 0, dw = 0;
  for (int i = 1; i < n; ++i) {
    num += c[i] * c[i - 1];
    dw += (r[i] - r[i - 1]) * (r[i] - r[i - 1]);
  }
  const double den = c.squaredNorm();
  rep.lag1 = den > 0 ? num / den : 0;
  rep.lag1_p = NormalTwoSided(rep.lag1 * std::sqrt(double(n)));
  rep.durbin_watson = r.squaredNorm() > 0 ? dw / r.squaredNorm() : 2;
  if (rep.lag1_p < opt.alpha)
    rep.notes.push_back("residuals are not white in row order: lag-1 autocorrelation " + Fmt(rep.lag1) +
                        " (p = " + Fmt(rep.lag1_p, "%.2g") + "); something changes along the log");
  // Noise floor from repeated setpoints (identical inputs).
  std::map<std::vector<double>, std::vector<int>> groups;
  for (int i = 0; i < n; ++i) {
    std::vector<double> key;
    for (int v : p.inputs) key.push_back(p.x(i, v));
    groups[key].push_back(i);
  }
  double ss = 0;
  int dof = 0;
  for (const auto& [k, rows] : groups) {
    if (rows.size() < 2) continue;
    double m = 0;
    for (int i : rows) m += p.y[i];
    m /= rows.size();
    for (int i : rows) ss += (p.y[i] - m) * (p.y[i] - m);
    dof += static_cast<int>(rows.size()) - 1;
  }
  rep.noise_dof = dof;
  if (dof >= 5) {
    rep.noise_floor = std::sqrt(ss / dof);
    rep.noise_source = "repeated setpoints (" + std::to_string(dof) + " degrees of freedom)";
  } else {
    rep.noise_floor = kNaN;
    rep.noise_source = "not available: fewer than 5 repeated setpoints";
  }
  // Binned mean residual by every column and by row order.
  std::vector<std::pair<std::string, Eigen::VectorXd>> cols;
  for (int v : p.inputs) cols.push_back({p.names[v], p.x.col(v)});
  for (int v : p.channels) cols.push_back({p.names[v], p.x.col(v)});
  Eigen::VectorXd order(n);
  for (int i = 0; i < n; ++i) order[i] = i;
  cols.push_back({"row order", order});
  const double sd = std::sqrt(den / std::max(n - 1, 1));
  const int total_bins = static_cast<int>(cols.size()) * opt.bins;
  // Bonferroni over all bins: |z| beyond the two-sided alpha / total_bins quantile.
  double z = 2.0;
  while (NormalTwoSided(z) > opt.alpha / std::max(total_bins, 1) && z < 10) z += 0.01;
  for (const auto& [name, v] : cols) {
    std::vector<int> idx(n);
    for (int i = 0; i < n; ++i) idx[i] = i;
    // std::sort with the index as tie-break: stable without std::stable_sort's nothrow temporary buffer.
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return v[a] != v[b] ? v[a] < v[b] : a < b; });
    std::vector<ResidualBin> bins;
    for (int b = 0; b < opt.bins; ++b) {
      const int lo = n * b / opt.bins, hi = n * (b + 1) / opt.bins;
      if (hi <= lo) continue;
      ResidualBin bin;
      bin.lo = v[idx[lo]];
      bin.hi = v[idx[hi - 1]];
      bin.n = hi - lo;
      for (int i = lo; i < hi; ++i) bin.mean += r[idx[i]];
      bin.mean /= bin.n;
      bin.se = sd / std::sqrt(double(bin.n));
      if (bin.se > 0 && std::abs(bin.mean - rep.bias) / bin.se > z)
        rep.notes.push_back("residual mean " + Fmt(bin.mean) + " " + p.unit + " for " + name + " in [" + Fmt(bin.lo) +
                            ", " + Fmt(bin.hi) + "] (" + Fmt((bin.mean - rep.bias) / bin.se, "%.1f") + " standard errors)");
      bins.push_back(bin);
    }
    rep.bins.push_back({name, bins});
  }
  return rep;
}

std::string Experiment(const Problem& p, const Hypothesis& a, const Hypothesis& b, double corr) {
  auto names = [&](const Hypothesis& h) {
    std::string s;
    std::set<std::string> seen;
    for (int v : h.vars)
      if (seen.insert(p.names[v]).second) s += (s.empty() ? "" : " and ") + p.names[v];
    return s;
  };
  const std::string na = names(a), nb = names(b);
  const bool a_time = std::find(a.vars.begin(), a.vars.end(), p.time) != a.vars.end() && p.time >= 0;
  const bool b_time = std::find(b.vars.begin(), b.vars.end(), p.time) != b.vars.end() && p.time >= 0;
  std::string s = "In this log " + na + " and " + nb + " move together (their features correlate at r = " +
                  Fmt(corr, "%.3f") + " once the model is fitted), so the data cannot tell them apart. ";
  const bool history = a.family == Family::kOrder || b.family == Family::kOrder;
  const bool shape = a.family == Family::kHigherOrder || a.family == Family::kCoupling ||
                     b.family == Family::kHigherOrder || b.family == Family::kCoupling;
  if (history && shape) {
    const std::string in = a.family == Family::kOrder ? nb : na;
    s += "Hysteresis or backlash and a stall-like term are told apart by the direction of approach: repeat each "
         "setpoint of " + in + " reached from both sides (from a larger and from a smaller value, in random order, e.g. "
         "+d after 0 and +d after a larger +d'), so the side no longer follows the sign or the size of the command; a "
         "history effect then changes with the side, a higher-order term does not.";
  } else if (a_time || b_time) {
    const std::string other = a_time ? nb : na;
    s += "Repeat a set of setpoints later in the session with " + other +
         " changed by an independent step (e.g. a fresh battery or a bench supply set to several levels, in random "
         "order), so that " + other + " and time no longer move together; then run diagnose on both logs together.";
  } else {
    s += "Record setpoints where " + na + " changes while " + nb + " is held constant (and the reverse), in random order.";
  }
  return s;
}

}  // namespace

int Problem::index_of_name(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

namespace {

// The role test of the undeclared channels (engine.h), and the record of every channel's role.
void CheckRoles(Problem* p, const Options& opt, std::vector<RoleCheck>* checks, std::vector<std::string>* notes) {
  const int n = static_cast<int>(p->x.rows());
  std::vector<int> varying;
  for (int v : p->inputs)
    if (p->x.col(v).maxCoeff() > p->x.col(v).minCoeff()) varying.push_back(v);
  Eigen::MatrixXd drive = Eigen::MatrixXd::Ones(n, 1);
  for (const auto& f : InputMonomials(varying, n >= 40 ? 2 : 1, -1)) {
    Eigen::VectorXd c = Eigen::VectorXd::Ones(n);  // plain monomials: no odd symmetry here
    for (int r = 0; r < n; ++r)
      for (const auto& k : f) c[r] *= std::pow(p->x(r, k.var), k.pow);
    drive = HCat(drive, c);
  }
  // The measured response enters as y, y^2 and y times each input (a response such as an
  // efficiency or a power is a smooth function of the command and the force it produced).
  const Eigen::MatrixXd no_y = drive;
  drive = HCat(drive, p->y);
  if (n >= 40) {
    drive = HCat(drive, p->y.array().square().matrix());
    for (int v : varying) drive = HCat(drive, p->y.cwiseProduct(p->x.col(v)));
  }
  Eigen::VectorXd tt(n);
  for (int r = 0; r < n; ++r) tt[r] = p->time >= 0 ? p->x(r, p->time) : r;
  if (tt.maxCoeff() > tt.minCoeff()) tt = (tt.array() - tt.mean()) / (tt.maxCoeff() - tt.minCoeff());
  Eigen::MatrixXd tb(n, 4);
  tb << Eigen::VectorXd::Ones(n), tt, tt.array().square().matrix(), tt.array().cube().matrix();
  const int folds = std::min(5, std::max(2, n / 4));
  (void)no_y;
  auto check = [&](int c, const std::string& declared) {
    RoleCheck rc;
    rc.name = p->names[c];
    rc.declared = declared;
    const Eigen::VectorXd v = p->x.col(c);
    if (!(v.maxCoeff() > v.minCoeff())) {
      rc.r2_drive = rc.r2_time = kNaN;
      rc.role = declared == "undeclared" ? "condition" : declared;
      rc.verdict = "constant in these rows: not tested, not a candidate";
      return rc;
    }
    rc.r2_drive = InterleavedR2(drive, v, folds);
    rc.r2_time = InterleavedR2(tb, v, folds);
    const bool driven = rc.r2_drive >= opt.role_r2 && (1 - rc.r2_drive) <= opt.role_ratio * std::max(1 - rc.r2_time, 0.0);
    const std::string nums = "R^2 " + Fmt(rc.r2_drive, "%.4f") + " from the commands and the response, " +
                             Fmt(rc.r2_time, "%.4f") + " from time order";
    if (declared != "undeclared") {
      rc.role = declared;
      rc.verdict = "declared " + declared + " (" + nums + ")";
    } else if (driven) {
      rc.role = "response";
      rc.verdict = "driven by the commands and the response (" + nums + "): treated as a response";
    } else {
      rc.role = "condition";
      rc.verdict = std::string(rc.r2_drive >= opt.role_r2 ? "explained by the commands, but time order explains it as well"
                                                          : "not explained by the commands and the response") +
                   " (" + nums + "): a condition";
    }
    return rc;
  };
  std::vector<int> keep;
  for (int c : p->channels) {
    const bool und = std::find(p->undeclared.begin(), p->undeclared.end(), c) != p->undeclared.end();
    if (c == p->time) {
      RoleCheck rc{p->names[c], und ? "undeclared" : "condition", "condition", kNaN, kNaN, "the time channel: a condition"};
      checks->push_back(rc);
      keep.push_back(c);
      continue;
    }
    RoleCheck rc = check(c, und ? "undeclared" : "condition");
    if (rc.role == "response") {
      p->responses.push_back(c);
      notes->push_back("channel '" + rc.name + "' has no declared role and is " + rc.verdict +
                       " (declare it with '# roles: " + rc.name + "=condition' or --role to override)");
    } else {
      keep.push_back(c);
    }
    checks->push_back(rc);
  }
  for (int c : p->responses)
    if (std::find(p->channels.begin(), p->channels.end(), c) == p->channels.end()) checks->push_back(check(c, "response"));
  p->channels = keep;
}

int ChannelOf(const Problem& p, const Hypothesis& h) {
  for (int v : h.vars)
    if (std::find(p.inputs.begin(), p.inputs.end(), v) == p.inputs.end()) return v;
  return -1;
}

}  // namespace

bool Diagnose(const Problem& problem, const Options& opt, Diagnosis* out, std::string* error) {
  *out = Diagnosis{};
  out->component = problem.component;
  out->problem = problem;
  Problem& p = out->problem;
  const int n = static_cast<int>(p.x.rows());
  if (n < 10) {
    *error = p.component + ": only " + std::to_string(n) + " rows; the diagnosis needs at least 10";
    return false;
  }
  if (p.y.size() != n) {
    *error = p.component + ": response and table differ in length";
    return false;
  }
  const Eigen::VectorXd pred = Prediction(p);
  out->residuals = AnalyseResiduals(p, p.y - pred, opt);
  CheckRoles(&p, opt, &out->role_checks, &out->notes);

  const std::vector<Hypothesis> hs = BuildDictionary(&p, opt.dictionary, &out->derived);
  const int m_all = static_cast<int>(hs.size());
  int m = 0;
  for (const auto& h : hs) m += !h.mediator;
  const double thr = opt.bonferroni ? opt.alpha / std::max(m, 1) : opt.alpha;
  std::vector<Eigen::MatrixXd> hcol(m_all);
  for (int i = 0; i < m_all; ++i) hcol[i] = HypColumns(p, hs[i]);

  // Base: the model's own terms, re-fitted (a constant if it has none and is not odd).
  Eigen::MatrixXd B(n, 0);
  for (const auto& t : p.model) B = HCat(B, TermColumn(p, t.factors));
  const bool base_constant = B.cols() == 0 && p.odd < 0 && p.intercept;
  if (base_constant) B = Eigen::MatrixXd::Ones(n, 1);
  std::vector<bool> base_keep(B.cols(), true);  // false: replaced by an accepted supply form
  auto base_kept = [&](const std::vector<int>& drop) {
    Eigen::MatrixXd K(n, 0);
    for (int j = 0; j < B.cols(); ++j)
      if (base_keep[j] && std::find(drop.begin(), drop.end(), j) == drop.end()) K = HCat(K, B.col(j));
    return K;
  };
  Eigen::MatrixXd Pr(n, 0);
  for (const auto& q : p.pruned) Pr = HCat(Pr, TermColumn(p, q));
  // Control: all input monomials up to control_degree (fewer if the rows cannot carry them).
  Eigen::MatrixXd Ctrl(n, 0);
  for (int deg = opt.control_degree; deg >= 1; --deg) {
    std::vector<int> varying;
    for (int v : p.inputs)
      if (p.x.col(v).maxCoeff() > p.x.col(v).minCoeff()) varying.push_back(v);
    const auto monos = InputMonomials(varying, deg, p.odd);
    if (static_cast<int>(monos.size()) + B.cols() > n / 2 && deg > 1) continue;
    Ctrl.resize(n, 0);
    if (p.odd < 0) Ctrl = Eigen::MatrixXd::Ones(n, 1);
    for (const auto& f : monos) Ctrl = HCat(Ctrl, TermColumn(p, f));
    for (const auto& f : p.control_extra) Ctrl = HCat(Ctrl, TermColumn(p, f));
    if (deg < opt.control_degree)
      out->notes.push_back("control basis reduced to degree " + std::to_string(deg) + " (only " + std::to_string(n) + " rows)");
    break;
  }

  // How the held-out folds are cut (Options::heldout_blocks_by_correlation).
  int block = 0;
  if (opt.heldout_blocks_by_correlation) {
    const Eigen::VectorXd rc = Projector(HCat(HCat(B, Pr), Ctrl)).Residual(p.y);
    const int folds = std::max(2, std::min(opt.folds, n / 2));
    block = std::clamp(CorrelationRows(rc), 1, std::max(1, n / folds));
  }
  out->heldout_block_rows = block;
  std::vector<int> accepted;
  auto accepted_cols = [&](int skip) {
    Eigen::MatrixXd A(n, 0);
    for (int a : accepted)
      if (a != skip) A = HCat(A, hcol[a]);
    return A;
  };
  auto noise_now = [&](const Projector& Pc, double rss_c) {
    if (std::isfinite(out->residuals.noise_floor)) return out->residuals.noise_floor;
    if (std::isfinite(p.noise_sd) && p.noise_sd > 0) return p.noise_sd;
    return std::sqrt(rss_c / std::max(n - Pc.rank(), 1));
  };
  // The model as it would be with hypothesis h added (its replaced base terms removed).
  auto with = [&](int h) { return HCat(HCat(base_kept(hs[h].replaces), accepted_cols(-1)), hcol[h]); };
  bool mediators_noted = false;

  for (int round = 0; round < opt.max_findings; ++round) {
    const Eigen::MatrixXd Din = HCat(base_kept({}), accepted_cols(-1));  // the model (held-out comparisons)
    const Eigen::MatrixXd Dtest = HCat(HCat(B, accepted_cols(-1)), Pr);  // its family (tests)
    const Eigen::MatrixXd Dctrl = HCat(Dtest, Ctrl);
    const Projector Pin(Dtest), Pctrl(Dctrl);
    const Eigen::VectorXd ryin = Pin.Residual(p.y), ryc = Pctrl.Residual(p.y);
    const double rssin = ryin.squaredNorm(), rssc = ryc.squaredNorm();
    const double noise = noise_now(Pctrl, rssc);
    std::vector<Score> sc, med;
    for (int i = 0; i < m_all; ++i) {
      if (std::find(accepted.begin(), accepted.end(), i) != accepted.end()) continue;
      Score s = hs[i].needs_control ? Test(Pctrl, ryc, rssc, hcol[i], n) : Test(Pin, ryin, rssin, hcol[i], n);
      s.h = i;
      if (s.identifiable) (hs[i].mediator ? med : sc).push_back(s);
    }
    auto by_p = [](const Score& a, const Score& b) { return a.p != b.p ? a.p < b.p : a.drss > b.drss; };
    std::sort(sc.begin(), sc.end(), by_p);
    std::sort(med.begin(), med.end(), by_p);
    const Heldout before = BlockedCv(Din, p.y, opt.folds, block, p.segment_starts);
    int chosen = -1;
    Heldout after;
    int checked = 0;
    for (size_t k = 0; k < sc.size() && checked < 5; ++k) {
      const Score& s = sc[k];
      if (s.p >= thr) break;
      if (s.effect < opt.min_effect * noise || s.effect < opt.min_effect_abs) continue;
      ++checked;
      after = BlockedCv(with(s.h), p.y, opt.folds, block, p.segment_starts);
      if (after.rmse <= before.rmse * (1.0 - opt.min_heldout_gain)) {
        chosen = static_cast<int>(k);
        break;
      }
      out->notes.push_back(hs[s.h].id + ": significant (p = " + Fmt(s.p, "%.2g") + ") but no held-out gain (RMSE " +
                           Fmt(before.rmse) + " -> " + Fmt(after.rmse) + "): not accepted");
    }
    if (chosen < 0) {
      // Only responses explain what is left: say so, name no cause.
      if (!med.empty() && med[0].p < thr && med[0].effect >= opt.min_effect * noise && !mediators_noted) {
        mediators_noted = true;
        const Hypothesis& h = hs[med[0].h];
        const int r = ChannelOf(p, h);
        const std::string rn = r >= 0 ? p.names[r] : h.id;
        out->mediators.push_back(rn);
        out->notes.push_back("the residual of " + p.component + " follows the response " + rn + " (" + h.form + ", p = " +
                             Fmt(med[0].p, "%.2g") + "), an outcome of the commands, not a cause; no logged condition "
                             "explains it: log the condition that drives " + rn + " (supply voltage, temperature, ...)");
      }
      break;
    }
    // Every form of the same cause, held out: the physics form that predicts best wins (among
    // the significant ones), and the others are reported with it.
    std::vector<FormScore> forms;
    Score best = sc[chosen];
    {
      const std::string key0 = CauseKey(p, hs[best.h]);
      double best_rmse = after.rmse;
      for (const Score& s : sc) {
        const Hypothesis& o = hs[s.h];
        if (CauseKey(p, o) != key0 || o.family == Family::kOrder) continue;
        FormScore fs;
        fs.id = o.id;
        fs.form = o.form;
        fs.family = o.family;
        fs.p_value = s.p;
        const Heldout ho = s.h == best.h ? after : BlockedCv(with(s.h), p.y, opt.folds, block, p.segment_starts);
        fs.heldout_rmse = ho.rmse;
        forms.push_back(fs);
        if (s.p < thr && s.effect >= opt.min_effect * noise && ho.rmse < best_rmse) {
          best_rmse = ho.rmse;
          best = s;
          after = ho;
        }
      }
      std::sort(forms.begin(), forms.end(), [](const FormScore& a, const FormScore& b) { return a.heldout_rmse < b.heldout_rmse; });
    }
    const Hypothesis& h = hs[best.h];
    Finding f;
    f.forms = forms;
    f.hypothesis = h;
    {
      std::set<std::string> seen;
      for (int v : h.vars)
        if (seen.insert(p.names[v]).second) f.variables.push_back(p.names[v]);
    }
    f.f_stat = best.f;
    f.p_value = best.p;
    f.threshold = thr;
    f.hypotheses_tested = m;
    f.effect_rms = best.effect;
    f.noise = noise;
    f.rmse_before = before.rmse;
    f.rmse_after = after.rmse;
    f.r2_before = before.r2;
    f.r2_after = after.r2;
    const std::string key = CauseKey(p, h);
    // The mechanism: the response that explains the residual best, if it moves with the cause.
    const int cause_ch = ChannelOf(p, h);
    if (cause_ch >= 0 && !med.empty() && med[0].p < thr) {
      const Hypothesis& mh = hs[med[0].h];
      const int r = ChannelOf(p, mh);
      if (r >= 0) {
        const Projector Pc(Ctrl.cols() ? Ctrl : Eigen::MatrixXd::Ones(n, 1));
        const Eigen::VectorXd a = Pc.Residual(p.x.col(cause_ch)), b = Pc.Residual(p.x.col(r));
        const double den = std::sqrt(a.squaredNorm() * b.squaredNorm());
        const double corr = den > 0 ? a.dot(b) / den : 0;
        f.mechanism_variables = {p.names[r]};
        f.mechanism_p = med[0].p;
        f.mechanism_partial_r = corr;
        const std::string& w = p.words.size() > size_t(r) && !p.words[r].empty() ? p.words[r] : p.names[r];
        const std::string& wc = p.words.size() > size_t(cause_ch) && !p.words[cause_ch].empty() ? p.words[cause_ch] : p.names[cause_ch];
        f.mechanism = p.component + " follows " + w + ", which " + (corr >= 0 ? "falls with " : "rises as ") + wc +
                      (corr >= 0 ? "" : " falls") + " (partial correlation given the commands r = " + Fmt(corr, "%.3f") +
                      "); " + p.names[r] + " is a response, so the cause is " + p.names[cause_ch];
      }
    }
    // Ambiguity: other causes that explain the residual about as well (same basis for both).
    std::set<std::string> alt_keys;  // one alternative per other cause (sc is sorted: the best one)
    const Projector Ph(HCat(Dtest, hcol[best.h]));
    const double rss_h = std::max(Ph.Residual(p.y).squaredNorm(), 1e-300);
    const Eigen::MatrixXd rh = Pin.Residual(hcol[best.h]);
    for (const Score& s : sc) {
      if (s.h == best.h || s.p >= thr) continue;
      const Hypothesis& o = hs[s.h];
      if (CauseKey(p, o) == key) continue;
      const Projector Po(HCat(Dtest, hcol[s.h]));
      const double rss_o = std::max(Po.Residual(p.y).squaredNorm(), 1e-300);
      if (Po.rank() <= Pin.rank()) continue;
      const double dll = 0.5 * n * std::log(rss_o / rss_h);
      // Below the smallest effect that matters (min_effect_abs), two fits that differ by less
      // are not told apart by this log, however small the noise: the likelihood would separate
      // them by a difference no one could act on.
      const double fit_diff = (Ph.Residual(p.y) - Po.Residual(p.y)).norm() / std::sqrt(static_cast<double>(n));
      const bool below_resolution = opt.min_effect_abs > 0 && fit_diff < opt.min_effect_abs;
      if (dll >= opt.ambiguity_log_ratio && !below_resolution) continue;
      // A distinct second effect would still add after the chosen one: then it is not an alternative.
      const Projector Pboth(HCat(h.needs_control || o.needs_control ? Dctrl : Dtest, hcol[best.h]));
      const Eigen::VectorXd ry2 = Pboth.Residual(p.y);
      const Score again = Test(Pboth, ry2, ry2.squaredNorm(), hcol[s.h], n);
      if (again.identifiable && again.p < thr && !below_resolution) continue;
      Alternative alt;
      alt.id = o.id;
      alt.cause = o.cause;
      alt.form = o.form;
      alt.family = o.family;
      std::set<std::string> seen;
      for (int v : o.vars)
        if (seen.insert(p.names[v]).second) alt.variables.push_back(p.names[v]);
      alt.p_value = s.p;
      alt.delta_loglik = dll;
      const Eigen::VectorXd ro = Pin.Residual(hcol[s.h]).col(0), rh0 = rh.col(0);
      const double den = std::sqrt(rh0.squaredNorm() * ro.squaredNorm());
      alt.correlation = den > 0 ? std::abs(rh0.dot(ro)) / den : 0;
      // Keep one alternative per other cause: the best-fitting one.
      const std::string okey = CauseKey(p, o);
      if (!alt_keys.insert(okey).second) continue;
      if (f.alternatives.empty()) f.experiment = Experiment(p, h, o, alt.correlation);
      f.alternatives.push_back(alt);
    }
    f.ambiguous = !f.alternatives.empty();
    {
      int ev = h.vars.empty() ? -1 : h.vars[0];
      for (int v : h.vars)
        if (std::find(p.inputs.begin(), p.inputs.end(), v) == p.inputs.end()) ev = v;  // a channel, if any
      if (ev >= 0) {
        const Eigen::VectorXd rb = Projector(Din).Residual(p.y);
        const Eigen::VectorXd ra = Projector(with(best.h)).Residual(p.y);
        f.evidence_variable = p.names[ev];
        for (int r = 0; r < n; ++r) {
          f.evidence_x.push_back(p.x(r, ev));
          f.evidence_before.push_back(rb[r]);
          f.evidence_after.push_back(ra[r]);
        }
      }
    }
    accepted.push_back(best.h);
    for (int k : h.replaces)
      if (k >= 0 && k < static_cast<int>(base_keep.size()) && !base_constant) base_keep[k] = false;
    out->findings.push_back(f);

    // Re-test the earlier findings given the new one.
    for (size_t k = 0; k + 1 < accepted.size();) {
      const int a = accepted[k];
      Eigen::MatrixXd D = HCat(HCat(B, accepted_cols(a)), Pr);
      if (hs[a].needs_control) D = HCat(D, Ctrl);
      const Projector P(D);
      const Eigen::VectorXd ry = P.Residual(p.y);
      const Score s = Test(P, ry, ry.squaredNorm(), hcol[a], n);
      if (!s.identifiable || s.p >= thr) {
        out->notes.push_back(hs[a].id + ": dropped after " + h.id + " was accepted (p = " + Fmt(s.p, "%.2g") + ")");
        for (int j : hs[a].replaces)
          if (j >= 0 && j < static_cast<int>(base_keep.size())) base_keep[j] = true;
        accepted.erase(accepted.begin() + static_cast<long>(k));
        out->findings.erase(std::remove_if(out->findings.begin(), out->findings.end(),
                                           [&](const Finding& x) { return x.hypothesis.id == hs[a].id; }),
                            out->findings.end());
        continue;
      }
      ++k;
    }
  }

  // Pruned terms that the findings make significant again join the extension.
  std::vector<int> readmit;
  if (!accepted.empty() && !p.pruned.empty()) {
    const double thr_p = opt.bonferroni ? opt.alpha / p.pruned.size() : opt.alpha;
    for (size_t q = 0; q < p.pruned.size(); ++q) {
      Eigen::MatrixXd D = HCat(base_kept({}), accepted_cols(-1));
      for (int k : readmit) D = HCat(D, Pr.col(k));
      const Projector P(D);
      const Eigen::VectorXd ry = P.Residual(p.y);
      const Score s = Test(P, ry, ry.squaredNorm(), Pr.col(q), n);
      if (s.identifiable && s.p < thr_p) {
        readmit.push_back(static_cast<int>(q));
        out->readmitted.push_back(FormatFactors(p, p.pruned[q]));
        out->notes.push_back("pruned term " + FormatFactors(p, p.pruned[q]) + " is significant once the findings are "
                             "accounted for (p = " + Fmt(s.p, "%.2g") + "): re-admitted into the extension");
      }
    }
  }
  // Final joint fit on all rows: the extension's coefficients.
  Eigen::MatrixXd A = accepted_cols(-1);
  for (int k : readmit) A = HCat(A, Pr.col(k));
  const Eigen::MatrixXd D = HCat(base_kept({}), A);
  const Eigen::VectorXd coef = SolveLeastSquares(D, p.y);
  const Eigen::VectorXd fit = D * coef;
  out->rmse_fit = std::sqrt((p.y - fit).squaredNorm() / n);
  const double tss = (p.y.array() - p.y.mean()).square().sum();
  out->r2_fit = tss > 0 ? 1.0 - (p.y - fit).squaredNorm() / tss : 0.0;
  int col = 0;
  std::vector<Term> terms;
  auto add = [&](const std::vector<Factor>& f, double c) {
    for (auto& t : terms)
      if (t.factors == f) {
        t.coef += c;
        return;
      }
    terms.push_back({f, c});
  };
  if (base_constant) add({}, coef[col++]);
  for (size_t k = 0; k < p.model.size(); ++k)
    if (base_keep[k]) add(p.model[k].factors, coef[col++]);
  for (int a : accepted) {
    Finding* fp = nullptr;
    for (auto& f : out->findings)
      if (f.hypothesis.id == hs[a].id) fp = &f;
    if (!hs[a].columns.empty()) {
      for (const auto& cf : hs[a].columns) {
        const double c = coef[col++];
        if (fp) fp->coefs.push_back(c);
        add(cf, c);
      }
    } else {
      const double c = coef[col++];
      if (fp) fp->coefs.push_back(c);
      for (const auto& t : hs[a].terms) add(t.factors, c * t.coef);
    }
    if (fp && !fp->coefs.empty()) fp->coef = fp->coefs[0];
  }
  for (int k : readmit) add(p.pruned[k], coef[col++]);
  out->refit_model = terms;
  out->heldout_rmse_model = BlockedCv(B, p.y, opt.folds, block, p.segment_starts).rmse;
  out->heldout_rmse_extended = BlockedCv(D, p.y, opt.folds, block, p.segment_starts).rmse;
  return true;
}

}  // namespace flt::diagnose
