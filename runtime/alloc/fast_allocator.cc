#include <algorithm>
#include <chrono>

#include "runtime/alloc/allocator_base.h"
#include "runtime/alloc/backends.h"
#include "runtime/alloc/box_lm.h"
#include "runtime/alloc/lca.h"

namespace flt {

namespace {

class FastAllocator final : public AllocatorBase {
 public:
  const char* name() const override { return "fast"; }
  bool Configure(const ModelFile& model, const AllocatorConfig& config, std::string* error) {
    if (!ConfigureBase(model, config, error)) return false;
    std::string ignored;  // without a linear baseline the restart starts from the box centre
    linear_.Parse(model, &ignored);
    attained_cost_ = config_.tolerance.cwiseAbs2().dot(config_.weights);
    if (!compiled_.Build(model_, error)) return false;
    return true;
  }

 private:
  Outcome Solve(const Step& s) noexcept override {
    BoxLmProblem p;
    p.model = &compiled_;
    p.aux = s.aux;
    p.w_cmd = s.w_cmd;
    p.weights = config_.weights;
    p.lo = s.lo;
    p.hi = s.hi;
    p.scale = scale_;
    BoxLmOptions opt;
    opt.max_iterations = config_.max_iterations;
    if (config_.deadline_us < 1e12) {  // larger (inf): no deadline
      const double ns = std::max(0.0, config_.deadline_us) * 1e3;
      opt.deadline = s.t0 + std::chrono::nanoseconds(static_cast<long long>(ns));
    }
    BoxLmResult best = SolveBoxLm(p, s.start, opt);
    Outcome o;
    o.iterations = best.iterations;
    // Not attained from the warm start: the command is outside the attainable set, or the
    // warm start sits in a poor local minimum. A restart from a different basin (the linear
    // answer) decides; on a cold start also the continuation path below.
    if (best.cost > attained_cost_ && !best.deadline_hit) {
      Vec6 seed = 0.5 * (s.lo + s.hi);
      if (linear_.ok()) linear_.Solve(s.w_cmd, s.lo, s.hi, &seed);
      // A probe of two iterations decides: Gauss-Newton is near its basin's floor by then, so a
      // restart still above the warm answer is taken to be in the same or a worse basin. (The
      // restart won on 16 of 11,164 saturated steps of float-bench-alloc; with the probe the
      // benchmark's costs, ok% and frac_worse did not change on seeds 1-3.)
      BoxLmOptions probe = opt;
      probe.max_iterations = std::min(opt.max_iterations, kProbeIterations);
      BoxLmResult again = SolveBoxLm(p, seed, probe);
      if (!again.converged && !again.deadline_hit && again.cost < best.cost) {
        BoxLmOptions rest = opt;
        rest.max_iterations = opt.max_iterations - again.iterations;
        const int used = again.iterations;
        again = SolveBoxLm(p, again.u, rest);
        again.iterations += used;
      }
      o.iterations += again.iterations;
      if (again.cost < best.cost) best = again;
      best.deadline_hit = best.deadline_hit || again.deadline_hit;
      o.iterations += ContinuationRestart(p, s, opt, &best);
    }
    o.u = best.u;
    o.has_achieved = !best.eval_failed;
    o.achieved = best.w;
    o.deadline_hit = best.deadline_hit;
    return o;
  }
  // A cold start (the box is wide: most of an actuator's range, e.g. the first step or a long
  // dt; a rate box at 100 Hz spans at most half the throttle range) can land in a poor corner
  // of the box that neither the warm start nor the linear answer leaves.
  // Then solve in the box shrunk about its centre to 30 % and 70 % first and follow that path
  // to the full box, much as an interior-point method follows its central path.
  int ContinuationRestart(const BoxLmProblem& p, const Step& s, const BoxLmOptions& opt, BoxLmResult* best) noexcept {
    bool wide = false;
    for (int i = 0; i < 6; ++i) wide = wide || s.hi[i] - s.lo[i] > 0.75 * scale_[i];
    if (!wide || best->cost <= attained_cost_ || best->deadline_hit) return 0;
    const Vec6 c = 0.5 * (s.lo + s.hi);
    BoxLmProblem q = p;
    Vec6 u = c;
    int iterations = 0;
    for (double f : {0.3, 0.7, 1.0}) {
      q.lo = c + f * (s.lo - c);
      q.hi = c + f * (s.hi - c);
      const BoxLmResult r = SolveBoxLm(q, u, opt);
      iterations += r.iterations;
      u = r.u;
      if (r.deadline_hit) {
        best->deadline_hit = true;
        return iterations;
      }
      if (f == 1.0 && r.cost < best->cost) *best = r;
    }
    return iterations;
  }

  static constexpr int kProbeIterations = 2;
  LinearBaseline linear_;
  CompiledWrench compiled_;
  double attained_cost_ = 0;
};

}  // namespace

std::unique_ptr<Allocator> MakeFastAllocator(const ModelFile& model, const AllocatorConfig& config, std::string* error) {
  auto a = std::make_unique<FastAllocator>();
  if (!a->Configure(model, config, error)) return nullptr;
  return a;
}

}  // namespace flt
