#pragma once
// A six-axis force/torque sensor as the bench recorder sees it, and the bookkeeping that makes
// link problems visible: every gap in the device's sequence numbers, every late (reordered) or
// duplicated packet, every malformed packet or CRC failure and every timeout is counted, never
// silently dropped.
//
// Units: forces in N, torques in N*m, in the sensor's own frame. Times are host monotonic
// seconds. Read() does not allocate and does not throw (a sensor may be read from a loop).
#include <cstdint>
#include <string>

namespace flt {

struct FtSample {
  double host_time_s = 0;  // host monotonic clock when the sample was received
  uint32_t sequence = 0;   // device sequence number (Net F/T rdt_sequence, Bota frame count)
  uint32_t status = 0;     // device status word; nonzero: the device flags this sample
  double w[6] = {0, 0, 0, 0, 0, 0};  // Fx Fy Fz (N), Tx Ty Tz (N*m)
};

struct LinkStats {
  uint64_t received = 0;    // samples delivered by Read()
  uint64_t lost = 0;        // sequence numbers never seen (gaps not filled by late packets)
  uint64_t reordered = 0;   // samples that arrived after a later one
  uint64_t duplicates = 0;  // a sequence number seen twice
  uint64_t resyncs = 0;     // sequence jumped so far (e.g. device restart) that counting restarted
  uint64_t malformed = 0;   // packets of the wrong size / header
  uint64_t crc_errors = 0;  // serial frames whose CRC failed
  uint64_t skipped_bytes = 0;  // serial bytes discarded while hunting for a frame header
  uint64_t flagged = 0;     // samples whose device status is nonzero
};

enum class ReadStatus { kSample, kTimeout, kError };

class ForceTorqueSensor {
 public:
  virtual ~ForceTorqueSensor() = default;
  // Opens the link and starts streaming. May be called again to restart after a timeout.
  virtual bool Start(std::string* error) = 0;
  // Zeroes the sensor at the present load (hardware bias). False with a reason if unsupported.
  virtual bool Bias(std::string* error) = 0;
  // Waits up to timeout_ms for the next sample.
  virtual ReadStatus Read(FtSample* out, int timeout_ms) = 0;
  virtual void Stop() = 0;
  virtual const LinkStats& stats() const = 0;
  virtual std::string Describe() const = 0;
};

// Counts gaps, late and duplicate packets in a 32-bit wrapping sequence. A packet that arrives
// late fills the gap it had opened (lost -1, reordered +1). Sequences further back than the
// window, or further ahead than max_jump, restart the count (resyncs +1) instead of inventing
// millions of losses.
class SequenceTracker {
 public:
  static constexpr int kWindow = 1024;
  explicit SequenceTracker(uint32_t max_jump = 1u << 20) : max_jump_(max_jump) {}
  void Reset() { started_ = false; }
  // Returns true when the sample is new (not a duplicate).
  bool Observe(uint32_t seq, LinkStats* stats);

 private:
  bool Seen(uint32_t seq) const;
  void Mark(uint32_t seq, bool v);
  uint32_t max_jump_;
  bool started_ = false;
  uint32_t newest_ = 0;
  uint64_t seen_[kWindow / 64] = {};
};

}  // namespace flt
