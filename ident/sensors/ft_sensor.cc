#include "ident/sensors/ft_sensor.h"

namespace flt {

bool SequenceTracker::Seen(uint32_t seq) const {
  const uint32_t i = seq % kWindow;
  return (seen_[i / 64] >> (i % 64)) & 1u;
}
void SequenceTracker::Mark(uint32_t seq, bool v) {
  const uint32_t i = seq % kWindow;
  if (v)
    seen_[i / 64] |= uint64_t{1} << (i % 64);
  else
    seen_[i / 64] &= ~(uint64_t{1} << (i % 64));
}

bool SequenceTracker::Observe(uint32_t seq, LinkStats* s) {
  if (!started_) {
    started_ = true;
    newest_ = seq;
    for (auto& w : seen_) w = 0;
    Mark(seq, true);
    return true;
  }
  const int64_t diff = static_cast<int32_t>(seq - newest_);  // wraps correctly
  if (diff > 0 && static_cast<uint64_t>(diff) <= max_jump_) {
    // Clear the window slots that the sequence moves past, then count the gap.
    const int64_t clear = diff < kWindow ? diff : kWindow;
    for (int64_t k = 1; k <= clear; ++k) Mark(newest_ + static_cast<uint32_t>(k), false);
    s->lost += static_cast<uint64_t>(diff - 1);
    newest_ = seq;
    Mark(seq, true);
    return true;
  }
  if (diff <= 0 && -diff < kWindow) {
    if (Seen(seq)) {
      ++s->duplicates;
      return false;
    }
    Mark(seq, true);
    ++s->reordered;
    if (s->lost > 0) --s->lost;  // it was counted missing when the gap opened
    return true;
  }
  ++s->resyncs;
  started_ = false;
  return Observe(seq, s);
}

}  // namespace flt
