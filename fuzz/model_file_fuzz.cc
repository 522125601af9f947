// The model file reader (runtime/model/model_file.h): any bytes are accepted as a valid model
// or rejected with a message; an accepted model serialises and reads back.
#include <cstddef>
#include <cstdint>
#include <string>

#include "runtime/model/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  flt::ModelFile m;
  std::string err;
  if (flt::ParseModelFile(text, "fuzz.json", &m, &err)) {
    flt::ModelFile again;
    if (!flt::ParseModelFile(flt::SerializeModelFile(m), "again.json", &again, &err)) __builtin_trap();
  }
  return 0;
}
