// Net F/T RDT datagrams and requests: any byte string must be classified (records or
// malformed) without reading out of bounds, and the sequence bookkeeping must stay consistent.
#include <cstddef>
#include <cstdint>

#include "ident/sensors/netft_rdt.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  uint16_t cmd;
  uint32_t count;
  flt::DecodeRdtRequest(data, size, &cmd, &count);
  const int n = flt::RdtRecordCount(size);
  if (n < 0) return 0;
  flt::SequenceTracker t;
  flt::LinkStats s;
  uint64_t fresh = 0;
  for (int i = 0; i < n; ++i) {
    const flt::RdtRecord r = flt::DecodeRdtRecord(data, i);
    uint8_t back[flt::kRdtRecordSize];
    flt::EncodeRdtRecord(r, back);
    for (size_t k = 0; k < flt::kRdtRecordSize; ++k)
      if (back[k] != data[static_cast<size_t>(i) * flt::kRdtRecordSize + k]) __builtin_trap();  // lossless layout
    fresh += t.Observe(r.rdt_sequence, &s);
  }
  if (fresh + s.duplicates != static_cast<uint64_t>(n)) __builtin_trap();
  return 0;
}
