#pragma once
// Percentiles of a per-cycle duration without storing the cycles: a 1-us histogram up to
// 100 ms (the bins are allocated once, Add() never allocates) and the exact maximum.
#include <algorithm>
#include <cstdint>
#include <vector>

namespace flt {

class TimingHistogram {
 public:
  TimingHistogram() : bins_(kBins, 0) {}
  void Add(double us) noexcept {
    if (!(us >= 0)) us = 0;  // NaN or a clock step backwards counts as 0
    if (us > max_) max_ = us;
    sum_ += us;
    ++n_;
    const int64_t b = static_cast<int64_t>(us);
    ++bins_[b < kBins ? b : kBins - 1];
  }
  // The p-quantile (0..1) to 1 us; 0 when empty.
  double Percentile(double p) const {
    if (n_ == 0) return 0;
    const uint64_t want = static_cast<uint64_t>(p * static_cast<double>(n_ - 1)) + 1;
    uint64_t seen = 0;
    for (int64_t b = 0; b < kBins; ++b) {
      seen += bins_[b];
      // The bin's centre (never above the exact maximum); the last bin holds everything above.
      if (seen >= want) return b == kBins - 1 ? max_ : std::min(static_cast<double>(b) + 0.5, max_);
    }
    return max_;
  }
  double max() const { return max_; }
  double mean() const { return n_ ? sum_ / static_cast<double>(n_) : 0.0; }
  uint64_t count() const { return n_; }

 private:
  static constexpr int64_t kBins = 100000;
  std::vector<uint32_t> bins_;
  double max_ = 0, sum_ = 0;
  uint64_t n_ = 0;
};

}  // namespace flt
