#include "runtime/loop/loop_clock.h"

#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <cerrno>
#include <cstring>

namespace flt {

uint64_t MonotonicClock::NowUs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000u + static_cast<uint64_t>(ts.tv_nsec) / 1000u;
}

void MonotonicClock::SleepUntilUs(uint64_t t_us) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_us / 1000000u);
  ts.tv_nsec = static_cast<long>((t_us % 1000000u) * 1000u);
  // EINTR (a signal, e.g. the operator stop): sleep on to the same absolute time; the loop
  // sees the stop flag at the start of the cycle.
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

bool TryRealtimeScheduling(int priority, std::string* report) {
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
    *report = std::string("SCHED_OTHER (SCHED_FIFO not permitted: ") + std::strerror(errno) +
              "; run as root or grant CAP_SYS_NICE / an RLIMIT_RTPRIO)";
    return false;
  }
  *report = "SCHED_FIFO priority " + std::to_string(priority);
#if defined(__SANITIZE_ADDRESS__)
  // AddressSanitizer maps terabytes of shadow memory: locking it all would exhaust the machine.
  *report += ", memory not locked (AddressSanitizer build)";
  return true;
#endif
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    *report += std::string(", memory not locked (mlockall: ") + std::strerror(errno) + ")";
  else
    *report += ", memory locked";
  return true;
}

}  // namespace flt
