#pragma once
// Shared set-up of the allocator tests: the repository's fitted model, its default limits,
// commands from actuator settings, and the "worse than" rule of the benchmark.
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "runtime/alloc/allocator.h"
#include "runtime/model/model_file.h"

namespace flt::test {

inline ModelFile RepoModel() {
  ModelFile m;
  std::string err;
  EXPECT_TRUE(LoadModelFile(std::string(FLOAT_SOURCE_DIR) + "/data/model.json", &m, &err)) << err;
  return m;
}

// Default limits and weights; the deadline is lifted so that what a test asserts about the
// answer does not depend on how loaded the machine is (the deadline has its own test).
inline AllocatorConfig DefaultConfig(const ModelFile& m) {
  AllocatorConfig c;
  c.limits = DefaultLimits(m);
  c.deadline_us = 1e6;
  return c;
}

inline std::unique_ptr<Allocator> Make(const std::string& backend, const ModelFile& m, const AllocatorConfig& c) {
  std::string err;
  auto a = MakeAllocator(backend, m, c, &err);
  EXPECT_TRUE(a) << backend << ": " << err;
  return a;
}

inline Vec6 ModelWrench(const ModelFile& m, const Vec6& u) {
  WrenchModel wm;
  std::string err;
  EXPECT_TRUE(wm.Configure(m, &err)) << err;
  Vec6 w;
  EXPECT_EQ(wm.Wrench(u.data(), nullptr, w.data()), EvalStatus::kOk);
  return w;
}

// The benchmark's rule: cost a is worse than b by more than 1e-6 relative, with an absolute
// floor of 1e-10 (weighted N^2, a wrench error of ~1e-5 N) so that two exact fits compare equal.
inline bool Worse(double a, double b) { return a > b * (1 + 1e-6) + 1e-10; }

inline void ExpectWithin(const Vec6& u, const ActuatorLimits& L, const std::string& what) {
  for (int i = 0; i < 6; ++i) {
    EXPECT_TRUE(std::isfinite(u[i])) << what << ": u" << i;
    EXPECT_GE(u[i], L.min[i]) << what << ": u" << i;
    EXPECT_LE(u[i], L.max[i]) << what << ": u" << i;
  }
}

}  // namespace flt::test
