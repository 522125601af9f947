// The Ipopt reference backend (backends.h). Ipopt allocates and may throw internally; both stay
// inside this file (the solve is wrapped), so Allocate() keeps its contract except for the
// no-allocation rule, which the reference does not claim.
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <cmath>
#include <limits>

#include "runtime/alloc/allocator_base.h"
#include "runtime/alloc/backends.h"

namespace flt {

namespace {

using Ipopt::Index;
using Ipopt::Number;

// min_x sum_i weight_i (w_i(u) - w_cmd_i)^2, u = scale .* x (scaled variables).
class AllocationNlp : public Ipopt::TNLP {
 public:
  const WrenchModel* model = nullptr;
  const double* aux = nullptr;
  Vec6 w_cmd, weights, lo, hi, start, scale;
  Vec6 solution;
  bool solved = false;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = 6;
    m = 0;
    nnz_jac_g = 0;
    nnz_h_lag = 21;
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Index, Number* x_l, Number* x_u, Index, Number*, Number*) override {
    for (int i = 0; i < 6; ++i) {
      x_l[i] = lo[i] / scale[i];
      x_u[i] = hi[i] / scale[i];
    }
    return true;
  }
  bool get_starting_point(Index, bool, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
    for (int i = 0; i < 6; ++i) x[i] = start[i] / scale[i];
    return true;
  }
  bool eval_f(Index, const Number* x, bool, Number& f) override {
    Vec6 w;
    const Vec6 u = U(x);
    if (model->Wrench(u.data(), aux, w.data()) != EvalStatus::kOk) return false;
    f = (w - w_cmd).cwiseAbs2().dot(weights);
    return std::isfinite(f);
  }
  bool eval_grad_f(Index, const Number* x, bool, Number* g) override {
    Vec6 w;
    Mat6 J;
    if (model->WrenchJacobian(U(x), aux, &w, &J) != EvalStatus::kOk) return false;
    const Vec6 grad = 2 * scale.asDiagonal() * (J.transpose() * weights.cwiseProduct(w - w_cmd));
    for (int i = 0; i < 6; ++i) g[i] = grad[i];
    return grad.allFinite();
  }
  bool eval_g(Index, const Number*, bool, Index, Number*) override { return true; }
  bool eval_jac_g(Index, const Number*, bool, Index, Index, Index*, Index*, Number*) override { return true; }
  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number*, bool, Index, Index* iRow,
              Index* jCol, Number* values) override {
    if (values == nullptr) {
      int k = 0;
      for (int i = 0; i < 6; ++i)
        for (int j = 0; j <= i; ++j) iRow[k] = i, jCol[k] = j, ++k;
      return true;
    }
    // d2f/du2 = 2 J' W J + 2 sum_k W_k e_k d2w_k/du2, the second derivatives by central
    // differences of the analytic Jacobian (the model is a low-order polynomial).
    const Vec6 u = U(x);
    Vec6 w;
    Mat6 J;
    if (model->WrenchJacobian(u, aux, &w, &J) != EvalStatus::kOk) return false;
    const Vec6 we = weights.cwiseProduct(w - w_cmd);
    Mat6 H = 2 * J.transpose() * weights.asDiagonal() * J;
    for (int j = 0; j < 6; ++j) {
      const double h = 1e-5 * scale[j];
      Vec6 up = u, um = u, wp, wm;
      up[j] += h;
      um[j] -= h;
      Mat6 Jp, Jm;
      if (model->WrenchJacobian(up, aux, &wp, &Jp) != EvalStatus::kOk ||
          model->WrenchJacobian(um, aux, &wm, &Jm) != EvalStatus::kOk)
        return false;
      const Mat6 dJ = (Jp - Jm) / (2 * h);  // dJ(k, i)/du_j
      H.col(j) += 2 * dJ.transpose() * we;
    }
    H = 0.5 * (H + H.transpose());
    H = scale.asDiagonal() * H * scale.asDiagonal();
    int k = 0;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j <= i; ++j) values[k++] = obj_factor * H(i, j);
    return H.allFinite();
  }
  void finalize_solution(Ipopt::SolverReturn, Index, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    solution = U(x);
    solved = solution.allFinite();
  }

 private:
  Vec6 U(const Number* x) const {
    Vec6 u;
    for (int i = 0; i < 6; ++i) u[i] = x[i] * scale[i];
    return u;
  }
};

class IpoptAllocator final : public AllocatorBase {
 public:
  const char* name() const override { return "ipopt"; }
  bool Configure(const ModelFile& model, const AllocatorConfig& config, std::string* error) {
    if (!ConfigureBase(model, config, error)) return false;
    app_ = IpoptApplicationFactory();
    auto opt = app_->Options();
    opt->SetIntegerValue("print_level", 0);
    opt->SetStringValue("sb", "yes");  // no banner
    opt->SetNumericValue("tol", 1e-10);
    opt->SetIntegerValue("max_iter", 200);
    opt->SetNumericValue("bound_relax_factor", 0.0);  // stay within the actuator bounds
    // Per-solve overhead: MUMPS reserves 10x its estimated workspace by default (6 variables).
    opt->SetIntegerValue("mumps_mem_percent", 5);
    if (app_->Initialize() != Ipopt::Solve_Succeeded) {
      *error = "ipopt: could not initialise the Ipopt application";
      return false;
    }
    nlp_ = new AllocationNlp();
    nlp_->model = &model_;
    nlp_->weights = config_.weights;
    nlp_->scale = scale_;
    return true;
  }

 private:
  Outcome Solve(const Step& s) noexcept override {
    Outcome o;
    o.u = s.start;
    nlp_->aux = s.aux;
    nlp_->w_cmd = s.w_cmd;
    nlp_->lo = s.lo;
    nlp_->hi = s.hi;
    nlp_->start = s.start;
    nlp_->solved = false;
    Ipopt::ApplicationReturnStatus st = Ipopt::Internal_Error;
    try {
      // Same structure every step: re-optimise (Ipopt keeps its problem set-up).
      st = first_ ? app_->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp_)))
                  : app_->ReOptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp_)));
      first_ = false;
    } catch (...) {
      return o;
    }
    if (nlp_->solved) o.u = nlp_->solution;
    o.deadline_hit = st == Ipopt::Maximum_Iterations_Exceeded || st == Ipopt::Maximum_CpuTime_Exceeded;
    try {
      auto stats = app_->Statistics();
      o.iterations = IsValid(stats) ? stats->IterationCount() : 0;
    } catch (...) {
    }
    return o;
  }
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  Ipopt::SmartPtr<AllocationNlp> nlp_;
  bool first_ = true;
};

}  // namespace

std::unique_ptr<Allocator> MakeIpoptAllocator(const ModelFile& model, const AllocatorConfig& config,
                                              std::string* error) {
  auto a = std::make_unique<IpoptAllocator>();
  if (!a->Configure(model, config, error)) return nullptr;
  return a;
}

}  // namespace flt
