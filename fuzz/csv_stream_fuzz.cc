// The streaming CSV reader (runtime/io/csv_reader.h) and the streaming steady-state
// extraction (ident/steady.h) on any bytes: never a crash or an out-of-bounds access, and
// the same verdict as the in-memory path: a reader with a 16-byte buffer (lines straddle
// every refill, the buffer grows) and 3-row blocks reads what ParseCsv reads, message for
// message; ExtractSteadyFromReader (parse on a second thread) gives ExtractSteady's table.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/io/bench_log.h"
#include "ident/steady.h"
#include "runtime/io/csv_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  flt::CsvTable whole;
  std::string e1, e2;
  const bool ok1 = flt::ParseCsv(text, "f.csv", flt::BenchColumnSpec, &whole, &e1);
  flt::CsvReader small(flt::MemoryByteSource(text), "f.csv", 16);
  flt::CsvTable pieces;
  bool ok2 = small.ReadHeader(flt::BenchColumnSpec, &e2);
  if (ok2) {
    flt::CsvRowBlock b;
    size_t rows = 0;
    while ((ok2 = small.ReadBlock(3, &b, &e2)) && b.rows() > 0) {
      if (b.values.size() != b.rows() * small.names().size()) __builtin_trap();
      rows += b.rows();
    }
    if (ok2 && rows == 0) ok2 = false, e2 = "f.csv: no data rows after the header";
    if (ok2 && rows != whole.rows()) __builtin_trap();
  }
  if (ok1 != ok2 || (!ok1 && e1 != e2)) __builtin_trap();

  // Steady: in memory (a valid bench log only) against the stream.
  flt::CsvTable raw, st1, st2;
  flt::SteadyReport r1, r2;
  // (The stream refuses text in t/step/settling/out_of_range, which the table reader drops.)
  const bool parsed = flt::ParseBenchLog(text, "f.csv", &raw, &e1);
  bool special_text = false;
  for (const auto& n : raw.dropped_text_columns)
    special_text |= n == "t" || n == "step" || n == "settling" || n == "out_of_range";
  if (parsed && !special_text) {
    const bool s1 = flt::ExtractSteady(raw, flt::SteadyOptions{}, &st1, &r1, &e1);
    flt::CsvReader rd(flt::MemoryByteSource(text), "f.csv", 16);
    const bool s2 = flt::ExtractSteadyFromReader(&rd, flt::SteadyOptions{}, 2, 0, nullptr, &st2, &r2, &e2);
    if (s1 != s2 || (s1 && flt::FormatCsv(st1) != flt::FormatCsv(st2)) || (!s1 && e1 != e2)) __builtin_trap();
  }
  return 0;
}
