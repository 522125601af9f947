// The plant file reader (sim/plant/plant_file.h): any bytes are accepted as a plant or rejected
// with a message; an accepted plant writes and reads back to the same file.
#include <cstddef>
#include <cstdint>
#include <string>

#include "sim/plant/plant_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  flt::sim::PlantFile p;
  std::string err;
  if (flt::sim::ParsePlantFile(text, "fuzz.json", &p, &err)) {
    const std::string once = flt::sim::PlantFileJson(p);
    flt::sim::PlantFile again;
    if (!flt::sim::ParsePlantFile(once, "again.json", &again, &err)) __builtin_trap();
    if (flt::sim::PlantFileJson(again) != once) __builtin_trap();
  } else if (err.empty()) {
    __builtin_trap();
  }
  return 0;
}
