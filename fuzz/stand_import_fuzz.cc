// Thrust-stand exports: any text must import or fail with a message, never crash; a successful
// import must produce columns of equal length.
#include <cstddef>
#include <cstdint>
#include <string>

#include "ident/import/stand_import.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  flt::ImportResult r;
  std::string err;
  flt::ImportOptions o;
  if (flt::ImportStandExport(text, "fuzz.csv", o, &r, &err))
    for (const auto& c : r.log.cols)
      if (c.size() != r.log.rows()) __builtin_trap();
  o.maps = {"a+b=Fz", "rpm=eta1"};
  o.rpm_full = 1e4;
  flt::ImportStandExport(text, "fuzz.csv", o, &r, &err);
  o.maps = {"weight[g]/4 - a*1e-3=Fz", "pwm/65535=eta1"};  // scaled terms, an exponent's sign
  flt::ImportStandExport(text, "fuzz.csv", o, &r, &err);
  return 0;
}
