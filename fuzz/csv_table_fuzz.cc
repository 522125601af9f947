// The canonical CSV reader (runtime/io/csv_table.h) with the bench-log column rules: any bytes
// are read or rejected with a message, never a crash or an out-of-bounds access.
// FLOAT_FUZZ_CSV_ROUNDTRIP=1 also checks that what FormatCsv writes, ParseCsv reads again. It
// is opt-in because FormatCsv does not validate names (reported to the lead): a one-column
// table with an empty cell is written as a blank line, a first name starting with '#' as a
// comment, and a name starting with a byte-order mark loses it on re-reading.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "ident/io/bench_log.h"
#include "runtime/io/csv_table.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool roundtrip = std::getenv("FLOAT_FUZZ_CSV_ROUNDTRIP") != nullptr;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  flt::CsvTable t;
  std::string err;
  if (flt::ParseCsv(text, "fuzz.csv", flt::BenchColumnSpec, &t, &err)) {
    for (const auto& c : t.cols)
      if (c.size() != t.rows()) __builtin_trap();
    flt::CsvTable back;
    if (roundtrip && !t.names.empty() && !flt::ParseCsv(flt::FormatCsv(t), "again.csv", flt::BenchColumnSpec, &back, &err))
      __builtin_trap();
  }
  flt::ParseBenchLog(text, "fuzz.csv", &t, &err);
  return 0;
}
