#pragma once
// The loop's clock, injectable so that the same loop runs on the vehicle (CLOCK_MONOTONIC,
// absolute-time sleeps) and against the in-process simulator (simulated time: the link steps
// the plant to the wake-up time, no wall-clock sleeps, deterministic). Both calls run inside
// the real-time loop: no allocation, no exceptions.
#include <cstdint>
#include <string>

namespace flt {

class LoopClock {
 public:
  virtual ~LoopClock() = default;
  virtual uint64_t NowUs() noexcept = 0;
  // Returns at (or after) t_us on this clock.
  virtual void SleepUntilUs(uint64_t t_us) noexcept = 0;
};

// CLOCK_MONOTONIC and clock_nanosleep(TIMER_ABSTIME): a late cycle does not shift the ones after.
class MonotonicClock : public LoopClock {
 public:
  uint64_t NowUs() noexcept override;
  void SleepUntilUs(uint64_t t_us) noexcept override;
};

// Real-time scheduling for the calling thread: SCHED_FIFO at `priority` and locked memory
// (mlockall), when the process is permitted (root or CAP_SYS_NICE / RLIMIT_RTPRIO). Returns
// true when SCHED_FIFO is active; *report says what was done or why not, for the summary.
bool TryRealtimeScheduling(int priority, std::string* report);

}  // namespace flt
