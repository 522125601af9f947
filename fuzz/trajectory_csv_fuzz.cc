// libFuzzer harness: the trajectory CSV of float-runtime --reference (runtime/loop/reference).
// Any input either parses into a reference whose samples are finite and increasing in t, and
// that samples without fault, or is refused with a message.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "runtime/loop/reference.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  flt::TrajectoryReference r;
  std::string err;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (!flt::ParseTrajectoryCsv(text, "fuzz.csv", &r, &err)) {
    if (err.empty()) std::abort();
    return 0;
  }
  const auto& s = r.samples();
  for (size_t i = 1; i < s.size(); ++i)
    if (!(s[i].t > s[i - 1].t)) std::abort();
  flt::ControlReference c;
  for (double t : {-1.0, 0.0, r.duration() * 0.5, r.duration(), r.duration() + 1.0}) {
    r.Sample(t, &c);
    if (!c.p.allFinite() || !c.R.allFinite()) std::abort();
  }
  return 0;
}
