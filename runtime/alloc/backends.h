#pragma once
// The backends behind MakeAllocator() (allocator.h). Each factory may allocate and reports
// why it refuses a model or config.
//   lca    closed-form linear baseline (lca.h); refuses a model without "linear_baseline"
//   fast   projected LM (box_lm.h), warm-started from the previous command; when the result
//          does not attain the command, one restart from the lca answer (or, without a linear
//          baseline, the box centre) inside the same deadline, and on a cold start (wide box)
//          a continuation from the box centre through shrunk boxes; the best one is kept.
//          Each solve is bounded by config.max_iterations (so at most 5x that per step), all of
//          them together by config.deadline_us
//   ipopt  Ipopt 3.x through its C++ TNLP interface: one application set up at configure time
//          (output silenced), per step warm-started from the previous command; the exact
//          Hessian of the objective (analytic Jacobian, second derivatives by central
//          differences of it). No deadline: it is the paper-faithful reference.
#include <memory>
#include <string>

#include "runtime/alloc/allocator.h"

namespace flt {

std::unique_ptr<Allocator> MakeLcaAllocator(const ModelFile& model, const AllocatorConfig& config, std::string* error);
std::unique_ptr<Allocator> MakeFastAllocator(const ModelFile& model, const AllocatorConfig& config, std::string* error);
std::unique_ptr<Allocator> MakeIpoptAllocator(const ModelFile& model, const AllocatorConfig& config, std::string* error);

}  // namespace flt
